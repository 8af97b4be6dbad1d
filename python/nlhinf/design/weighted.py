"""A weighted H∞ design from a handful of numbers: the entry point for tuners.

:func:`weighted_design` builds the :class:`~nlhinf.Problem` with :class:`~nlhinf.Weights` from a
parameter mapping or vector, finds γ* and returns the verified design at γ = gamma_factor·γ*;
:func:`nlhinf.control.hinf_kinds.weighted_regulator` wraps it in an :class:`~nlhinf.HinfRegulator` (initial estimate at
the measurement, the plant's torque limits). :data:`PARAMETERS` names the tunable numbers,
:data:`BOUNDS` gives ranges in which the paper's arm gives stable, well-posed designs at a 1 ms
controller period, and :data:`DEFAULT_PARAMETERS` is a hand-tuned starting point for the paper's
arm with |τ_i| ≤ 40 N m (see the values' comment for what it reaches).

Which combinations fail, and how:

- v_bar = 0 (no friction leak): :class:`~nlhinf.InfeasibleProblemError` at once (formulation §4);
- W_n very small against W_d (noise ≲ 3e-4 with torque ≈ 1): the observer becomes too fast for
  RK4 at the controller period: :class:`~nlhinf.errors.RegulatorTooFastError` here (instead of a
  DivergenceError in the first simulated steps);
- W_e, W_i or 1/W_u so large that γ* leaves [1e-8, 1e8]: :class:`~nlhinf.GammaRangeError`;
- gamma_factor < 1 (γ below γ*): refused (ParameterError);
- the exact-integrator regulator not stabilizing the synthesis model: SynthesisError (not seen
  for δ ≤ 1e-2 within :data:`BOUNDS`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .. import _validate as check
from ..errors import ParameterError, RegulatorTooFastError, SynthesisError
from ..models.plant import Plant
from .hinf import Design, gamma_iteration
from .problem import Problem
from .weights import Weights

#: The tunable numbers, in the order of a parameter vector.
PARAMETERS = ("u", "e", "v", "i", "noise", "torque", "friction", "gamma_factor")

#: Sensible ranges (natural units; search them in log scale, except v, which may be 0). What
#: each does on the paper's arm, measured by halving and doubling one of DEFAULT_PARAMETERS:
BOUNDS = {
    "u": (1e-3, 0.3),  # W_u: smaller → more gain, longer at the torque limit, faster
    #   regulator (×0.5: 9.5 % overshoot, |λ|·T 1.8); larger → slower
    "e": (5.0, 300.0),  # W_e [1/rad]: ×2 → joint 1 overshoots 31 %; ×0.5 → settles in 2 s
    "v": (0.0, 10.0),  # W_v [s/rad]: damping; ×0.5 → 11 % overshoot, ×2 → 1.6 s
    "i": (1.0, 300.0),  # W_i [1/(rad s)]: ×0.5 → faster step but 2.7e-5 rad left at 20 s;
    #   ×2 → 1 s settling; sets how fast offsets (w1, ±20 % gravity) go
    "noise": (5e-4, 3e-2),  # W_n [rad]: observer speed; too small → RegulatorTooFastError at 1 ms
    "torque": (0.1, 10.0),  # W_d [N m]: hardly changes the response here
    "friction": (0.01, 1000.0),  # W_f: the friction estimate's speed; γ* ≈ 89·W_f. Below ~10 the
    #   Dahl ramp of case 2 and plant errors are removed slowly (W_f =
    #   0.11: 1.1e-3 rad in case 2, ±20 % settling median 1.2 s); above
    #   ~100 little changes; sensor noise reaches τ more (×1.5–3 rms)
    "gamma_factor": (1.05, 5.0),  # γ / γ*: hardly changes the response; near 1 is near-singular
}

#: Tuned by hand (with small scripted scans) for the paper's arm, q_d = (0.1, 0.3), |τ_i| ≤ 40 N m,
#: 1 ms controller period, initial estimate at the measurement, no friction compensation.
#: Measured: case 1 settles (2 %) in 0.438 / 0.257 s with 3.0 / 1.7 % overshoot, final error
#: 4.9e-7 rad, |τ| at the limit for 0.32 s; case 2 (w = 0.1, +5 % plant) |q − q_d + w0| = 1.7e-5
#: rad at 20 s; 200 plants ±20 %: none diverges, settling ≤ 0.99 s (median 0.53 s), overshoot
#: ≤ 10.5 % (199 of 200 ≤ 10 %), |e(20 s)| ≤ 6e-7 rad. tests/test_weighted_hinf.py checks the
#: case targets and 40 of the plants.
DEFAULT_PARAMETERS = {
    "u": 0.0033,
    "e": 21.0,
    "v": 1.0,
    "i": 10.0,
    "noise": 1.5e-3,
    "torque": 0.2,
    "friction": 300.0,
    "gamma_factor": 2.0,
}

#: Largest accepted (controller period)·(regulator speed): RK4's real-axis stability limit is 2.79.
RK4_SPEED_LIMIT = 2.0


def parameters(params=None) -> dict:
    """The full parameter mapping: DEFAULT_PARAMETERS updated by ``params`` (a mapping with keys
    from PARAMETERS, or a sequence of len(PARAMETERS) numbers in that order)."""
    out = dict(DEFAULT_PARAMETERS)
    if params is None:
        return out
    if isinstance(params, Mapping):
        unknown = set(params) - set(PARAMETERS)
        if unknown:
            raise ParameterError("params", dict(params), f"unknown key(s) {sorted(unknown)}; known: {PARAMETERS}")
        out.update(params)
    else:
        vec = check.array(params, "params")
        if vec.shape != (len(PARAMETERS),):
            raise ParameterError(
                "params",
                params,
                f"must be a mapping or a vector of {len(PARAMETERS)} numbers in the order {PARAMETERS}",
            )
        out.update(zip(PARAMETERS, vec.tolist()))
    return out


def _weighted_problem(plant_or_problem, q_d, weights: Weights, eps, v_bar) -> Problem:
    """The problem with these weights: a Problem's plant, q_d, ε and v̄ (unless given), or a
    Plant's at q_d (ε = 0.8, v̄ = 0.05 unless given)."""
    if isinstance(plant_or_problem, Problem):
        if q_d is not None:
            raise ParameterError("q_d", q_d, "give it with a Plant, not with a Problem (whose q_d is used)")
        base = plant_or_problem
        return Problem(
            base.plant,
            base.q_d,
            eps=base.eps if eps is None else eps,
            v_bar=base.v_bar if v_bar is None else v_bar,
            weights=weights,
        )
    elif isinstance(plant_or_problem, Plant):
        if q_d is None:
            raise ParameterError("q_d", None, "is required with a Plant")
        return Problem(
            plant_or_problem,
            q_d,
            eps=0.8 if eps is None else eps,
            v_bar=0.05 if v_bar is None else v_bar,
            weights=weights,
        )
    else:
        raise TypeError(f"plant_or_problem={plant_or_problem!r}: must be a Plant or a Problem")


def weighted_design(
    plant_or_problem,
    q_d=None,
    params=None,
    *,
    eps: float | None = None,
    v_bar=None,
    period: float | None = 1e-3,
    rtol: float = 1e-4,
) -> Design:
    """The verified weighted design at γ = gamma_factor·γ*.

    Parameters
    ----------
    plant_or_problem : Plant or Problem
        The plant to design for (with q_d), or a Problem whose plant, q_d, ε and v̄ are used
        (its weights are replaced).
    q_d : array_like (n,), optional
        The target; required with a Plant, must be omitted with a Problem.
    params : mapping or sequence, optional
        See :func:`parameters`; missing keys take :data:`DEFAULT_PARAMETERS`.
    eps, v_bar : optional
        ε and v̄ (defaults: the problem's, else 0.8 and 0.05).
    period : float or None
        Controller period [s] the regulator will run at (default 1 ms): refuses a design whose
        regulator is too fast for RK4 at it (RegulatorTooFastError). None: no check. The check
        is RK4's; :func:`~nlhinf.control.hinf_kinds.weighted_regulator` builds the exponential
        regulator, exact for the linear part at any period, whose loop limit
        :func:`nlhinf.analysis.sampled_data.analyze` gives (kept so that the tuner's search space
        and every RK4 use stay as they were).
    rtol : float
        Relative tolerance of γ*.

    Returns
    -------
    Design

    Raises
    ------
    ParameterError, TypeError
        A bad parameter (named).
    InfeasibleProblemError, GammaRangeError, SynthesisError, RegulatorTooFastError
        See the module docstring.
    """
    p = parameters(params)
    factor = check.real_scalar(p["gamma_factor"], "params.gamma_factor")
    if not factor >= 1.0 + 1e-3:
        raise ParameterError("params.gamma_factor", factor, "must be >= 1.001 (γ above γ*)")
    weights = Weights(**{k: p[k] for k in PARAMETERS if k != "gamma_factor"})
    problem = _weighted_problem(plant_or_problem, q_d, weights, eps, v_bar)
    try:
        search = gamma_iteration(problem, rtol=rtol)
        design = search.design(factor * search.gamma_star)
    except SynthesisError as exc:  # name what the caller wrote: the parameters outside BOUNDS
        raise _naming_outside_bounds(exc, p) from None
    if period is not None:
        period = check.positive(period, "period")
        speed = design.regulator_speed
        if speed * period > RK4_SPEED_LIMIT:
            error = RegulatorTooFastError(
                f"the regulator's fastest mode, |λ| = {speed:.4g} 1/s, is too fast for its RK4 step at the "
                f"controller period {period:g} s (|λ|·T = {speed * period:.3g} > {RK4_SPEED_LIMIT:g}): raise "
                "params.noise (W_n), lower params.torque/params.friction, or shorten the period",
                speed,
                period,
                RK4_SPEED_LIMIT,
            )
            raise _naming_outside_bounds(error, p)
    return design


def _naming_outside_bounds(exc: SynthesisError, p: dict) -> SynthesisError:
    """The synthesis error with the parameters outside :data:`BOUNDS` named (value and range):
    the failure is about a derived quantity, the cause most likely one of them."""
    outside = [
        f"params.{k} = {_shown(p[k])} (outside [{BOUNDS[k][0]:g}, {BOUNDS[k][1]:g}])"
        for k in BOUNDS
        if k in p and not BOUNDS[k][0] <= np.min(p[k]) <= np.max(p[k]) <= BOUNDS[k][1]
    ]
    if outside and exc.args and isinstance(exc.args[0], str):
        exc.args = (exc.args[0] + "; given outside the ranges known to work: " + ", ".join(outside),) + exc.args[1:]
    return exc


def _shown(value) -> str:
    """A weight as given: one number, or one per joint."""
    return f"{value:g}" if np.ndim(value) == 0 else "(" + ", ".join(f"{v:g}" for v in value) + ")"


__all__ = [
    "PARAMETERS",
    "BOUNDS",
    "DEFAULT_PARAMETERS",
    "RK4_SPEED_LIMIT",
    "parameters",
    "weighted_design",
]
