"""The ``nlhinf`` command: reproduce the paper's study, synthesize a design, simulate a scenario.

A thin layer over the Python API (nlhinf.study, nlhinf.design, nlhinf.sim).

Every failure is one line on standard error, ``nlhinf <command>: error: <what>``, naming the
argument, scenario key or path at fault and quoting at most a short prefix of its value; the
traceback is shown only with ``--debug``. Exit status:

  0    success
  1    the run failed: the simulation diverged (the message gives the time and the state), a
       numerical failure, an error while writing, or an internal error (a bug: re-run with
       --debug and report the traceback)
  2    the input was refused: bad arguments, a bad scenario file, an output path that cannot
       be used (a file, a dangling symbolic link, a folder without permission, files of the same
       name without --force), or a problem without a design (γ ≤ γ*, infeasible)
  130  interrupted (Ctrl-C); 143: terminated (SIGTERM). Nothing is left half-written.

Output is all or nothing: the files of a command are staged and moved into ``--out`` only when
all of them are complete (see nlhinf._files).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import warnings
from dataclasses import replace

import numpy as np

from . import _validate as check
from ._files import (
    OutputError,
    Terminated,
    check_output_dir,
    check_output_file,
    check_output_target,
    shown_path,
    staged_output,
    write_text_atomic,
)
from .errors import (
    ControllerFault,
    DivergenceError,
    FileError,
    GammaRangeError,
    GammaTooSmallError,
    InfeasibleProblemError,
    ParameterError,
    SynthesisError,
)
from .errors import short_repr as _short
from .progress import Progress

EXIT_OK, EXIT_FAILED, EXIT_REFUSED, EXIT_INTERRUPTED = 0, 1, 2, 130

#: Longest message printed (a message is never the place for a whole value).
MESSAGE_MAX = 2000

#: Length [s] of the L2-gain experiment's runs in ``reproduce`` (the longer ones run 4 times this).
L2_HORIZON = 60.0

SIMULATE_FILES = ("trajectory.npz", "trajectory.csv", "summary.json")
REPRODUCE_FILES = ("figure1.png", "case1.npz", "case1.csv", "case2.npz", "case2.csv", "summary.json", "report.md")


class _Refused(Exception):
    """Bad command-line input found by the CLI itself (argparse or the checks below)."""

    def __init__(self, prog: str, message: str):
        self.prog = prog
        super().__init__(message)


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one line (no usage block): raised, printed by main."""

    def error(self, message):
        raise _Refused(self.prog, f"{message} (see {self.prog} --help)")


# --------------------------------------------------------------------------- argument types


def _number(text: str) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected a number, got {_short(text)}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {_short(text)}")
    return value


def _integer(text: str) -> int:
    try:
        return int(text, 10)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected an integer, got {_short(text)}") from None


def _path(text: str) -> str:
    if not text:
        raise argparse.ArgumentTypeError("expected a path, got an empty string")
    if "\x00" in text:
        raise argparse.ArgumentTypeError(f"a path cannot contain a NUL character, got {_short(text)}")
    return text


# --------------------------------------------------------------------------- output helpers


def _say(text: str = "") -> None:
    """Print to stdout, also when it cannot encode every character (γ on an ASCII terminal)."""
    try:
        print(text)
    except UnicodeEncodeError:
        enc = getattr(sys.stdout, "encoding", None) or "ascii"
        print(text.encode(enc, "backslashreplace").decode(enc, "replace"))


def _one_line(message: str) -> str:
    """A message as one printable line of at most MESSAGE_MAX characters: lines joined, control
    characters escaped, words longer than 200 characters (a value) shortened in the middle (a
    path keeps its file name: nlhinf._files.shown_path writes at most 130)."""
    words = []
    for word in " ".join(part.strip() for part in str(message).splitlines() if part.strip()).split(" "):
        words.append(word if len(word) <= 200 else word[:120] + "..." + word[-77:])
    text = " ".join(words)
    text = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)
    return text if len(text) <= MESSAGE_MAX else text[: MESSAGE_MAX - 3] + "..."


def _error(prog: str, message: str) -> None:
    try:
        sys.stderr.write(f"{prog}: error: {_one_line(message)}\n")
        sys.stderr.flush()
    except (OSError, ValueError, AttributeError):  # no usable stderr: nothing more to do
        pass


def _warning_line(prog: str):
    def show(message, category, filename, lineno, file=None, line=None):
        try:
            sys.stderr.write(f"{prog}: warning: {_one_line(f'{category.__name__}: {message}')}\n")
        except (OSError, ValueError, AttributeError):
            pass

    return show


def _wrote(out, names, replaced) -> str:
    text = f"wrote {out}/: {', '.join(names)}"
    return text + (f" (replaced {', '.join(replaced)})" if replaced else "")


class _OptionNames:
    """Maps the names in ParameterError messages to what the user wrote: the option, or the
    ``[table] key`` of the file, that set the argument (the one key-to-message mapping of a
    command: the API's names reach the user as the user's own)."""

    def __init__(self, table: dict):
        self.table = table

    def rename(self, exc: ParameterError) -> str:
        option = self.table.get(exc.name)
        if not option:
            return str(exc)
        value = exc.value.tolist() if isinstance(exc.value, np.ndarray) else exc.value
        return f"{option}{' =' if option.startswith('[') else ''} {_short(value)}: {exc.rule}"


# --------------------------------------------------------------------------- commands


def _reproduce(args) -> int:
    from .models.plant import Plant
    from .sim.disturbance import steps_for
    from .study.paper import reproduce

    # the values are checked before the minutes of work, as the API would check them later
    check.integer(args.seed, "seed", minimum=0)
    steps_for(args.horizon, args.dt)
    try:
        steps_for(4 * L2_HORIZON, args.dt)
    except ParameterError as exc:
        raise ParameterError(
            "dt", args.dt, f"the L2-gain experiment runs {4 * L2_HORIZON:g} s at this step: {exc.rule}"
        ) from None
    if args.variation == "random":
        Plant().varied("random", seed=args.seed)
    replaced = check_output_dir(args.out, REPRODUCE_FILES, replace=args.force)
    with Progress(6) as progress:
        study = reproduce(
            None,
            horizon=args.horizon,
            dt=args.dt,
            variation=args.variation,
            seed=args.seed,
            l2_horizon=L2_HORIZON,
            progress=progress,
        )
        progress.step("writing files")
        with staged_output(args.out, names=REPRODUCE_FILES, replace=args.force) as tmp:
            study.write(tmp)
    s = study.summary()
    _say(
        f"γ* = {s['gamma_star']:.6g} (paper: ≃ 100)   design γ = {s['design']['gamma']:g}, ε = {s['design']['eps']:g}, "
        f"ρ = {s['design']['rho']:g}, v̄ = {s['design']['v_bar']}"
    )
    _say(
        f"residuals (13) {s['design']['residual_13']:.1e}  (14) {s['design']['residual_14']:.1e};  printed P/Z: "
        f"(13) {s['paper_comparison']['min_residual_13']:.3g}  (14) {s['paper_comparison']['min_residual_14']:.3g} "
        "(do not reproduce)"
    )
    _say(f"{'case':<14}{'max|q-q_d| end':>16}{'settled (2%)':>16}{'peak|u|':>10}{'peak|tau|':>11}{'energy ratio':>14}")
    for name, c in s["cases"].items():
        settled = "yes" if all(t is not None for t in c["settling_time_2pct"]) else "no"
        ratio = c["energy_ratio"]
        _say(
            f"{name:<14}{c['max_abs_final_error']:>16.4g}{settled:>16}{max(c['peak_abs_u']):>10.4g}"
            f"{max(c['peak_abs_tau']):>11.4g}{'— (w = 0)' if ratio is None else f'{ratio:.4g}':>14}"
        )
    l2 = s["l2_gain"]
    _say(
        f"L2 from equilibrium: worst ratio {l2['worst_ratio']:.4g} ({l2['worst_experiment']}) vs γ = {l2['gamma']:g}; "
        f"linear H∞ norm (synthesis model) {l2['hinf_norm_synthesis_model']:.4g}"
    )
    _say(_wrote(args.out, REPRODUCE_FILES, replaced))
    return EXIT_OK


def _synthesize(args) -> int:
    from .design.problem import Problem
    from .models.plant import PAPER_Q_DESIRED, Plant
    from .study.scenario import load_scenario

    if args.out:
        check_output_file(args.out)
        check_output_target(args.out, replace=args.force)
    scenario = load_scenario(args.plant) if args.plant else None
    plant = scenario.plant if scenario else Plant()
    # the target: --q-d, else the scenario file's [target] q_d, else the paper's
    q_d = args.q_d if args.q_d is not None else (scenario.q_d if scenario else PAPER_Q_DESIRED)
    problem = Problem(plant, q_d, rho=args.rho, eps=args.eps, v_bar=args.v_bar)
    design = problem.synthesize(args.gamma)
    search = None
    if not args.no_gamma_star:
        with Progress(1) as progress:
            progress.step("γ-iteration")
            search = problem.gamma_iteration(rtol=args.rtol)
    if args.format == "txt":  # 72 numbers, P then Z row by row: read by bench/closed_loop_example
        text = "\n".join(" ".join(f"{v:.17g}" for v in row) for row in np.vstack([design.P, design.Z])) + "\n"
    else:
        text = (
            json.dumps(
                {
                    "gamma": design.gamma,
                    "eps": design.eps,
                    "rho": design.rho,
                    "v_bar": design.v_bar,
                    "q_d": list(design.q_d),
                    "gamma_star": None if search is None else search.gamma_star,
                    "state_labels": list(design.model.state_labels),
                    "P": design.P.tolist(),
                    "Z": design.Z.tolist(),
                    "residual_13": design.residual_P,
                    "residual_14": design.residual_Z,
                    "state_feedback_gain": design.state_feedback_gain.tolist(),
                    "observer_gain": design.observer_gain.tolist(),
                },
                indent=2,
                allow_nan=False,
            )
            + "\n"
        )
    if args.out:
        write_text_atomic(args.out, text, replace=args.force)
    else:
        sys.stdout.write(text)
        sys.stdout.flush()
    return EXIT_OK


def _simulate(args) -> int:
    from .sim.disturbance import steps_for
    from .study.paper import run_case
    from .study.scenario import load_scenario, paper_case

    scenario = load_scenario(args.scenario) if args.scenario else paper_case(args.case)
    overrides = {k: v for k, v in (("horizon", args.horizon), ("dt", args.dt)) if v is not None}
    if overrides:
        scenario = replace(scenario, **overrides)
        try:
            steps_for(scenario.horizon, scenario.dt)
        except ParameterError as exc:  # name the option given (for horizon/dt rules: the one given)
            culprit = exc.name if exc.name in overrides else next(iter(overrides))
            raise _Refused(f"nlhinf {args.command}", f"--{culprit} {_short(overrides[culprit])}: {exc.rule}") from None
    names = SIMULATE_FILES + (("trajectory.png",) if args.plot else ())
    replaced = check_output_dir(args.out, names, replace=args.force)
    with Progress(2) as progress:
        progress.step("design" if scenario.controller == "hinf" else "controller")
        controller = scenario.make_controller()
        progress.step(f"simulating {scenario.horizon:g} s")
        case = run_case(scenario, controller)
    r = case.result
    with staged_output(args.out, names=names, replace=args.force) as tmp:
        r.to_npz(tmp / "trajectory.npz")
        r.to_csv(tmp / "trajectory.csv")
        (tmp / "summary.json").write_text(json.dumps({"scenario": scenario.name, **case.summary}, indent=2) + "\n")
        if args.plot:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt

            axes = r.plot()
            axes[0].figure.tight_layout()
            axes[0].figure.savefig(tmp / "trajectory.png", dpi=110)
            plt.close(axes[0].figure)
    _say(
        f"{scenario.name}: max|q - q_d| at {scenario.horizon:g} s = {case.summary['max_abs_final_error']:.4g} rad; "
        f"settling {', '.join(case.summary['settling_text'])}"
    )
    _say(_wrote(args.out, names, replaced))
    return EXIT_OK


OPTION_NAMES = {
    "reproduce": _OptionNames({"horizon": "--horizon", "dt": "--dt", "seed": "--seed", "variation": "--variation"}),
    "synthesize": _OptionNames(
        {"rho": "--rho", "gamma": "--gamma", "eps": "--eps", "v_bar": "--v-bar", "q_d": "--q-d", "rtol": "--rtol"}
    ),
    # simulate(...)'s arguments as the scenario file's keys (study.paper.run_case passes them)
    "simulate": _OptionNames(
        {
            "q0": "[initial] q",
            "v0": "[initial] v",
            "s0": "[initial] s",
            "controller_state0": "[initial] xi",
            "horizon": "[simulation] horizon",
            "dt": "[simulation] dt",
            "control_every": "[simulation] control_every",
            "state_bound": "[simulation] state_bound",
        }
    ),
}


def build_parser() -> argparse.ArgumentParser:
    debug_help = "show the Python traceback of an error (for a bug report)"
    parser = _Parser(
        prog="nlhinf",
        description=__doc__.splitlines()[0].replace("``", ""),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("--debug", action="store_true", help=debug_help)
    common = _Parser(add_help=False)  # --debug after the command too, not resetting it
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=debug_help)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    fmt = argparse.ArgumentDefaultsHelpFormatter
    force_help = "replace files of the same name in --out (otherwise they are refused)"

    p = sub.add_parser(
        "reproduce",
        help="the paper's study: γ*, design at γ = 350, cases 1 and 2, Figure 1, report",
        formatter_class=fmt,
        parents=[common],
        description="Run the γ-iteration at ρ = 1.45, ε = 0.8, design at γ = 350, simulate the "
        "paper's two cases in C++, the L2-gain experiment, and write figure1.png, "
        "case1/2.npz/.csv, summary.json and report.md.",
    )
    p.add_argument("--out", type=_path, default="results/paper", help="output folder")
    p.add_argument("--force", action="store_true", help=force_help)
    p.add_argument("--horizon", type=_number, default=20.0, help="simulated time of each case [s]")
    p.add_argument("--dt", type=_number, default=1e-3, help="plant step [s]")
    p.add_argument(
        "--variation",
        choices=["+5%", "-5%", "random"],
        default="+5%",
        help="parameter variation of case 2 (the paper gives no sign)",
    )
    p.add_argument("--seed", type=_integer, default=0, help="seed (>= 0) of a random variation and of the L2 noise")
    p.set_defaults(func=_reproduce)

    p = sub.add_parser(
        "synthesize",
        help="a design (P, Z) for given ρ, γ, ε, v̄, q_d as JSON (or txt)",
        formatter_class=fmt,
        parents=[common],
        description="Solve (13)-(14) at one γ, check C1/C2, and also find γ* by bisection.",
    )
    p.add_argument("--rho", type=_number, default=1.45, help="position weight ρ > 0")
    p.add_argument("--gamma", type=_number, default=350.0, help="attenuation level γ > γ*")
    p.add_argument("--eps", type=_number, default=0.8, help="ε ≥ 0 of (13)-(14)")
    p.add_argument("--v-bar", type=_number, default=0.05, help="joint speed of the Dahl synthesis leak [rad/s], ≥ 0")
    p.add_argument(
        "--q-d",
        type=_number,
        nargs="+",
        default=None,
        metavar="Q",
        help="target [rad], one per joint (default: the --plant file's [target] q_d, else 0.1 0.3)",
    )
    p.add_argument("--plant", type=_path, metavar="TOML", help="take [robot] and [friction] from this scenario file")
    p.add_argument("--rtol", type=_number, default=1e-4, help="relative tolerance of γ*")
    p.add_argument("--no-gamma-star", action="store_true", help="skip the γ-iteration")
    p.add_argument(
        "--format",
        choices=["json", "txt"],
        default="json",
        help="txt: the 72 numbers of P and Z for bench/closed_loop_example",
    )
    p.add_argument("--out", type=_path, metavar="FILE", help="write here instead of standard output")
    p.add_argument("--force", action="store_true", help="replace the --out file if it exists (otherwise refused)")
    p.set_defaults(func=_synthesize)

    p = sub.add_parser(
        "simulate",
        help="run a scenario from a TOML file (default: the paper's case)",
        formatter_class=fmt,
        parents=[common],
        description="Design at the scenario's [design] values and simulate it in C++. Keys: see "
        "nlhinf.study.scenario (tables robot, friction, controller, design, target, "
        "initial, disturbance, variation, simulation).",
    )
    p.add_argument("scenario", nargs="?", type=_path, help="scenario TOML file")
    p.add_argument("--case", type=_integer, choices=[1, 2], default=1, help="built-in paper case when no file is given")
    p.add_argument("--horizon", type=_number, help="override the horizon [s]")
    p.add_argument("--dt", type=_number, help="override the plant step [s]")
    p.add_argument("--out", type=_path, default="results/simulate", help="output folder")
    p.add_argument("--force", action="store_true", help=force_help)
    p.add_argument("--plot", action="store_true", help="also write trajectory.png")
    p.set_defaults(func=_simulate)

    from .commands import campaign, compare, identify, tune

    tune.add_parser(sub)
    compare.add_parser(sub)
    campaign.add_parser(sub)
    identify.add_parser(sub)
    return parser


# --------------------------------------------------------------------------- the one handler


def _divergence(exc: DivergenceError) -> str:
    text = str(exc)
    last = np.asarray(getattr(exc, "last_state", ()), dtype=float).ravel()
    if last.size >= 6:  # the plant's (e, v, s) of 2 joints first, then the controller's state
        labels = ("e1", "e2", "v1", "v2", "s1", "s2")
        text += "; last state within the bound: " + ", ".join(f"{k} = {v:.4g}" for k, v in zip(labels, last[:6]))
    return text + " (the closed loop left its state bound from this start; see [simulation] state_bound)"


def _classify(exc: BaseException, command: str) -> tuple[int, str]:
    """(exit status, message) of an exception that reached the top."""
    if isinstance(exc, _Refused):
        return EXIT_REFUSED, str(exc)
    if isinstance(exc, OutputError):  # every output path of a command is its --out
        return EXIT_REFUSED, f"--out {exc}"
    if isinstance(exc, FileError):
        return EXIT_REFUSED, str(exc)
    if isinstance(exc, ParameterError):
        names = OPTION_NAMES.get(command)
        return EXIT_REFUSED, names.rename(exc) if names else str(exc)
    if isinstance(exc, (GammaTooSmallError, InfeasibleProblemError, GammaRangeError)):
        return EXIT_REFUSED, str(exc)
    if isinstance(exc, DivergenceError):
        return EXIT_FAILED, _divergence(exc)
    if isinstance(exc, (SynthesisError, ControllerFault)):
        return EXIT_FAILED, str(exc)
    if isinstance(exc, MemoryError):  # every stored step costs memory in these two; elsewhere no advice
        advice = " (use a shorter horizon or a larger dt)" if command in ("simulate", "reproduce") else ""
        return EXIT_FAILED, "out of memory" + advice
    if isinstance(exc, OSError):
        where = f"{shown_path(exc.filename)}: " if getattr(exc, "filename", None) else ""
        return EXIT_FAILED, f"{where}{(exc.strerror or str(exc) or type(exc).__name__)}"
    return EXIT_FAILED, (
        f"internal error ({type(exc).__name__}: {_short(str(exc))}); this is a bug: "
        f"re-run with --debug and report the traceback"
    )


def main(argv=None) -> int:
    """Run the command line ``argv`` (default: sys.argv[1:]); returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    prog, debug = "nlhinf", "--debug" in argv
    try:
        args, extra = build_parser().parse_known_args(argv)
        prog, debug = f"nlhinf {args.command}", args.debug
        if extra:  # reported by the command's name, like its other argument errors
            raise _Refused(prog, f"unrecognized arguments: {_short(' '.join(extra))} (see {prog} --help)")
        with warnings.catch_warnings():
            if not debug:  # a library warning is one line, not a source excerpt
                warnings.showwarning = _warning_line(prog)
            return args.func(args)
    except _Refused as exc:
        _error(exc.prog, str(exc))
        return EXIT_REFUSED
    except KeyboardInterrupt:
        if debug:
            raise
        return EXIT_INTERRUPTED
    except Terminated as exc:
        return 128 + exc.signum
    except SystemExit:  # --help, --version: argparse's own exit
        raise
    except BrokenPipeError:  # the reader of our output went away: nothing to say to it
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return EXIT_FAILED
    except Exception as exc:  # noqa: BLE001 - the one place every error becomes one line
        if debug:
            raise
        status, message = _classify(exc, prog.split(" ", 1)[-1])
        _error(prog, message)
        return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
