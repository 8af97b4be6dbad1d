"""The nonlinear H∞ regulator (33)–(34), weighted (formulation §10), as a controller backed by the C++ core."""

from __future__ import annotations

import numpy as np

from .. import _validate as check
from ..design.hinf import Design
from ..errors import ParameterError
from ..models.plant import Plant
from .base import Controller, core_class

INITIAL_ESTIMATES = ("zero", "measurement")
INTEGRATORS = ("rk4", "exponential")
#: The period [s] an exponential-integrator regulator is built for when none is given: the
#: package's controller period (simulate's default dt, weighted_design's default period).
DEFAULT_PERIOD = 1e-3
#: |dt − T| ≤ PERIOD_RTOL·T is the regulator's period T (rounding of dt·control_every only).
PERIOD_RTOL = 1e-9


class HinfRegulator(Controller):
    """Observer-based nonlinear H∞ output feedback (paper (33)–(34), formulation §7 and §10).

    ``ξ̇ = f1(ξ) + f2(ξ) + g2(ξ)(τ_a − G(q_d)) + γ⁻² g̃1g̃1ᵀ P ξ + L (y − q_d − ê)``,
    ``u = −W_u⁻² g2(ξ)ᵀ P ξ``, ``τ_a = sat(G(q_d) + u [+ F(v̂, ŝ)])``, with g̃1 = g1 diag(W_n, W_d,
    W_f), L = Z[:3n, :n] W_n⁻² and, with integral action, ξ = (ê, v̂, ŝ, σ) where σ is the exact
    integral of y − q_d (the δ → 0 limit of the design's estimate). With the paper's design and
    defaults this is (33)–(34) exactly: ξ(0) = 0, τ = G(q_d) + u. See
    ``cpp/include/nlhinf/control/hinf_regulator.hpp`` for the derivation.

    Parameters
    ----------
    design : Design
        A verified synthesis result (:func:`nlhinf.synthesize`): P, Z, γ and, through its
        problem, the nominal plant, q_d and the weights.
    initial_estimate : {"zero", "measurement"}
        ξ(0) = 0 (the paper's, default), or ê(0) = y(0) − q_d from the first measurement
        (v̂ = ŝ = σ = 0).
    friction_compensation : bool
        Add the observer's friction torque F(v̂, ŝ) of the nominal model to τ. Outside the H∞
        argument: the design's γ bounds nothing for it. Default False.
    torque_limit : None, float or array_like (n,)
        |τ_i| ≤ torque_limit_i [N m] (> 0, inf: none) in the controller: the observer is driven
        by the clipped torque and the integrator does not wind up (conditional integration).
        None (default): the design plant's ``torque_limit`` (none if it has none).
    anti_windup : bool
        Conditional integration while the torque is clipped (default True). False integrates
        regardless (for comparison only).
    integrator : {"rk4", "exponential"}, optional
        How ξ advances over a period with y held. "exponential": the linear part at q_d exactly
        (e^{A_L T} and φ-functions fixed for the period T), the nonlinear remainder at second
        order (ETD2RK, formulation §11). "rk4": one RK4 step of the continuous-time regulator
        (the paper's reproduction). Default: "rk4" for a design of the paper's form
        (``Problem.paper_form``), "exponential" for every other (weighted) design.
    period : float, optional
        The controller period T [s] the regulator is built for; ``step`` and ``simulate`` refuse
        any other (relative tolerance :data:`PERIOD_RTOL`); :meth:`at_period` re-builds it for
        another. Default: :data:`DEFAULT_PERIOD` (1 ms) for the exponential integrator; none for
        RK4 (it then steps at whatever dt it is given, as the paper's continuous-time regulator,
        up to :attr:`rk4_dt_limit`, beyond which RK4 would turn a decaying mode into a growing one).

    Raises
    ------
    TypeError
        design not a Design, an option of the wrong type.
    ParameterError
        An option out of range (the message names it).

    Examples
    --------
    >>> import nlhinf
    >>> design = nlhinf.Problem.paper().synthesize(gamma=350.0)
    >>> reg = nlhinf.HinfRegulator(design)
    >>> tau = reg.step(y=(0.0, 0.0), dt=1e-3)   # τ_k = G(q_d) + u(ξ_k), then ξ advances
    """

    design: Design | None  # None for a regulator made by from_matrices

    def __init__(
        self,
        design: Design,
        initial_estimate: str = "zero",
        friction_compensation: bool = False,
        torque_limit=None,
        anti_windup: bool = True,
        *,
        integrator: str | None = None,
        period: float | None = None,
    ):
        if not isinstance(design, Design):
            raise TypeError(
                f"design={design!r}: must be a Design (nlhinf.synthesize); "
                "for given matrices use HinfRegulator.from_matrices"
            )
        self.design = design
        w = design.model.weights
        self.rho = design.rho if design.problem.paper_form else None
        limit = design.plant.limits if torque_limit is None else torque_limit
        if integrator is None:
            integrator = "rk4" if design.problem.paper_form else "exponential"
        self._rebuild = dict(
            initial_estimate=initial_estimate,
            friction_compensation=friction_compensation,
            torque_limit=torque_limit,
            anti_windup=anti_windup,
            integrator=integrator,
        )
        super().__init__(
            _make(
                design.plant,
                design.P,
                design.Z,
                design.gamma,
                design.q_d,
                u_weight=w.u,
                noise_weight=w.noise,
                torque_weight=w.torque,
                friction_weight=w.friction,
                torque_limit=_limit(limit, design.plant.dof),
                initial_estimate=initial_estimate,
                friction_compensation=friction_compensation,
                anti_windup=anti_windup,
                integrator=integrator,
                period=_period(period, integrator),
            ),
            design.plant,
        )

    def at_period(self, period: float) -> HinfRegulator:
        """The same regulator (design and options) re-built for the controller period ``period`` [s]
        (a fresh state). For a regulator of :meth:`from_matrices`, the same matrices and options."""
        if self.design is None:
            return HinfRegulator.from_matrices(
                self.model, self.q_d, self.P, self.Z, self.gamma, **{**self._rebuild, "period": period}
            )
        return HinfRegulator(self.design, **{**self._rebuild, "period": period})

    @classmethod
    def from_matrices(cls, model: Plant, q_d, P, Z, gamma: float, **options) -> HinfRegulator:
        """A regulator from given P, Z (3n × 3n, or 4n × 4n with integral action; symmetric) and
        γ > 0 on a nominal ``model`` (no verification that P, Z solve (13)–(14)).

        options: ``u_weight``, ``noise_weight``, ``torque_weight``, ``friction_weight`` (n,)
        (default 1), ``torque_limit`` (default: none), ``initial_estimate``,
        ``friction_compensation``, ``anti_windup``, ``integrator`` (default "rk4"), ``period`` as
        for the constructor."""
        if not isinstance(model, Plant):
            raise TypeError(f"model={model!r}: must be a Plant")
        unknown = set(options) - {
            "u_weight",
            "noise_weight",
            "torque_weight",
            "friction_weight",
            "torque_limit",
            "initial_estimate",
            "friction_compensation",
            "anti_windup",
            "integrator",
            "period",
        }
        if unknown:
            raise TypeError(f"from_matrices: unknown option(s) {sorted(unknown)}")
        given = dict(options)
        options.setdefault("integrator", "rk4")
        options["period"] = _period(options.get("period"), options["integrator"])
        if options.get("torque_limit") is not None:
            options["torque_limit"] = _limit(options["torque_limit"], model.dof)
        obj = cls.__new__(cls)
        obj.design = None
        obj._rebuild = {k: v for k, v in given.items() if k != "period"}
        Controller.__init__(obj, _make(model, P, Z, gamma, q_d, **options), model)
        return obj

    @check.finite_result
    def rhs(self, xi, y) -> np.ndarray:
        """ξ̇ for the measured absolute position y."""
        return self._core.rhs(xi, y)

    @check.finite_result
    def control(self, xi=None) -> np.ndarray:
        """u = −W_u⁻² g2(ξ)ᵀPξ (34) at ξ (default: the current state), before friction
        compensation and the torque limit."""
        return self._core.control(self._core.state if xi is None else xi)

    def torque(self, xi=None) -> np.ndarray:
        """The absolute torque τ_a applied at ξ (default: the current state): G(q_d) + u
        (+ F(v̂, ŝ)), clipped to ``torque_limit``."""
        return self._core.torque(self._core.state if xi is None else xi)

    @property
    def P(self) -> np.ndarray:
        return self._core.P

    @property
    def Z(self) -> np.ndarray:
        return self._core.Z

    @property
    def gamma(self) -> float:
        return self._core.gamma

    @property
    def integral(self) -> bool:
        """Integral action: the state ends with σ = ∫(y − q_d) dt (labels ``xi_sigma1`` …)."""
        return self._core.integral

    @property
    def torque_limit(self) -> np.ndarray:
        """The controller's torque limits [N m] (inf: none)."""
        return self._core.torque_limit

    @property
    def initial_estimate(self) -> str:
        return self._core.initial_estimate

    @property
    def friction_compensation(self) -> bool:
        return self._core.friction_compensation

    @property
    def anti_windup(self) -> bool:
        return self._core.anti_windup

    @property
    def integrator(self) -> str:
        """ "rk4" or "exponential" (see the constructor)."""
        return self._core.integrator

    @property
    def period(self) -> float | None:
        """The controller period [s] the regulator is built for (None: an RK4 regulator that
        steps at any dt)."""
        return self._core.period

    @property
    def rk4_dt_limit(self) -> float:
        """RK4: the largest dt its steps accept, where every decaying mode of the linearization
        stays decaying under RK4 (inf: any dt); ``step`` and ``simulate`` refuse a longer one. The
        exponential integrator has no such limit (its period only)."""
        return self._core.rk4_dt_limit

    @property
    def linearization(self) -> np.ndarray:
        """A_L = ∂ξ̇/∂ξ at (ξ, y) = (0, q_d): the linear part the exponential step advances
        exactly (central differences of the C++ evaluation)."""
        return self._core.linearization

    @property
    def observer_gain(self) -> np.ndarray:
        """L = Z[:3n, :n] W_n⁻², the gain on y − q_d − ê (3n × n)."""
        return self._core.observer_gain

    def __repr__(self) -> str:
        extra = "".join(
            [
                ", integral" if self.integral else "",
                f", initial_estimate={self.initial_estimate!r}" if self.initial_estimate != "zero" else "",
                ", friction_compensation" if self.friction_compensation else "",
                f", torque_limit={self.torque_limit.tolist()}" if np.all(np.isfinite(self.torque_limit)) else "",
                f", integrator={self.integrator!r}" if self.integrator != "rk4" else "",
                f", period={self.period:g}" if self.period is not None else "",
            ]
        )
        return f"HinfRegulator(gamma={self.gamma:g}, q_d={self.q_d.tolist()}{extra})"


def _limit(value, n: int):
    """A torque limit as an (n,) array (a number is the same for every joint)."""
    if isinstance(value, (str, bytes, bool, np.bool_)):
        raise TypeError(f"torque_limit={value!r}: must be a number or an array of n = {n} numbers")
    arr = np.asarray(value)
    if arr.ndim == 0:
        if arr.dtype.kind not in "fiu":
            raise TypeError(f"torque_limit={value!r}: must be a number or an array of n = {n} numbers")
        arr = np.full(n, float(arr))
    return arr


def _period(period, integrator):
    """The period given to the core: as given, or DEFAULT_PERIOD for the exponential integrator."""
    if isinstance(integrator, str) and integrator not in INTEGRATORS:
        raise ParameterError("integrator", integrator, f"must be one of {INTEGRATORS}")
    if period is None and integrator == "exponential":
        return DEFAULT_PERIOD
    return period


def _make(model: Plant, P, Z, gamma, q_d, **options):
    ie = options.get("initial_estimate", "zero")
    if isinstance(ie, str) and ie not in INITIAL_ESTIMATES:
        raise ParameterError("initial_estimate", ie, f"must be one of {INITIAL_ESTIMATES}")
    return core_class(model, "HinfRegulator")(nominal=model._core, P=P, Z=Z, gamma=gamma, q_d=q_d, **options)
