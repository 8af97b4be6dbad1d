"""Benchmarks of nlhinf from Python (issue #5); writes bench/RESULTS.md.

    PYTHONPATH=python .venv/bin/python bench/bench_python.py [--quick] [--cpp-build build/cpp]
        [--extra-cpp-bench "old core (95621a7)=/path/to/bench_core"] [--callgrind]

Times one 20 s closed-loop simulation at dt = 1 ms in C++ (nlhinf.simulate) against the numpy
oracle's loop (tests/oracle/reference.py: simulate) and scipy's solve_ivp on the continuous closed
loop (the oracle's closed_loop_rhs) at comparable accuracy (every method is compared with a tight
DOP853 solution of the continuous closed loop), the batch (nlhinf.simulate_batch) at 1 and
2 threads, and HinfRegulator.step from Python. It then runs the C++ benchmark (bench_core, Google
Benchmark, read as JSON) and the real-time loop examples if they are built, and writes everything,
with the machine, compiler and flags, to bench/RESULTS.md. The design is the paper's study,
nlhinf.Problem.paper().synthesize(γ = 350) (ε = 0.8, ρ = 1.45, v̄ = 0.05; a stand-in SPD pair if
that fails; timing hardly depends on it).

The machine may be shared: before each measurement the script waits (up to --max-wait s) until
other processes use less than 0.15 cores, measures the other processes' CPU use during the
measurement, and repeats a measurement (up to 3 times, keeping the quietest) that ran under load.
--extra-cpp-bench runs another bench_core build (Google Benchmark, the same benchmark names, e.g.
the old core or a patched one) interleaved with this one, so both see the same load; --callgrind
adds instruction counts per call (valgrind), which do not depend on the load at all.
"""

from __future__ import annotations

import argparse
import datetime
import inspect
import json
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
sys.path.insert(0, str(ROOT / "tests"))  # the numpy oracle: tests/oracle (reference.py)

import nlhinf  # noqa: E402
from oracle import reference as ref  # noqa: E402

HORIZON, DT = 20.0, 1e-3
STEPS = int(round(HORIZON / DT))
GAMMA = 350.0
Q_D = np.array(nlhinf.PAPER_Q_DESIRED)
QUIET = 0.15  # cores used by other processes below which the machine counts as quiet
RETRY = 0.30  # ... above which a measurement is repeated
# The old core's figures (bench/RESULTS.md at 95621a7), the redesign's reference: within 5 %.
OLD_CLOSED_LOOP_NS, OLD_STEP_NS, TOLERANCE = 268.0, 140.0, 1.05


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


def wait_for_quiet(max_wait: float, threshold: float = QUIET) -> float:
    """Wait (up to max_wait s) until other processes use < threshold cores; return their use."""
    deadline = time.monotonic() + max_wait
    while True:
        with OtherLoad() as load:
            time.sleep(0.5)
        if load.cores < threshold or time.monotonic() > deadline:
            return load.cores
        time.sleep(2.0)


class Measurements:
    """Runs each measurement in a quiet moment and keeps the load it saw, for the report."""

    def __init__(self, max_wait: float, tries: int = 3):
        self.max_wait, self.tries = max_wait, tries
        self.log = []  # (label, other cores before, other cores during, attempts)

    def run(self, label: str, fn):
        best = None
        for attempt in range(1, self.tries + 1):
            before = wait_for_quiet(self.max_wait)
            with OtherLoad() as load:
                out = fn()
            if best is None or load.cores < best[2]:
                best = (out, before, load.cores)
            if not load.cores > RETRY:
                break
            if attempt < self.tries:
                print(f"  ({label}: other processes used {load.cores:.2f} cores meanwhile; measuring again)")
        self.log.append((label, best[1], best[2], attempt))
        return best[0]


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
        out = subprocess.run(
            ["ninja", "-C", str(build), "-t", "commands", target], capture_output=True, text=True, timeout=30
        ).stdout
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


# --- design and the numpy oracle -------------------------------------------------------------


def design(plant):
    """(P, Z, regulator, label): the paper's study design if the synthesis works, else a stand-in."""
    try:
        d = nlhinf.Problem.paper().synthesize(GAMMA)
        return (
            np.array(d.P),
            np.array(d.Z),
            nlhinf.HinfRegulator(d),
            f"paper study: γ = {d.gamma:g}, ε = {d.eps:g}, ρ = {d.rho:g}, v̄ = {d.v_bar:g}",
        )
    except Exception as exc:  # noqa: BLE001 - any failure: fall back, and say so
        print(f"(synthesis unavailable: {exc!r}; using a stand-in design)")
    rng = np.random.default_rng(1)
    A = rng.normal(size=(6, 6))
    P = 3.0 * (A @ A.T / 6 + np.eye(6))
    B = rng.normal(size=(6, 6))
    Z = 2.0 * (B @ B.T / 6 + np.eye(6))
    return P, Z, nlhinf.HinfRegulator.from_matrices(plant, Q_D, P, Z, GAMMA), "stand-in SPD P, Z (synthesis failed)"


class Oracle:
    """The numpy oracle (tests/oracle/reference.py), called by parameter name.

    Only its closed-loop functions are used: simulate (either the controller-object form
    ``simulate(plant, controller, x0, dt, steps, ...)`` with the oracle's ``HinfController``, or
    the older ``simulate(plant, plant_nominal, q_d, P, Z, gamma, rho, x0, xi0, dt, steps)``) and
    closed_loop_rhs. They are called with keyword arguments taken from their signatures, so an
    oracle that gains parameters with defaults, reorders them or renames the usual ones (aliases
    below) still works; anything else stops with a message saying what to adapt here.
    """

    ALIASES = {"plant_nominal": ("plant_nominal", "nominal", "model"), "xi0": ("xi0", "controller_state0")}

    def __init__(self, module):
        self.module = module
        self._simulate = self._find("simulate", "simulate_closed_loop")
        self._closed_loop_rhs = self._find("closed_loop_rhs")

    def _find(self, *names):
        for name in names:
            f = getattr(self.module, name, None)
            if callable(f):
                return f
        raise RuntimeError(f"tests/oracle/reference.py has none of {names}: adapt bench/bench_python.py (Oracle)")

    def _call(self, f, **values):
        for canonical, names in self.ALIASES.items():
            if canonical in values:
                for name in names:
                    values.setdefault(name, values[canonical])
        kwargs = {}
        for name, p in inspect.signature(f).parameters.items():
            if name in values:
                kwargs[name] = values[name]
            elif p.default is inspect.Parameter.empty and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                raise RuntimeError(
                    f"oracle {getattr(f, '__name__', f)}() needs '{name}', which "
                    "bench/bench_python.py does not know: adapt it (Oracle)"
                )
        return f(**kwargs)

    def simulate(self, plant, nominal, P, Z, rho, x0, xi0, steps):
        """The sampled-data loop of the H∞ regulator on `nominal` driving `plant`: dict with "x"."""
        values = dict(
            plant=plant,
            plant_nominal=nominal,
            q_d=Q_D,
            P=P,
            Z=Z,
            gamma=GAMMA,
            rho=rho,
            x0=x0,
            xi0=xi0,
            dt=DT,
            steps=steps,
        )
        if "controller" in inspect.signature(self._simulate).parameters:
            values["controller"] = self._call(self._find("HinfController", "HinfRegulator"), **values)
        return self._call(self._simulate, **values)

    def closed_loop_rhs(self, plant, nominal, P, Z, X, w):
        return self._call(
            self._closed_loop_rhs, plant=plant, plant_nominal=nominal, q_d=Q_D, P=P, Z=Z, gamma=GAMMA, X=X, w=w
        )


# --- timing helpers ---------------------------------------------------------------------------


def timed(fn, repeats: int, warmup: int = 1):
    """(median wall s, min wall s, median CPU s of this process, last result) over repeats."""
    out = None
    for _ in range(warmup):
        out = fn()
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return float(np.median(wall)), float(np.min(wall)), float(np.median(cpu)), out


def max_q_error(q_abs, q_ref_abs) -> float:
    return float(np.max(np.abs(np.asarray(q_abs) - np.asarray(q_ref_abs))))


# --- the Python-side benchmarks ---------------------------------------------------------------


def bench_single(plant, reg, quick):
    med, mn, cpu, res = timed(lambda: nlhinf.simulate(plant, reg, horizon=HORIZON, dt=DT), 5 if quick else 21, warmup=2)
    return dict(median=med, min=mn, cpu=cpu, result=res)


def bench_oracle(oracle, plant, P, Z, rho, quick, cpp_result):
    horizon = 2.0 if quick else HORIZON
    steps = int(round(horizon / DT))
    x0 = np.concatenate([-Q_D, np.zeros(4)])
    t0 = time.perf_counter()
    out = oracle.simulate(plant, plant, P, Z, rho, x0, np.zeros(6), steps)
    elapsed = time.perf_counter() - t0
    diff = float(np.max(np.abs(np.asarray(out["x"]) - cpp_result.x[: steps + 1])))
    return dict(horizon=horizon, seconds=elapsed, per_step=elapsed / steps, full=elapsed * STEPS / steps, diff=diff)


def cpp_closed_loop_rhs(plant, reg):
    """The continuous closed loop (plant, regulator) from the C++ pieces: f(t, X, w) -> Ẋ."""
    core_plant, core_reg, tau_eq = plant._core, reg.copy()._core, reg.equilibrium_torque

    def f(t, X, w):
        x, xi = X[:6], X[6:]
        tau = tau_eq + core_reg.control(xi)  # τ = G(q_d) + u(ξ)  (27), (34)
        y = Q_D + x[:2] + w[:2]  # y = q + w0  (29)
        return np.concatenate([core_plant.rhs(Q_D, x, tau, w), core_reg.rhs(xi, y)])

    return f


def bench_solve_ivp(oracle, plant, reg, P, Z, quick, cpp_result):
    from scipy.integrate import solve_ivp

    X0 = np.concatenate([-Q_D, np.zeros(10)])
    w = np.zeros(6)
    t_eval = np.arange(STEPS + 1) * DT
    f_cpp = cpp_closed_loop_rhs(plant, reg)
    f_ref = lambda t, X: oracle.closed_loop_rhs(plant, plant, P, Z, X, w)  # noqa: E731
    probe = X0 + 0.01 * np.arange(12)
    rhs_gap = float(np.max(np.abs(f_cpp(0.0, probe, w) - f_ref(0.0, probe))))
    t0 = time.perf_counter()
    tight = solve_ivp(
        lambda t, X: f_cpp(t, X, w), (0.0, HORIZON), X0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t_eval
    )
    tight_s = time.perf_counter() - t0
    q_tight = tight.y[:2].T + Q_D

    # The C++ sampled-data run against the continuous loop, and its plant-integration error alone
    # (the same 1 ms hold and controller, plant RK4 at dt/100).
    fine = nlhinf.simulate(plant, reg, horizon=HORIZON, dt=DT / 100, control_every=100)
    rows = []
    for method, rtol in [("RK45", 1e-3), ("RK45", 1e-4), ("RK45", 1e-5), ("RK45", 1e-6), ("LSODA", 1e-4)]:
        reps = 1 if quick else 3
        med, _, _, sol = timed(
            # called at once by timed(); the defaults bind this iteration's method and rtol
            lambda method=method, rtol=rtol: solve_ivp(
                f_ref, (0.0, HORIZON), X0, method=method, rtol=rtol, atol=rtol * 1e-3, t_eval=t_eval
            ),
            reps,
            warmup=0,
        )
        rows.append(
            dict(method=method, rtol=rtol, seconds=med, nfev=sol.nfev, error=max_q_error(sol.y[:2].T + Q_D, q_tight))
        )
    return dict(
        tight_seconds=tight_s,
        tight_nfev=tight.nfev,
        rows=rows,
        rhs_gap=rhs_gap,
        cpp_error=max_q_error(cpp_result.q, q_tight),
        cpp_integration_error=max_q_error(cpp_result.q, fine.q[::100]),
    )


def bench_batch(plant, reg, quick):
    runs = 8 if quick else 16
    plants = [plant.varied("random", seed=s) for s in range(runs)]
    w = np.full(6, 0.1)  # the paper's case 2: every disturbance component 0.1
    args = dict(horizon=HORIZON, dt=DT, disturbances=w)
    for th in (1, 2, 1, 2):  # warm-up: the first touch of fresh memory is very slow on a VM
        nlhinf.simulate_batch(plants, reg, threads=th, **args)
    times = {1: [], 2: []}
    reps = 3 if quick else 15
    b = None
    for _ in range(reps):  # alternate, so that a change of load hits both alike
        for th in (1, 2):
            t0 = time.perf_counter()
            b = nlhinf.simulate_batch(plants, reg, threads=th, **args)
            times[th].append(time.perf_counter() - t0)
    single = nlhinf.simulate(plants[runs - 1], reg, disturbance=w)
    last = b[runs - 1]
    same = all(np.array_equal(getattr(single, k), getattr(last, k)) for k in ("q", "v", "s", "xi", "u", "tau"))
    med = {th: float(np.median(v)) for th, v in times.items()}
    best = {th: float(np.min(v)) for th, v in times.items()}
    paired = float(np.median(np.array(times[1]) / np.array(times[2])))  # each pair ran back to back
    return dict(
        runs=runs,
        median=med,
        best=best,
        speedup=med[1] / med[2],
        speedup_best=best[1] / best[2],
        speedup_paired=paired,
        reps=reps,
        identical=same,
        diverged=int(np.sum(b.diverged)),
    )


def bench_python_step(reg):
    r = reg.copy()
    y = Q_D + 0.01
    n = 20000
    ts = []
    for _ in range(5):
        r.reset()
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


# --- the C++ benchmark (Google Benchmark, JSON) ------------------------------------------------

UNIT_NS = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}
GB_FIELDS = {
    "name",
    "family_index",
    "per_family_instance_index",
    "run_name",
    "run_type",
    "repetitions",
    "repetition_index",
    "threads",
    "iterations",
    "real_time",
    "cpu_time",
    "time_unit",
    "aggregate_name",
    "aggregate_unit",
    "error_occurred",
    "error_message",
    "label",
}


def run_gbench(path: Path, args, timeout=3600):
    """(parsed JSON or None, stderr or the whole output when it is not JSON) of one bench_core run."""
    try:
        p = subprocess.run(
            [str(path), *args, "--benchmark_format=json"], capture_output=True, text=True, timeout=timeout, cwd=ROOT
        )
    except (OSError, subprocess.SubprocessError) as exc:
        return None, f"(could not run {path}: {exc})"
    try:
        return json.loads(p.stdout), p.stderr.strip()
    except json.JSONDecodeError:
        return None, (p.stdout + "\n" + p.stderr).strip()


def benchmark_names(path: Path) -> list:
    try:
        out = subprocess.run([str(path), "--benchmark_list_tests"], capture_output=True, text=True, timeout=60).stdout
    except (OSError, subprocess.SubprocessError):
        return []
    return [line.strip() for line in out.splitlines() if line.strip()]


def collect(runs) -> dict:
    """Per benchmark (in first-seen order): real and CPU times [ns], iterations, counters, over the
    repetitions of all the given runs (their "iteration" entries; aggregates are recomputed here)."""
    table = {}
    for data in runs:
        for b in (data or {}).get("benchmarks", []):
            if b.get("run_type", "iteration") != "iteration" or b.get("error_occurred"):
                continue
            e = table.setdefault(b["run_name"], dict(real=[], cpu=[], iterations=[], counters={}))
            scale = UNIT_NS[b.get("time_unit", "ns")]
            e["real"].append(b["real_time"] * scale)
            e["cpu"].append(b["cpu_time"] * scale)
            e["iterations"].append(b["iterations"])
            for k, v in b.items():
                if k not in GB_FIELDS and isinstance(v, (int, float)):
                    e["counters"].setdefault(k, []).append(float(v))
    return table


def med(values) -> float:
    return float(np.median(values)) if len(values) else float("nan")


def fmt_ns(ns: float) -> str:
    if not np.isfinite(ns):
        return "–"
    if ns < 1e4:
        return f"{ns:.1f} ns"
    if ns < 1e7:
        return f"{ns / 1e3:.1f} µs" if ns < 1e6 else f"{ns / 1e6:.2f} ms"
    return f"{ns / 1e6:.1f} ms"


def fmt_counter(name: str, value: float) -> str:
    if name == "per_step":
        return f"{value * 1e9:.0f} ns/step"
    if name == "items_per_second":
        return f"{value / 1e6:.2f} M steps/s"
    if name in ("runs_per_s", "runs_per_s_1", "runs_per_s_2"):
        return f"{name} {value:.0f}"
    if name == "speedup":
        return f"speed-up {value:.2f}×"
    if name == "allocs":
        return ""
    return f"{name} {value:g}"


def cpp_table(table: dict) -> list:
    L = [
        "| benchmark | median (wall) | min (wall) | median CPU | iterations | allocs/iter | counters (median) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, e in table.items():
        counters = ", ".join(s for s in (fmt_counter(k, med(v)) for k, v in e["counters"].items()) if s)
        allocs = e["counters"].get("allocs")
        L.append(
            f"| `{name}` | {fmt_ns(med(e['real']))} | {fmt_ns(min(e['real']))} | {fmt_ns(med(e['cpu']))} | "
            f"{int(med(e['iterations']))} | {'–' if allocs is None else format(med(allocs), 'g')} | {counters} |"
        )
    return L


def run_each(path: Path, names: list, args: list, measure, label: str):
    """Every benchmark of `names` in its own bench_core run, each in a quiet moment (see
    Measurements): (list of parsed JSON runs, the stderr or output of the first failing run)."""
    runs, err = [], None
    for name in names:
        data, e = measure.run(
            f"{label}: {name}", lambda name=name: run_gbench(path, [*args, f"--benchmark_filter=^{name}$"])
        )
        if data is None:
            print(f"  ({label} {name}: no JSON from bench_core: {e[:200]})")
            err = err or e
        runs.append(data)
    return runs, err


def interleaved(paths: dict, names: list, args: list, rounds: int, measure) -> dict:
    """The benchmarks `names` of every build in `paths` (label -> bench_core), each benchmark run in
    every build back to back, the order of the builds alternating, for `rounds` rounds: per label
    the collected table and the tables of each round (for paired ratios)."""
    labels = list(paths)
    per_round = {label: [] for label in labels}
    for r in range(rounds):
        runs = {label: [] for label in labels}
        for k, name in enumerate(names):
            order = labels if (r + k) % 2 == 0 else labels[::-1]
            for label in order:
                data, err = measure.run(
                    f"comparison, {label}: {name}",
                    lambda label=label, name=name: run_gbench(paths[label], [*args, f"--benchmark_filter=^{name}$"]),
                )
                if data is None:
                    print(f"  ({label} {name}: no JSON from bench_core: {err[:200]})")
                runs[label].append(data)
        for label in labels:
            per_round[label].append(collect(runs[label]))
    return {label: dict(table=collect_tables(rs), rounds=rs) for label, rs in per_round.items()}


def collect_tables(tables: list) -> dict:
    out = {}
    for t in tables:
        for name, e in t.items():
            o = out.setdefault(name, dict(real=[], cpu=[], iterations=[], counters={}))
            for k in ("real", "cpu", "iterations"):
                o[k] += e[k]
    return out


# --- instruction counts (valgrind callgrind), independent of the machine's load ---------------

# bench_core benchmark -> its out-of-line operation (the function callgrind counts)
CALLGRIND_OPS = {
    "plant_rhs/dahl": "op_plant_rhs",
    "plant_step/dahl": "op_plant_step",
    "regulator_rhs/hinf": "op_regulator_rhs",
    "controller_step/hinf": "op_controller_step",
    "controller_step/any_hinf": "op_controller_step",
    "closed_loop_step/hinf": "op_closed_loop_step",
    "closed_loop_step/any_hinf": "op_closed_loop_step",
}


def instructions_per_call(path: Path, bench: str, op: str, design_args: list):
    """Instructions per call of `op` while bench_core runs `bench` under callgrind, or None."""
    if not shutil.which("valgrind") or not shutil.which("callgrind_annotate"):
        return None
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        cmd = [
            "valgrind",
            "--tool=callgrind",
            f"--callgrind-out-file={out}",
            str(path),
            *design_args,
            f"--benchmark_filter=^{bench}$",
            # Long enough for many whole episodes of kEpisode steps: libm's sin/cos cost depends
            # on the argument, so a run that covers only the start of an episode (as 0.01 s did
            # under valgrind) counts a different mix of states for the two builds.
            "--benchmark_min_time=0.3",
        ]
        try:
            subprocess.run(cmd, capture_output=True, check=True, timeout=900)
            tree = subprocess.run(
                ["callgrind_annotate", "--inclusive=yes", "--tree=caller", "--threshold=100", str(out)],
                capture_output=True,
                text=True,
                timeout=300,
            ).stdout
        except (OSError, subprocess.SubprocessError):
            return None
    # The block of `op` in the caller tree: its callers ("<" lines, each with a call count) above
    # the line "*  ...op..." that carries its inclusive cost.
    lines = tree.splitlines()
    for i, line in enumerate(lines):
        if "*  " not in line or not line.lstrip()[:1].isdigit():
            continue
        fn = line.split("*  ", 1)[1].split(":", 1)[-1].replace("(anonymous namespace)", "anon").split("(")[0]
        if not re.search(r"(^|[ :])" + op + r"([<(]|$)", fn):
            continue
        inclusive = int(line.split()[0].replace(",", ""))
        calls, j = 0, i - 1
        while j >= 0 and "<" in lines[j]:
            c = re.search(r"\((\d[\d,]*)x\)", lines[j])
            calls += int(c.group(1).replace(",", "")) if c else 0
            j -= 1
        return inclusive / calls if calls else None
    return None


# --- report -----------------------------------------------------------------------------------


def ok(flag) -> str:
    return "yes" if flag else "**no**"


def _pybind11_version() -> str:
    try:
        import pybind11

        return pybind11.__version__
    except ImportError:
        return "unknown"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="nlhinf benchmarks; writes bench/RESULTS.md")
    ap.add_argument("--quick", action="store_true", help="fewer repeats and a 2 s numpy oracle run")
    ap.add_argument("--cpp-build", default="build/cpp", help="CMake build dir of bench_core/realtime_loop")
    ap.add_argument("--cpp-bench", help="path of bench_core (default <cpp-build>/bench/bench_core)")
    ap.add_argument("--ext-build", default="build/dev", help="CMake build dir of the extension (for its flags)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "RESULTS.md"))
    ap.add_argument("--max-wait", type=float, default=120.0, help="seconds to wait for an idle machine")
    ap.add_argument("--repetitions", type=int, default=None, help="Google Benchmark repetitions (default 9, quick 3)")
    ap.add_argument(
        "--extra-cpp-bench",
        action="append",
        default=[],
        metavar="LABEL=PATH",
        help="another bench_core build (Google Benchmark, same names: the old core, a patched core) "
        "measured interleaved with this one and reported under LABEL",
    )
    ap.add_argument(
        "--rounds", type=int, default=None, help="interleaved rounds of the comparison (default 6, quick 2)"
    )
    ap.add_argument("--callgrind", action="store_true", help="also count instructions per call with valgrind")
    args = ap.parse_args(argv)
    reps = args.repetitions or (3 if args.quick else 9)
    rounds = args.rounds or (2 if args.quick else 6)

    cpp_build = (ROOT / args.cpp_build).resolve()
    cpp_bench = Path(args.cpp_bench).resolve() if args.cpp_bench else cpp_build / "bench" / "bench_core"
    rt_cpp = cpp_build / "bench" / "realtime_loop"
    extras = {}
    for item in args.extra_cpp_bench:
        label, _, path = item.partition("=")
        if path and Path(path).exists():
            extras[label] = Path(path).resolve()
        else:
            print(f"(--extra-cpp-bench {item!r}: no such program, skipped)")
    plant = nlhinf.Plant()
    P, Z, reg, design_label = design(plant)
    rho = reg.rho if reg.rho is not None else 1.45
    oracle = Oracle(ref)
    fd, name = tempfile.mkstemp(suffix=".txt", prefix="nlhinf-design-")
    os.close(fd)
    design_file = Path(name)
    np.savetxt(design_file, np.vstack([P, Z]), fmt="%.17g")
    design_args = [f"--design={design_file}"]
    measure = Measurements(args.max_wait)

    started = datetime.datetime.now().astimezone()
    quiet = wait_for_quiet(args.max_wait)
    print(f"other processes use {quiet:.2f} cores; design: {design_label}")

    print("single 20 s simulation ...")
    single = measure.run("one 20 s simulation from Python", lambda: bench_single(plant, reg, args.quick))
    print(f"  {single['median'] * 1e3:.2f} ms")
    print("numpy oracle ...")
    orc = measure.run("numpy oracle loop", lambda: bench_oracle(oracle, plant, P, Z, rho, args.quick, single["result"]))
    print(f"  {orc['per_step'] * 1e6:.0f} us/step")
    print("solve_ivp ...")
    ivp = measure.run("solve_ivp", lambda: bench_solve_ivp(oracle, plant, reg, P, Z, args.quick, single["result"]))
    print("batch ...")
    batch = measure.run("batch from Python", lambda: bench_batch(plant, reg, args.quick))
    print(f"  speed-up {batch['speedup_paired']:.2f}x")
    py_step = measure.run("HinfRegulator.step from Python", lambda: bench_python_step(reg))

    cpp = cpp_err = None
    comparison = {}
    counts = {}
    if cpp_bench.exists():
        names = benchmark_names(cpp_bench)
        print(f"C++ benchmark: {len(names)} benchmarks, {reps} repetitions each ...")
        runs, cpp_err = run_each(
            cpp_bench, names, [*design_args, f"--benchmark_repetitions={reps}"], measure, "bench_core"
        )
        cpp = (
            dict(
                context=next((r["context"] for r in runs if r), {}),
                benchmarks=[b for r in runs if r for b in r.get("benchmarks", [])],
            )
            if any(runs)
            else None
        )
        if extras:
            common = [
                n for n in names if not n.startswith("batch") and all(n in benchmark_names(p) for p in extras.values())
            ]
            print(f"C++ comparison, {rounds} interleaved rounds: {', '.join(common)} ...")
            comparison = interleaved(
                {"this core": cpp_bench, **extras},
                common,
                [*design_args, "--benchmark_repetitions=5", "--benchmark_min_time=0.1"],
                rounds,
                measure,
            )
        if args.callgrind:
            print("instruction counts (callgrind) ...")
            for label, path in {"this core": cpp_bench, **extras}.items():
                available = benchmark_names(path)
                for bench, op in CALLGRIND_OPS.items():
                    if bench in available:
                        counts.setdefault(bench, {})[label] = instructions_per_call(path, bench, op, design_args)
    rt_cpp_out = None
    if rt_cpp.exists():
        rt_cpp_out = measure.run(
            "realtime_loop (C++)", lambda: run_program([str(rt_cpp), "--seconds", "2", *design_args])
        )
    rt_py_out = measure.run(
        "realtime_loop.py",
        lambda: run_program(
            [sys.executable, str(ROOT / "bench" / "realtime_loop.py"), "--seconds", "2", "--design", str(design_file)]
        ),
    )
    design_file.unlink(missing_ok=True)

    # --- the report ---
    table = collect([cpp]) if cpp else {}
    ctx = (cpp or {}).get("context", {})

    def cpp_med(name, key="real"):
        e = table.get(name)
        return med(e[key]) if e else None

    ms = single["median"] * 1e3
    ratio_ref = orc["full"] / single["median"]
    comparable = [r for r in ivp["rows"] if r["error"] <= 1.5 * ivp["cpp_error"]]
    ivp_cmp = min(comparable, key=lambda r: r["seconds"]) if comparable else None
    cl_ns, cl_cpu = cpp_med("closed_loop_step/hinf"), cpp_med("closed_loop_step/hinf", "cpu")
    cl_any = cpp_med("closed_loop_step/any_hinf")
    step_ns, step_cpu = cpp_med("controller_step/hinf"), cpp_med("controller_step/hinf", "cpu")
    step_any = cpp_med("controller_step/any_hinf")
    old_label = next(iter(extras), None)

    def ratio(name, label):
        """this core / label: (pooled medians wall, pooled medians CPU, median of the per-round
        ratios of the medians (wall), ratio of the smallest repetitions (wall))."""
        a, b = comparison.get("this core"), comparison.get(label)
        if not a or not b or name not in a["table"] or name not in b["table"]:
            return None
        pooled = med(a["table"][name]["real"]) / med(b["table"][name]["real"])
        pooled_cpu = med(a["table"][name]["cpu"]) / med(b["table"][name]["cpu"])
        pairs = [
            med(ra[name]["real"]) / med(rb[name]["real"])
            for ra, rb in zip(a["rounds"], b["rounds"])
            if name in ra and name in rb
        ]
        best = min(a["table"][name]["real"]) / min(b["table"][name]["real"])
        return pooled, pooled_cpu, med(pairs), best

    L = []
    L.append("# nlhinf benchmark results (issue #5: real-time speed)\n")
    L.append(
        f"Generated by `bench/bench_python.py{' --quick' if args.quick else ''}"
        f"{' --callgrind' if args.callgrind else ''}{''.join(' --extra-cpp-bench ' + repr(k + '=…') for k in extras)}` "
        f"on {started:%Y-%m-%d %H:%M %Z}. Re-run it to refresh this file (commands at the end).\n"
    )
    L.append("## Machine and build\n")
    L.append(
        f"- CPU: {cpu_model()}, {usable_cores()} usable cores (os.cpu_count() = {os.cpu_count()}); "
        f"{platform.system()} {platform.release()}"
    )
    L.append(
        f"- other processes' CPU use: {quiet:.2f} cores at the start; during each measurement see "
        "[Load during the measurements](#load-during-the-measurements) (a shared machine inflates medians "
        "and lowers thread scaling)"
    )
    L.append(f"- compiler: {compiler_version()}; Eigen {eigen_version()}")
    L.append(
        f"- Python {platform.python_version()}, numpy {np.__version__}, "
        f"scipy {__import__('scipy').__version__}, pybind11 {_pybind11_version()}"
    )
    ext_cmd = compile_command((ROOT / args.ext_build).resolve(), "_core", "bind_simulate.cpp")
    bench_cmd = compile_command(cpp_build, "bench/bench_core", "bench_core.cpp")
    L.append(
        f"- extension `_core` compiled as: `{ext_cmd or 'unknown (not built with Ninja in ' + args.ext_build + ')'}`"
    )
    L.append(f"- `bench_core` compiled as: `{bench_cmd or 'unknown'}`")
    if ctx:
        L.append(
            f"- `bench_core` reports: {ctx.get('nlhinf_build', '?')}; Google Benchmark library build type "
            f"`{ctx.get('library_build_type', '?')}` (Debian's package says *debug*: that concerns the "
            "library's own bookkeeping around each run, not the timed loop, which is inline in "
            "`benchmark.h` and compiled with the flags above)"
        )
    L.append(
        f"- design: {design_label}; plant: the paper's arm with Dahl friction; q(0) = 0, ξ(0) = 0, "
        f"q_d = (0.1, 0.3); horizon {HORIZON:g} s at dt = {DT * 1e3:g} ms ({STEPS} steps)\n"
    )

    L.append("## Targets\n")
    L.append("| target | measured | met |")
    L.append("|---|---|---|")
    if cl_ns is not None:
        L.append(
            f"| closed-loop step (HinfRegulator step + plant RK4 step) within 5 % of the old core's "
            f"{OLD_CLOSED_LOOP_NS:.0f} ns (≤ {OLD_CLOSED_LOOP_NS * TOLERANCE:.0f} ns), C++ median | "
            f"{cl_ns:.0f} ns wall, {cl_cpu:.0f} ns CPU; through AnyController<2>: {cl_any:.0f} ns | "
            f"{ok(cl_ns <= OLD_CLOSED_LOOP_NS * TOLERANCE)} |"
        )
        L.append(
            f"| HinfRegulator step(y, dt) within 5 % of the old core's {OLD_STEP_NS:.0f} ns "
            f"(≤ {OLD_STEP_NS * TOLERANCE:.0f} ns), C++ median | {step_ns:.0f} ns wall, {step_cpu:.0f} ns CPU; "
            f"through AnyController<2>: {step_any:.0f} ns | {ok(step_ns <= OLD_STEP_NS * TOLERANCE)} |"
        )
        for name, what in (("closed_loop_step/hinf", "closed-loop step"), ("controller_step/hinf", "step(y, dt)")):
            r = ratio(name, old_label) if old_label else None
            if r:
                L.append(
                    f"| {what}: this core / {old_label}, measured back to back (interleaved) ≤ {TOLERANCE:.2f} | "
                    f"{r[2]:.3f} (median of per-round ratios); {r[0]:.3f} wall, {r[1]:.3f} CPU from the pooled "
                    f"medians; {r[3]:.3f} from the best repetitions | {ok(r[2] <= TOLERANCE)} |"
                )
            c = counts.get(name, {})
            if c.get("this core") and old_label and c.get(old_label):
                L.append(
                    f"| {what}: instructions per call (callgrind), this core / {old_label} | "
                    f"{c['this core']:.0f} / {c[old_label]:.0f} = {c['this core'] / c[old_label]:.3f} | "
                    f"{ok(c['this core'] / c[old_label] <= TOLERANCE)} |"
                )
        hot = [
            n
            for n in (
                "controller_step/hinf",
                "controller_step/any_hinf",
                "controller_step/hinf_checked",
                "closed_loop_step/hinf",
                "closed_loop_step/any_hinf",
                "simulate_20s/hinf",
                "simulate_20s/any_hinf",
            )
            if n in table
        ]
        allocs = {n: med(table[n]["counters"].get("allocs", [float("nan")])) for n in hot}
        L.append(
            f"| no heap allocation in step() and the simulation loop | bench_core's allocs/iter: "
            f"{', '.join(f'`{n}` {v:g}' for n, v in allocs.items())}; enforced by ctest (operator new "
            "count + Eigen malloc guard in tests/cpp) | "
            f"{ok(all(v == 0 for v in allocs.values()))} |"
        )
    else:
        L.append("| C++ step targets | bench_core not built | – |")
    L.append(
        f"| one 20 s simulation at 1 ms from Python ≤ 10 ms | {ms:.2f} ms median (best {single['min'] * 1e3:.2f} ms, "
        f"CPU {single['cpu'] * 1e3:.2f} ms) | {ok(ms <= 10)} |"
    )
    L.append(f"| ≥ 300× faster than the numpy oracle's loop | {ratio_ref:.0f}× | {ok(ratio_ref >= 300)} |")
    if ivp_cmp:
        L.append(
            f"| faster than solve_ivp at comparable accuracy | {ivp_cmp['seconds'] / single['median']:.1f}× "
            f"({ivp_cmp['method']} rtol={ivp_cmp['rtol']:g}: {ivp_cmp['seconds'] * 1e3:.0f} ms, max|Δq| "
            f"{ivp_cmp['error']:.1e} vs C++ {ivp['cpp_error']:.1e} rad) | {ok(ivp_cmp['seconds'] > single['median'])} |"
        )
    L.append(
        f"| batch throughput 1 → 2 threads ≥ 1.8× (from Python) | {batch['speedup_paired']:.2f}× (median of "
        f"back-to-back pairs); {batch['speedup']:.2f}× from the medians, {batch['speedup_best']:.2f}× from the best "
        f"repeats | {ok(batch['speedup_paired'] >= 1.8)} |"
    )
    L.append(
        f"| batch bit-identical to single runs, any thread count | checked here (run {batch['runs'] - 1}) and "
        f"in tests/cpp/test_simulation.cpp | {ok(batch['identical'])} |\n"
    )
    L.append(
        "How the targets are measured: the C++ figures are medians over the Google Benchmark repetitions of "
        "the mean time per operation in one repetition (wall clock; CPU time, which leaves out the time the "
        "process was not running, next to it); the old core's 268 ns and 140 ns are the medians of the old "
        "hand-written harness at 95621a7 in a quiet moment, so the back-to-back rows (the same harness and "
        "the same load for both builds) and the instruction counts are the fairer comparison.\n"
    )

    L.append("## One 20 s closed-loop simulation (dt = 1 ms)\n")
    L.append("| method | time | per step | vs C++ |")
    L.append("|---|---|---|---|")
    L.append(
        f"| `nlhinf.simulate` (C++ core, sampled-data RK4) | {ms:.2f} ms | "
        f"{single['median'] / STEPS * 1e9:.0f} ns | 1× |"
    )
    L.append(
        f"| numpy oracle `simulate` (tests/oracle/reference.py, same algorithm) | {orc['full']:.2f} s"
        f"{' (from a ' + format(orc['horizon'], 'g') + ' s run)' if orc['horizon'] != HORIZON else ''} | "
        f"{orc['per_step'] * 1e6:.0f} µs | {ratio_ref:.0f}× slower |"
    )
    for r in ivp["rows"]:
        L.append(
            f"| `solve_ivp` {r['method']} rtol={r['rtol']:g}, atol=rtol·1e-3, on the oracle's `closed_loop_rhs` | "
            f"{r['seconds'] * 1e3:.0f} ms | {r['nfev']} rhs calls | {r['seconds'] / single['median']:.1f}× slower |"
        )
    L.append("")
    L.append(
        f"The numpy oracle and the C++ run agree to max |Δx| = {orc['diff']:.1e} over "
        f"{orc['horizon']:g} s (same algorithm, round-off only).\n"
    )
    L.append(
        "Accuracy, max over the 20 s of |q − q_ref| [rad], with q_ref the continuous closed loop solved by "
        f"`solve_ivp` DOP853 at rtol = atol = 1e-12 ({ivp['tight_nfev']} calls of a closed-loop rhs made of the "
        f"C++ plant rhs, regulator rhs and control, {ivp['tight_seconds'] * 1e3:.0f} ms; it agrees with the "
        f"oracle's `closed_loop_rhs` to {ivp['rhs_gap']:.0e}):\n"
    )
    L.append("| method | max \\|q − q_ref\\| |")
    L.append("|---|---|")
    L.append(f"| C++ sampled-data loop, dt = 1 ms | {ivp['cpp_error']:.2e} |")
    for r in ivp["rows"]:
        L.append(f"| solve_ivp {r['method']} rtol={r['rtol']:g} | {r['error']:.2e} |")
    L.append("")
    L.append(
        f"The C++ loop's difference from the continuous loop is almost all the 1 ms zero-order hold of u "
        f"and y (that is the sampled-data controller, not an error of the simulator): its own RK4 "
        f"integration error, against the same loop with the plant at dt/100, is "
        f"{ivp['cpp_integration_error']:.1e} rad. "
        "solve_ivp integrates the continuous loop, so 'comparable accuracy' is taken as an error vs q_ref "
        "no larger than 1.5× the C++ loop's.\n"
    )

    L.append("## Batch (`nlhinf.simulate_batch`)\n")
    L.append(
        f"{batch['runs']} runs × 20 s, each its own ±5 % random plant (`Plant().varied('random', seed)`, seeds "
        f"0..{batch['runs'] - 1}), disturbance w = 0.1 (case 2), the same regulator; 1 and 2 threads "
        f"alternating, {batch['reps']} repeats; {batch['diverged']} runs diverged.\n"
    )
    L.append("| threads | batch time (median) | best | runs/s (median) |")
    L.append("|---|---|---|---|")
    for th in (1, 2):
        L.append(
            f"| {th} | {batch['median'][th] * 1e3:.1f} ms | {batch['best'][th] * 1e3:.1f} ms | "
            f"{batch['runs'] / batch['median'][th]:.0f} |"
        )
    batch_load = next((c for label, _, c, _ in measure.log if label == "batch from Python"), float("nan"))
    L.append(
        f"\nSpeed-up 1 → 2 threads: {batch['speedup_paired']:.2f}× (median over the back-to-back pairs of "
        f"t(1 thread)/t(2 threads)), {batch['speedup']:.2f}× (ratio of medians), {batch['speedup_best']:.2f}× (best). "
        f"Other processes in this VM used {batch_load:.2f} cores meanwhile; the remaining spread comes "
        "from the host (this is a 2-vCPU VM on a shared machine: vCPU placement and neighbours are invisible "
        "from inside; 2.0× was seen in quiet moments). Bit-identical to `nlhinf.simulate`: "
        f"{'yes' if batch['identical'] else 'NO'}.\n"
    )

    L.append("## HinfRegulator.step from Python\n")
    L.append(
        f"`HinfRegulator.step(y, dt)` called from Python: {py_step * 1e6:.2f} µs per call (pybind11 argument "
        "checks and conversion and the checked step (C++ `checked_step`: finite y and result, state bound) "
        "included; the C++ step itself is `controller_step/hinf` below, the checked one "
        "`controller_step/hinf_checked`).\n"
    )

    L.append("## C++ benchmark (`bench_core`, Google Benchmark)\n")
    if table:
        L.append(
            f"{reps} repetitions of each benchmark, read from `--benchmark_format=json`. A step benchmark times "
            "one step per iteration along episodes of 2000 steps (2 s) from the same start; the timed "
            "functions are out of line (`noinline`, and `noipa` for GCC) and their data pass through "
            "`benchmark::DoNotOptimize`/`ClobberMemory`. allocs/iter: operator new calls per iteration "
            "(tests/cpp/allocation_counter.cpp linked in; Eigen's own mallocs are guarded by the tests). "
            "`closed_loop_step` is the controller step plus one plant step (no recording, no torque "
            "limit); `simulate_20s` is the whole `simulate_into` of 20 s; `batch_16x20s` runs 16 × 20 s "
            "(±5 % plants, AnyController like Python) per iteration; `batch_16x20s_speedup` runs 1 and 2 "
            "threads back to back 8 times and reports the median pair ratio.\n"
        )
        L += cpp_table(table)
        L.append("")
    elif cpp_bench.exists():
        L.append("bench_core gave no JSON:\n\n```\n" + (cpp_err or "") + "\n```\n")
    else:
        L.append(f"`{cpp_bench}` not found: build it with the C++ commands below.\n")

    if comparison:
        labels = list(comparison)
        L.append("### This core against " + ", ".join(labels[1:]) + ", back to back\n")
        L.append(
            f"The same benchmark names in each build; each benchmark is run in every build back to back "
            f"(5 repetitions of ≥ 0.1 s, the order of the builds alternating) before the next, for {rounds} "
            "rounds, so that a change of load hits all builds alike. Ratio: median over the rounds of (this "
            "core's median / the other's median), wall clock; next to it the pooled medians of all rounds "
            "(wall, CPU) and the ratio of the best repetitions (noise only adds time).\n"
        )
        head = (
            "| benchmark | "
            + " | ".join(f"{label} (wall / CPU)" for label in labels)
            + " | "
            + " | ".join(f"this core / {label}" for label in labels[1:])
            + " |"
        )
        L.append(head)
        L.append("|" + "---|" * (1 + len(labels) + len(labels) - 1))
        for name in comparison["this core"]["table"]:
            cells = []
            for label in labels:
                e = comparison[label]["table"].get(name)
                cells.append(f"{fmt_ns(med(e['real']))} / {fmt_ns(med(e['cpu']))}" if e else "–")
            rs = []
            for label in labels[1:]:
                r = ratio(name, label)
                rs.append(f"**{r[2]:.3f}** (pooled {r[0]:.3f} wall, {r[1]:.3f} CPU; best {r[3]:.3f})" if r else "–")
            L.append(f"| `{name}` | " + " | ".join(cells) + " | " + " | ".join(rs) + " |")
        L.append("")
    if counts:
        labels = ["this core"] + list(extras)
        L.append("### Instructions per call (valgrind callgrind)\n")
        L.append(
            "Instructions executed in each benchmark's out-of-line operation per call: independent of the "
            "machine's load, a check of the timings above (not a measure of time: latency, store forwarding "
            "and the pipeline are not in it).\n"
        )
        L.append(
            "| benchmark | "
            + " | ".join(labels)
            + (" | " + " | ".join(f"this core / {l}" for l in labels[1:]) if len(labels) > 1 else "")
            + " |"
        )
        L.append("|" + "---|" * (1 + len(labels) + max(0, len(labels) - 1)))
        for bench, per in counts.items():
            cells = [f"{per[l]:.0f}" if per.get(l) else "–" for l in labels]
            rs = [
                f"{per['this core'] / per[l]:.3f}" if per.get("this core") and per.get(l) else "–" for l in labels[1:]
            ]
            L.append(f"| `{bench}` | " + " | ".join(cells + rs) + " |")
        L.append("")

    L.append("## Real-time loop examples (1 kHz, 2 s)\n")
    L.append(
        "`bench/realtime_loop.cpp` (sleep_until pacing, timer slack 1 ns, no SCHED_FIFO here; the regulator "
        "is called through `checked_step`):\n"
    )
    L.append("```\n" + (rt_cpp_out or "(realtime_loop not built)").replace(str(design_file), "<design>") + "\n```\n")
    L.append(
        "`bench/realtime_loop.py` (time.sleep to the absolute deadline, gc paused; `HinfRegulator.step`, "
        "which is the checked step):\n"
    )
    L.append("```\n" + rt_py_out.replace(str(design_file), "<design>") + "\n```\n")
    L.append(
        "On this shared VM the wake-up latency is the hypervisor's and other tenants', not the regulator's; "
        "on a controller use `realtime_loop --rt` (SCHED_FIFO + mlockall), an isolated core and a PREEMPT_RT kernel. "
        "One step in the paced loop takes longer than in the back-to-back benchmark because caches and branch "
        "predictors go cold during each 1 ms sleep; it is still far inside the period.\n"
    )

    L.append("## Load during the measurements\n")
    L.append(
        f"Before each measurement the script waits up to {args.max_wait:g} s for other processes to use less "
        f"than {QUIET:g} cores, and repeats a measurement during which they used more than {RETRY:g} cores (up "
        "to 3 times, keeping the quietest). Other processes' use (cores) as measured from /proc/stat:\n"
    )
    L.append("| measurement | runs | before (median) | during (median / max) | repeated runs |")
    L.append("|---|---|---|---|---|")
    groups = {}
    for label, before, during, attempts in measure.log:
        groups.setdefault(label.split(":")[0], []).append((before, during, attempts))
    for group, rows in groups.items():
        b, d, a = (np.array(v, dtype=float) for v in zip(*rows))
        L.append(
            f"| {group} | {len(rows)} | {np.median(b):.2f} | {np.median(d):.2f} / {np.max(d):.2f} | "
            f"{int(np.sum(a > 1))} |"
        )
    L.append(
        "\nThis VM shares its host: steal time and the neighbours' cache and memory traffic are invisible "
        "from inside and can slow a run by 10–30 % with no other process in the VM, so single figures "
        "drift between runs; compare builds only back to back (the comparison above) or by instruction "
        "counts.\n"
    )

    L.append("## Release flags (chosen deliberately)\n")
    L.append(
        "- `-O3`: full optimisation of the fixed-size Eigen code (set on `nlhinf::core` for Release, the default "
        "build type; CMake adds `-DNDEBUG`)."
    )
    L.append("- `-DEIGEN_NO_DEBUG`: Eigen's bounds and size asserts off in the hot path (kept on in the C++ tests).")
    L.append(
        "- no `-ffast-math`: it implies `-ffinite-math-only`, under which the divergence check "
        "`!(|s| <= bound)` may no longer see NaN, and it reorders sums, which would break bit-parity with "
        "the numpy oracle and the bit-identity of batch and single runs."
    )
    L.append(
        "- no `-march=native` by default: wheels must run on any x86-64. `-DNLHINF_NATIVE=ON` adds it "
        "(measured by hand for issue #5 on the old core: about 12 % off the closed-loop step on this machine); "
        "its results differ in the last bits from a portable build (AVX packet sizes change Eigen's summation "
        "order, and GCC contracts a·b + c into FMA in C++ by default), so native builds are bit-identical only "
        "to themselves."
    )
    L.append(
        "- `-fno-math-errno` was measured and gives nothing here (GCC already fuses sin/cos of q2 into sincos), "
        "so it is not used.\n"
    )

    L.append("## Reproduce\n")
    L.append("```sh")
    L.append(
        "cmake -S . -B build/cpp -G Ninja -DCMAKE_BUILD_TYPE=Release && cmake --build build/cpp "
        "&& (cd build/cpp && ctest --output-on-failure)"
    )
    L.append("build/cpp/bench/bench_core            # C++ micro-benchmarks (--design=FILE, Google Benchmark flags)")
    L.append("build/cpp/bench/realtime_loop         # 1 kHz loop for 2 s (--seconds S, --rate HZ, --rt, --fault-at K)")
    L.append("cmake -S . -B build/dev -G Ninja -DNLHINF_PYTHON=ON -DNLHINF_TESTS=OFF -DNLHINF_BENCH=OFF \\")
    L.append(
        "      -DPython_EXECUTABLE=$PWD/.venv/bin/python -Dpybind11_DIR=$(.venv/bin/python -m pybind11 --cmakedir) "
        "&& cmake --build build/dev"
    )
    L.append("PYTHONPATH=python .venv/bin/python bench/bench_python.py   # writes bench/RESULTS.md (--quick: faster)")
    L.append(
        "#   --extra-cpp-bench 'old core=/path/to/bench_core' --callgrind: back-to-back comparison, instruction counts"
    )
    L.append("PYTHONPATH=python .venv/bin/python bench/realtime_loop.py")
    L.append("```")
    Path(args.out).write_text("\n".join(L) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
