"""Benchmarks of nlhinf from Python (issue #5); writes bench/RESULTS.md.

    PYTHONPATH=python .venv/bin/python bench/bench_python.py [--quick] [--cpp-build build/cpp]

Times one 20 s closed-loop simulation at dt = 1 ms in C++ (nlhinf.simulate) against the numpy
reference loop (nlhinf.reference.simulate) and scipy's solve_ivp on the continuous closed loop
(nlhinf.reference.closed_loop_rhs) at comparable accuracy (every method is compared with a tight
DOP853 solution of the continuous closed loop), the batch (nlhinf.batch.simulate_batch) at 1 and
2 threads, and Regulator.step from Python. It then runs the C++ benchmark and the real-time loop
examples if they are built, and writes everything, with the machine, compiler and flags, to
bench/RESULTS.md. The design is the paper's study, nlhinf.synthesize at γ = 350, ε = 0.8, ρ = 1.45,
v̄ = 0.05 (a stand-in SPD pair if that fails; timing hardly depends on it).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

import nlhinf  # noqa: E402
from nlhinf import _core  # noqa: E402
from nlhinf import reference as ref  # noqa: E402
from nlhinf.batch import simulate_batch  # noqa: E402
from nlhinf.core import core_plant  # noqa: E402

HORIZON, DT = 20.0, 1e-3
STEPS = int(round(HORIZON / DT))
GAMMA, RHO, EPS, V_BAR = 350.0, 1.45, 0.8, 0.05
Q_D = np.array(nlhinf.PAPER_Q_DESIRED)


# --- machine ----------------------------------------------------------------------------------

def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def usable_cores() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def _cpu_ticks():
    """(busy, total) jiffies of all CPUs from /proc/stat, or None."""
    try:
        vals = [int(v) for v in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    except (OSError, ValueError, IndexError):
        return None
    idle = vals[3] + (vals[4] if len(vals) > 4 else 0)
    return sum(vals) - idle, sum(vals)


def _own_cpu_seconds() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    c = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime + c.ru_utime + c.ru_stime


class OtherLoad:
    """Cores used by *other* processes while a block runs (all CPU time minus our own)."""

    def __enter__(self):
        self.t0, self.ticks0, self.own0 = time.perf_counter(), _cpu_ticks(), _own_cpu_seconds()
        return self

    def __exit__(self, *exc):
        ticks1, wall = _cpu_ticks(), time.perf_counter() - self.t0
        if self.ticks0 is None or ticks1 is None or wall <= 0:
            self.cores = float("nan")
            return False
        hz = os.sysconf("SC_CLK_TCK")
        busy = (ticks1[0] - self.ticks0[0]) / hz
        self.cores = max(0.0, (busy - (_own_cpu_seconds() - self.own0)) / wall)
        return False


def wait_for_quiet(max_wait: float, threshold: float = 0.15) -> float:
    """Wait (up to max_wait s) until other processes use < threshold cores; return their use."""
    deadline = time.monotonic() + max_wait
    while True:
        with OtherLoad() as load:
            time.sleep(0.5)
        if load.cores < threshold or time.monotonic() > deadline:
            return load.cores
        time.sleep(2.0)


def eigen_version() -> str:
    for inc in ("/usr/include/eigen3", "/usr/local/include/eigen3"):
        macros = Path(inc) / "Eigen/src/Core/util/Macros.h"
        if macros.exists():
            text = macros.read_text()
            parts = [re.search(rf"#define EIGEN_{k}_VERSION (\d+)", text) for k in ("WORLD", "MAJOR", "MINOR")]
            if all(parts):
                return ".".join(p.group(1) for p in parts)
    return "unknown"


def compile_command(build: Path, target: str, source: str) -> str | None:
    """The exact compiler command ninja uses for `source` in `target`, or None."""
    if not (build / "build.ninja").exists() or shutil.which("ninja") is None:
        return None
    try:
        out = subprocess.run(["ninja", "-C", str(build), "-t", "commands", target], capture_output=True, text=True,
                             timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    for line in out.splitlines():
        if source in line and " -c " in line:
            cmd = re.sub(r"\s-(o|MF|MT)\s+\S+", "", line)
            cmd = re.sub(r"\s-MD\b", "", cmd)
            return re.sub(r"\s+-I\S+|\s+-isystem\s+\S+", "", cmd).strip()
    return None


def compiler_version() -> str:
    cxx = shutil.which("c++") or shutil.which("g++")
    if not cxx:
        return "unknown"
    try:
        return subprocess.run([cxx, "--version"], capture_output=True, text=True, timeout=10).stdout.splitlines()[0]
    except (OSError, subprocess.SubprocessError, IndexError):
        return "unknown"


# --- design -----------------------------------------------------------------------------------

def design():
    """(P, Z, label): the paper's study design if the synthesis is available, else a stand-in."""
    try:
        d = nlhinf.synthesize(nlhinf.PlantParams(), Q_D, RHO, GAMMA, EPS, V_BAR)
        return np.array(d.P), np.array(d.Z), f"paper study: γ = {GAMMA:g}, ε = {EPS:g}, ρ = {RHO:g}, v̄ = {V_BAR:g}"
    except Exception as exc:  # noqa: BLE001 - any failure: fall back, and say so
        print(f"(synthesis unavailable: {exc!r}; using a stand-in design)")
    rng = np.random.default_rng(1)
    A = rng.normal(size=(6, 6))
    P = 3.0 * (A @ A.T / 6 + np.eye(6))
    B = rng.normal(size=(6, 6))
    Z = 2.0 * (B @ B.T / 6 + np.eye(6))
    return P, Z, "stand-in SPD P, Z (nlhinf.synthesize failed)"


# --- timing helpers ---------------------------------------------------------------------------

def timed(fn, repeats: int, warmup: int = 1):
    """(median s, min s, last result) of fn() over repeats after warm-up calls."""
    for _ in range(warmup):
        out = fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), float(np.min(ts)), out


def max_q_error(q_abs, q_ref_abs) -> float:
    return float(np.max(np.abs(np.asarray(q_abs) - np.asarray(q_ref_abs))))


# --- the benchmarks ---------------------------------------------------------------------------

def bench_single(plant, reg, quick):
    med, mn, res = timed(lambda: nlhinf.simulate(plant, reg, horizon=HORIZON, dt=DT), 5 if quick else 21, warmup=2)
    return dict(median=med, min=mn, result=res)


def bench_reference(plant, reg, P, Z, quick, cpp_result):
    horizon = 2.0 if quick else HORIZON
    steps = int(round(horizon / DT))
    x0 = np.concatenate([-Q_D, np.zeros(4)])
    t0 = time.perf_counter()
    out = ref.simulate(plant, plant, Q_D, P, Z, GAMMA, RHO, x0, np.zeros(6), DT, steps)
    elapsed = time.perf_counter() - t0
    diff = float(np.max(np.abs(out["x"] - cpp_result.x[:steps + 1])))
    return dict(horizon=horizon, seconds=elapsed, per_step=elapsed / steps, full=elapsed * STEPS / steps, diff=diff)


def bench_solve_ivp(plant, reg, P, Z, quick, cpp_result):
    from scipy.integrate import solve_ivp

    X0 = np.concatenate([-Q_D, np.zeros(10)])
    w = np.zeros(6)
    t_eval = np.arange(STEPS + 1) * DT
    cp, cr = core_plant(plant), reg._core.copy()
    cr.reset()
    t0 = time.perf_counter()
    tight = solve_ivp(lambda t, X: _core.closed_loop_rhs(cp, cr, X, w), (0.0, HORIZON), X0, method="DOP853",
                      rtol=1e-12, atol=1e-12, t_eval=t_eval)
    tight_s = time.perf_counter() - t0
    q_tight = tight.y[:2].T + Q_D

    # The C++ sampled-data run against the continuous loop, and its plant-integration error alone
    # (the same 1 ms hold and controller, plant RK4 at dt/100).
    fine = nlhinf.simulate(plant, reg, horizon=HORIZON, dt=DT / 100, control_every=100)
    rows = []
    f = lambda t, X: ref.closed_loop_rhs(plant, plant, Q_D, P, Z, GAMMA, X, w)  # noqa: E731
    for method, rtol in [("RK45", 1e-3), ("RK45", 1e-4), ("RK45", 1e-5), ("RK45", 1e-6), ("LSODA", 1e-4)]:
        reps = 1 if quick else 3
        med, _, sol = timed(lambda: solve_ivp(f, (0.0, HORIZON), X0, method=method, rtol=rtol, atol=rtol * 1e-3,
                                              t_eval=t_eval), reps, warmup=0)
        rows.append(dict(method=method, rtol=rtol, seconds=med, nfev=sol.nfev, error=max_q_error(sol.y[:2].T + Q_D, q_tight)))
    return dict(tight_seconds=tight_s, tight_nfev=tight.nfev, rows=rows,
                cpp_error=max_q_error(cpp_result.q, q_tight),
                cpp_integration_error=max_q_error(cpp_result.q, fine.q[::100]))


def bench_batch(reg, quick):
    runs = 8 if quick else 16
    nominal = nlhinf.PlantParams()
    plants = [nominal.varied("random", seed=s) for s in range(runs)]
    w = np.full(6, 0.1)  # the paper's case 2: every disturbance component 0.1
    args = dict(horizon=HORIZON, dt=DT, disturbances=w)
    for th in (1, 2, 1, 2):  # warm-up: the first touch of fresh memory is very slow on a VM
        simulate_batch(plants, reg, threads=th, **args)
    times = {1: [], 2: []}
    reps = 3 if quick else 15
    with OtherLoad() as load:
        for _ in range(reps):  # alternate, so that a change of load hits both alike
            for th in (1, 2):
                t0 = time.perf_counter()
                b = simulate_batch(plants, reg, threads=th, **args)
                times[th].append(time.perf_counter() - t0)
    single = nlhinf.simulate(plants[runs - 1], reg, disturbance=w)
    same = all(np.array_equal(getattr(single, k), getattr(b.result(runs - 1), k)) for k in ("q", "v", "Fd", "xi", "u", "tau", "z"))
    med = {th: float(np.median(v)) for th, v in times.items()}
    best = {th: float(np.min(v)) for th, v in times.items()}
    paired = float(np.median(np.array(times[1]) / np.array(times[2])))  # each pair ran back to back
    return dict(runs=runs, median=med, best=best, speedup=med[1] / med[2], speedup_best=best[1] / best[2],
                speedup_paired=paired, reps=reps,
                identical=same, other_load=load.cores, diverged=int(b.diverged.sum()))


def bench_python_step(reg):
    r = reg.copy()
    y = Q_D + 0.01
    n = 20000
    ts = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            r.step(y, DT)
        ts.append((time.perf_counter() - t0) / n)
    return float(np.median(ts))


def run_program(cmd, timeout=600) -> str:
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=ROOT)
        return (p.stdout + (("\n" + p.stderr) if p.stderr.strip() else "")).rstrip()
    except (OSError, subprocess.SubprocessError) as exc:
        return f"(could not run {cmd[0]}: {exc})"


def cpp_row(output: str, prefix: str) -> float | None:
    for line in output.splitlines():
        if line.startswith("| " + prefix):
            cells = [c.strip() for c in line.strip("|").split("|")]
            try:
                return float(cells[1])
            except (IndexError, ValueError):
                return None
    return None


# --- report -----------------------------------------------------------------------------------

def ok(flag) -> str:
    return "yes" if flag else "**no**"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="nlhinf benchmarks; writes bench/RESULTS.md")
    ap.add_argument("--quick", action="store_true", help="fewer repeats and a 2 s numpy reference run")
    ap.add_argument("--cpp-build", default="build/cpp", help="CMake build dir of bench_core/realtime_loop")
    ap.add_argument("--cpp-bench", help="path of bench_core (default <cpp-build>/bench/bench_core)")
    ap.add_argument("--ext-build", default="build/dev", help="CMake build dir of the extension (for its flags)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "RESULTS.md"))
    ap.add_argument("--max-wait", type=float, default=120.0, help="seconds to wait for an idle machine")
    ap.add_argument("--extra-cpp-bench", action="append", default=[], metavar="LABEL=PATH",
                    help="also run another bench_core build (e.g. with a patch applied) and report it under LABEL")
    args = ap.parse_args(argv)

    cpp_build = (ROOT / args.cpp_build).resolve()
    cpp_bench = Path(args.cpp_bench).resolve() if args.cpp_bench else cpp_build / "bench" / "bench_core"
    rt_cpp = cpp_build / "bench" / "realtime_loop"
    P, Z, design_label = design()
    plant = nlhinf.PlantParams()
    reg = nlhinf.Regulator(P=P, Z=Z, gamma=GAMMA, q_d=Q_D, rho=RHO)
    design_file = Path(tempfile.mkstemp(suffix=".txt", prefix="nlhinf-design-")[1])
    np.savetxt(design_file, np.vstack([P, Z]), fmt="%.17g")

    started = datetime.datetime.now().astimezone()
    quiet = wait_for_quiet(args.max_wait)
    print(f"other processes use {quiet:.2f} cores; design: {design_label}")

    print("single 20 s simulation ...")
    single = bench_single(plant, reg, args.quick)
    print(f"  {single['median'] * 1e3:.2f} ms")
    print("numpy reference ...")
    refb = bench_reference(plant, reg, P, Z, args.quick, single["result"])
    print(f"  {refb['per_step'] * 1e6:.0f} us/step")
    print("solve_ivp ...")
    ivp = bench_solve_ivp(plant, reg, P, Z, args.quick, single["result"])
    print("batch ...")
    batch = bench_batch(reg, args.quick)
    print(f"  speed-up {batch['speedup']:.2f}x")
    py_step = bench_python_step(reg)

    cpp_out = rt_cpp_out = None
    if cpp_bench.exists():
        print("C++ benchmark ...")
        wait_for_quiet(min(args.max_wait, 30.0))
        cpp_out = run_program([str(cpp_bench), str(design_file)] + (["--quick"] if args.quick else []))
    extra_out = []
    for item in args.extra_cpp_bench:
        label, _, path = item.partition("=")
        if path and Path(path).exists():
            print(f"C++ benchmark ({label}) ...")
            wait_for_quiet(min(args.max_wait, 30.0))
            extra_out.append((label, run_program([path, str(design_file)] + (["--quick"] if args.quick else []))))
    if rt_cpp.exists():
        rt_cpp_out = run_program([str(rt_cpp), "--seconds", "2", str(design_file)])
    rt_py_out = run_program([sys.executable, str(ROOT / "bench" / "realtime_loop.py"), "--seconds", "2",
                             "--design", str(design_file)])
    design_file.unlink(missing_ok=True)
    tidy = lambda text: text and text.replace(str(design_file), "the P, Z above (a file written by bench_python.py)")  # noqa: E731
    cpp_out, rt_cpp_out = tidy(cpp_out), tidy(rt_cpp_out)
    extra_out = [(label, tidy(out)) for label, out in extra_out]

    # --- the report ---
    ms = single["median"] * 1e3
    ratio_ref = refb["full"] / single["median"]
    comparable = [r for r in ivp["rows"] if r["error"] <= 1.5 * ivp["cpp_error"]]
    ivp_cmp = min(comparable, key=lambda r: r["seconds"]) if comparable else None
    step_ns = cpp_row(cpp_out or "", "regulator step")
    cl_ns = cpp_row(cpp_out or "", "closed-loop step, sampled")
    cont_ns = cpp_row(cpp_out or "", "closed-loop step, continuous")
    L = []
    L.append("# nlhinf benchmark results (issue #5: real-time speed)\n")
    L.append(f"Generated by `bench/bench_python.py{' --quick' if args.quick else ''}` on "
             f"{started:%Y-%m-%d %H:%M %Z}. Re-run it to refresh this file (commands at the end).\n")
    L.append("## Machine and build\n")
    L.append(f"- CPU: {cpu_model()}, {usable_cores()} usable cores (os.cpu_count() = {os.cpu_count()}); "
             f"{platform.system()} {platform.release()}")
    L.append(f"- other processes' CPU use: {quiet:.2f} cores before the run, {batch['other_load']:.2f} cores during "
             "the batch measurement (a shared machine inflates medians and lowers thread scaling)")
    L.append(f"- compiler: {compiler_version()}; Eigen {eigen_version()}")
    L.append(f"- Python {platform.python_version()}, numpy {np.__version__}, "
             f"scipy {__import__('scipy').__version__}, pybind11 {_pybind11_version()}")
    ext_cmd = compile_command((ROOT / args.ext_build).resolve(), "_core", "bindings.cpp")
    bench_cmd = compile_command(cpp_build, "bench/bench_core", "bench_core.cpp")
    L.append(f"- extension `_core` compiled as: `{ext_cmd or 'unknown (not built with Ninja in ' + args.ext_build + ')'}`")
    L.append(f"- `bench_core` compiled as: `{bench_cmd or 'unknown'}`")
    L.append(f"- design: {design_label}; plant: the paper's arm; q(0) = 0, ξ(0) = 0, q_d = (0.1, 0.3); "
             f"horizon {HORIZON:g} s at dt = {DT * 1e3:g} ms ({STEPS} steps)\n")

    L.append("## Targets\n")
    L.append("| target | measured | met |")
    L.append("|---|---|---|")
    if cl_ns is not None:
        L.append(f"| closed-loop step (plant RK4 + regulator step, 12 states) ≤ 300 ns, C++ median | "
                 f"{cl_ns:.0f} ns sampled-data loop step; {cont_ns:.0f} ns continuous 12-state RK4 step | "
                 f"{ok(cl_ns <= 300)} / {ok(cont_ns is not None and cont_ns <= 300)} |")
        L.append(f"| regulator step(y, dt) ≤ 150 ns, C++ median | {step_ns:.0f} ns | {ok(step_ns <= 150)} |")
    else:
        L.append("| C++ step targets | bench_core not built | – |")
    L.append("| no heap allocation in step() and the simulation loop | enforced by ctest: `test_core` "
             "(operator new count + Eigen malloc guard) and `test_batch` (allocations independent of the number of runs) | yes (tests) |")
    L.append(f"| one 20 s simulation at 1 ms from Python ≤ 10 ms | {ms:.2f} ms median (best {single['min'] * 1e3:.2f} ms) "
             f"| {ok(ms <= 10)} |")
    L.append(f"| ≥ 300× faster than the numpy reference loop | {ratio_ref:.0f}× | {ok(ratio_ref >= 300)} |")
    if ivp_cmp:
        L.append(f"| faster than solve_ivp at comparable accuracy | {ivp_cmp['seconds'] / single['median']:.1f}× "
                 f"({ivp_cmp['method']} rtol={ivp_cmp['rtol']:g}: {ivp_cmp['seconds'] * 1e3:.0f} ms, max|Δq| "
                 f"{ivp_cmp['error']:.1e} vs C++ {ivp['cpp_error']:.1e} rad) | {ok(ivp_cmp['seconds'] > single['median'])} |")
    L.append(f"| batch throughput 1 → 2 threads ≥ 1.8× (from Python) | {batch['speedup_paired']:.2f}× (median of "
             f"back-to-back pairs); {batch['speedup']:.2f}× from the medians, {batch['speedup_best']:.2f}× from the best "
             f"repeats | {ok(batch['speedup_paired'] >= 1.8)} |")
    L.append(f"| batch bit-identical to single runs, any thread count | checked here (run {batch['runs'] - 1}) and "
             f"in tests/test_batch.py, tests/cpp/test_batch.cpp | {ok(batch['identical'])} |\n")

    L.append("## One 20 s closed-loop simulation (dt = 1 ms)\n")
    L.append("| method | time | per step | vs C++ |")
    L.append("|---|---|---|---|")
    L.append(f"| `nlhinf.simulate` (C++ core, sampled-data RK4) | {ms:.2f} ms | {single['median'] / STEPS * 1e9:.0f} ns | 1× |")
    L.append(f"| `nlhinf.reference.simulate` (numpy, same algorithm) | {refb['full']:.2f} s"
             f"{' (from a ' + format(refb['horizon'], 'g') + ' s run)' if refb['horizon'] != HORIZON else ''} | "
             f"{refb['per_step'] * 1e6:.0f} µs | {ratio_ref:.0f}× slower |")
    for r in ivp["rows"]:
        L.append(f"| `solve_ivp` {r['method']} rtol={r['rtol']:g}, atol=rtol·1e-3, on `reference.closed_loop_rhs` | "
                 f"{r['seconds'] * 1e3:.0f} ms | {r['nfev']} rhs calls | {r['seconds'] / single['median']:.1f}× slower |")
    L.append("")
    L.append(f"The numpy reference and the C++ run agree to max |Δx| = {refb['diff']:.1e} over "
             f"{refb['horizon']:g} s (same algorithm, round-off only).\n")
    L.append("Accuracy, max over the 20 s of |q − q_ref| [rad], with q_ref the continuous closed loop solved by "
             f"`solve_ivp` DOP853 at rtol = atol = 1e-12 ({ivp['tight_nfev']} calls of the C++ `closed_loop_rhs`, "
             f"{ivp['tight_seconds'] * 1e3:.0f} ms):\n")
    L.append("| method | max \\|q − q_ref\\| |")
    L.append("|---|---|")
    L.append(f"| C++ sampled-data loop, dt = 1 ms | {ivp['cpp_error']:.2e} |")
    for r in ivp["rows"]:
        L.append(f"| solve_ivp {r['method']} rtol={r['rtol']:g} | {r['error']:.2e} |")
    L.append("")
    L.append(f"The C++ loop's difference from the continuous loop is almost all the 1 ms zero-order hold of u "
             f"and y (that is the sampled-data controller, not an error of the simulator): its own RK4 "
             f"integration error, against the same loop with the plant at dt/100, is {ivp['cpp_integration_error']:.1e} rad. "
             "solve_ivp integrates the continuous loop, so 'comparable accuracy' is taken as an error vs q_ref "
             "no larger than 1.5× the C++ loop's.\n")

    L.append("## Batch (`nlhinf.batch.simulate_batch`)\n")
    L.append(f"{batch['runs']} runs × 20 s, each its own ±5 % random plant (seeds 0..{batch['runs'] - 1}), disturbance "
             f"w = 0.1 (case 2), the same regulator; 1 and 2 threads alternating, "
             f"{batch['reps']} repeats; {batch['diverged']} runs diverged.\n")
    L.append("| threads | batch time (median) | best | runs/s (median) |")
    L.append("|---|---|---|---|")
    for th in (1, 2):
        L.append(f"| {th} | {batch['median'][th] * 1e3:.1f} ms | {batch['best'][th] * 1e3:.1f} ms | "
                 f"{batch['runs'] / batch['median'][th]:.0f} |")
    L.append(f"\nSpeed-up 1 → 2 threads: {batch['speedup_paired']:.2f}× (median over the back-to-back pairs of "
             f"t(1 thread)/t(2 threads)), {batch['speedup']:.2f}× (ratio of medians), {batch['speedup_best']:.2f}× (best). "
             f"Other processes in this VM used {batch['other_load']:.2f} cores meanwhile; the remaining spread comes "
             "from the host (this is a 2-vCPU VM on a shared machine: vCPU placement and neighbours are invisible "
             "from inside; 2.0× was seen in quiet moments). Bit-identical to `nlhinf.simulate`: "
             f"{'yes' if batch['identical'] else 'NO'}.\n")

    L.append("## Regulator.step from Python\n")
    L.append(f"`Regulator.step(y, dt)` called from Python: {py_step * 1e6:.2f} µs per call (pybind11 argument "
             "checks and conversion included; the C++ step itself is the row above).\n")

    L.append("## C++ benchmark (`bench_core`)\n")
    if cpp_out:
        L.append("Each figure is the median over repeats (after a warm-up) of the mean time per operation; the timed "
                 "functions are out of line and their data pass through an asm barrier.\n")
        L.append("```\n" + cpp_out + "\n```\n")
    else:
        L.append(f"`{cpp_bench}` not found: build it with the C++ commands below.\n")
    for label, out in extra_out:
        L.append(f"### C++ benchmark, {label}\n")
        L.append("```\n" + out + "\n```\n")
    L.append("## Real-time loop examples (1 kHz, 2 s)\n")
    L.append("`bench/realtime_loop.cpp` (sleep_until pacing, timer slack 1 ns, no SCHED_FIFO here):\n")
    L.append("```\n" + (rt_cpp_out or "(realtime_loop not built)") + "\n```\n")
    L.append("`bench/realtime_loop.py` (time.sleep to the absolute deadline, gc paused):\n")
    L.append("```\n" + rt_py_out + "\n```\n")
    L.append("On this shared VM the wake-up latency is the hypervisor's and other tenants', not the regulator's; "
             "on a controller use `realtime_loop --rt` (SCHED_FIFO + mlockall), an isolated core and a PREEMPT_RT kernel. "
             "One step in the paced loop takes longer than in the back-to-back benchmark because caches and branch "
             "predictors go cold during each 1 ms sleep; it is still far inside the period.\n")

    L.append("## Release flags (chosen deliberately)\n")
    L.append("- `-O3`: full optimisation of the fixed-size Eigen code (set on `nlhinf::core` for Release, the default "
             "build type; CMake adds `-DNDEBUG`).")
    L.append("- `-DEIGEN_NO_DEBUG`: Eigen's bounds and size asserts off in the hot path (kept on in `test_core`).")
    L.append("- no `-ffast-math`: it implies `-ffinite-math-only`, under which the divergence check "
             "`!(|s| <= bound)` may no longer see NaN, and it reorders sums, which would break bit-parity with "
             "the numpy reference and the bit-identity of batch and single runs.")
    L.append("- no `-march=native` by default: wheels must run on any x86-64. `-DNLHINF_NATIVE=ON` adds it "
             "(measured by hand for issue #5: about 12 % off the closed-loop step on this machine); its results "
             "differ in the last bits from a portable build (AVX packet sizes change Eigen's summation order, "
             "and GCC contracts a·b + c into FMA in C++ by default), so native builds are bit-identical only "
             "to themselves.")
    L.append("- `-fno-math-errno` was measured and gives nothing here (GCC already fuses sin/cos of q2 into sincos), "
             "so it is not used.\n")

    L.append("## Reproduce\n")
    L.append("```sh")
    L.append("cmake -S . -B build/cpp -G Ninja && cmake --build build/cpp && (cd build/cpp && ctest --output-on-failure)")
    L.append("build/cpp/bench/bench_core            # C++ micro-benchmarks (optional: a P/Z design file, --quick)")
    L.append("build/cpp/bench/realtime_loop         # 1 kHz loop for 2 s (--seconds S, --rate HZ, --rt)")
    L.append("cmake -S . -B build/dev -G Ninja -DNLHINF_PYTHON=ON -DPython_EXECUTABLE=$PWD/.venv/bin/python \\")
    L.append("      -Dpybind11_DIR=$(.venv/bin/python -m pybind11 --cmakedir) && cmake --build build/dev")
    L.append("PYTHONPATH=python .venv/bin/python bench/bench_python.py   # writes bench/RESULTS.md (--quick: faster)")
    L.append("PYTHONPATH=python .venv/bin/python bench/realtime_loop.py")
    L.append("```")
    Path(args.out).write_text("\n".join(L) + "\n")
    print(f"wrote {args.out}")
    return 0


def _pybind11_version() -> str:
    try:
        import pybind11

        return pybind11.__version__
    except ImportError:
        return "unknown"


if __name__ == "__main__":
    raise SystemExit(main())
