"""Real-time use of the regulator from Python: a 1 kHz loop calling HinfRegulator.step(y, dt).

    PYTHONPATH=python .venv/bin/python bench/realtime_loop.py [--seconds 2] [--rate 1000]
        [--design FILE] [--fault-at K]

Each tick k at deadline t_k = t_0 + k·T:
  1. read the measurement y (here: from a simulated arm standing in for the encoders),
  2. τ = reg.step(y, T)     — the absolute torque τ_k = G(q_d) + u(ξ_k) to hold until t_{k+1};
                              ξ advances by one RK4 step of T (C++). From Python this is always
                              the checked step (C++ checked_step): a measurement that is not
                              finite or beyond reg.state_bound, or a step that would give a
                              non-finite torque or leave the bound, raises nlhinf.ControllerFault
                              with ξ unchanged,
  3. send τ to the drives   — here: held on the simulated arm for one period,
  4. sleep until t_{k+1}.
On a ControllerFault a real controller switches to its safe action (brake, safe torque off, a
supervisor's fallback); this example holds the equilibrium torque G(q_d) as a stand-in and
counts the faults (--fault-at K makes the encoder reading of tick K NaN to show the path).
Python has no sleep_until: the loop sleeps for the time left to the absolute deadline
(time.sleep uses clock_nanosleep; the timer slack is set to 1 ns as in the C++ loop; expect
tens of µs of wake-up jitter on a desktop/VM, more under load), and
the garbage collector is paused during the loop so that it cannot add a pause of milliseconds.
An overrun (work ended after the next deadline) re-bases the schedule instead of bursting.
For hard real time use the C++ loop (bench/realtime_loop.cpp): it has no interpreter in the path.
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))

import nlhinf  # noqa: E402

GAMMA = 350.0


def stand_in_design():
    """A well-conditioned SPD pair (the loop's timing does not depend on the values)."""
    return 2.0 * np.eye(6), np.eye(6)


def _exact_timer_wakeups() -> None:
    """Linux: timer slack 1 ns (prctl PR_SET_TIMERSLACK) instead of 50 us, as the C++ loop does."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(29, ctypes.c_ulong(1), 0, 0, 0)  # 29 = PR_SET_TIMERSLACK
    except (OSError, AttributeError):
        pass


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--rate", type=float, default=1000.0, help="loop rate [Hz]")
    ap.add_argument("--design", help="text file of 72 numbers: P row by row, then Z")
    ap.add_argument("--fault-at", type=int, default=-1, metavar="K", help="make the measurement of tick K NaN")
    args = ap.parse_args(argv)
    if not (args.seconds > 0 and args.rate > 0):
        ap.error("--seconds and --rate must be > 0")

    if args.design:
        vals = np.loadtxt(args.design).ravel()
        P, Z = vals[:36].reshape(6, 6), vals[36:72].reshape(6, 6)
    else:
        P, Z = stand_in_design()
    q_d = np.array(nlhinf.PAPER_Q_DESIRED)
    nominal = nlhinf.Plant()  # the regulator's model: the paper's arm with Dahl friction
    reg = nlhinf.HinfRegulator.from_matrices(nominal, q_d, P, Z, GAMMA)

    # The "hardware": the true arm (+5 % on m11), stepped by the C++ plant once per period.
    arm = nlhinf.Plant(arm=nlhinf.TwoLinkArm(m11=nominal.arm.m11 * 1.05))
    x = np.concatenate([-q_d, np.zeros(4)])  # starts at q = 0
    w = np.zeros(6)
    safe_torque = reg.equilibrium_torque  # stand-in for the safe action on a fault

    T = 1.0 / args.rate
    ticks = int(round(args.seconds * args.rate))
    late = np.empty(ticks)
    work = np.empty(ticks)
    overruns = faults = 0
    first_fault = None
    step, advance, clock, sleep = reg.step, arm.step, time.perf_counter, time.sleep
    fault = nlhinf.ControllerFault
    tau = safe_torque
    reg.reset(q_d + x[:2])  # start at the first measurement

    _exact_timer_wakeups()
    gc.collect()
    gc.disable()
    try:
        t0 = clock()
        deadline = t0 + T
        for k in range(ticks):
            left = deadline - clock()
            if left > 0:
                sleep(left)
            woke = clock()
            late[k] = woke - deadline

            y = q_d + x[:2]  # 1. read the encoders
            if k == args.fault_at:
                y[0] = np.nan  #    (--fault-at: a broken sensor)
            try:
                tau = step(y, T)  # 2. the regulator (C++, checked)
            except fault as exc:
                tau = safe_torque  #    the safe action; ξ is as before the call
                faults += 1
                if first_fault is None:
                    first_fault = (k, str(exc))
            work[k] = clock() - woke  # 3. command the drives with tau (here: the simulated arm)

            x = advance(q_d, x, tau, w, T)  # (simulated arm; not part of the controller)

            deadline += T
            now = clock()
            if now > deadline:  # overrun: skip the missed deadline(s)
                overruns += 1
                while deadline < now:
                    deadline += T
    finally:
        gc.enable()

    us = 1e6
    print(f"realtime_loop.py: {ticks} ticks at {args.rate:.0f} Hz ({args.seconds:g} s), gc paused")
    print(
        f"  wake-up latency [us]: median {np.median(late) * us:.1f}, p99 {np.percentile(late, 99) * us:.1f}, "
        f"max {late.max() * us:.1f}; > 50 us: {int(np.sum(late > 50e-6))}, > one period: {int(np.sum(late > T))}"
    )
    print(
        f"  step(y, dt) from Python (checked) [us]: median {np.median(work) * us:.2f}, "
        f"p99 {np.percentile(work, 99) * us:.2f}, max {work.max() * us:.2f}"
    )
    print(f"  overruns (work ended after the next deadline): {overruns}")
    if first_fault is None:
        print("  controller faults: 0")
    else:
        print(f"  controller faults: {faults} (safe torque held); first at tick {first_fault[0]}: {first_fault[1]}")
    print(f"  final q = ({x[0] + q_d[0]:+.4f}, {x[1] + q_d[1]:+.4f}), q_d = ({q_d[0]:.1f}, {q_d[1]:.1f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
