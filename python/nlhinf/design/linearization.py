"""Linearization (8) of the deviation-coordinate plant at x = 0 (formulation §3 and §5).

The synthesis model is the linearization with the friction rows taken from the friction
model's linear blocks at the describing-function joint speed v̄: for Dahl the third block row
of A1 becomes ``[0, σ1, −Λ]``, ``Λ = σ1 v̄ FC⁻¹`` (the "leak"). With v̄ = 0 it is the literal
linearization of the paper, whose friction states carry a conserved quantity (formulation §4).

Everything here is analytic: M(q_d) and ∂G/∂q(q_d) come from the arm (the C++ core), the friction
blocks from the friction model; no finite differences.

The general (weighted) problem (formulation §10, :class:`~nlhinf.design.weights.Weights`) is brought
into the standard form of (13)–(14) (assumption A3) by scaling, so the same Riccati machinery
applies unchanged:

- the synthesis state is x = (e, v, s) or, with integral action, x = (e, v, s, σ) with σ̇ = e
  (the model integrates the true error; no disturbance enters σ̇);
- w = (w0, w1, w2) or (w0, w1, w2, w3) of unit size: B1 = g1 · diag(W_n, W_d, W_f) (the w0
  columns are zero: w0 enters only y), and zero columns for w3;
- ũ = W_u u: B2 = g2 W_u⁻¹, so that z = C1 x + D12 ũ with D12 = [I; 0] and D12ᵀC1 = 0;
  C1 = [0; W_e E; W_v V; W_i Σ] (the W_v rows only when some W_v > 0, the W_i rows only with
  integral action);
- the measurement scaled by W_n⁻¹, ỹ = W_n⁻¹(y − q_d) = W_n⁻¹ e + w0, and with integral action
  also δ⁻¹(σ + δ w3) = δ⁻¹σ + w3: C2 = [W_n⁻¹ E; δ⁻¹ Σ], D21 = [I 0 0 0; 0 0 0 I], so
  D21 D21ᵀ = I and B1 D21ᵀ = 0.

With the paper's weights (W_u = 1, W_e = ρ, W_v = W_i = 0, W_n = W_d = W_f = 1) every matrix is
the paper's, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ParameterError, Shown
from .problem_data import ProblemData
from .weights import JointWeights

if TYPE_CHECKING:  # the facade, which calls this module: named for the types only
    from .problem import Problem

#: Largest magnitude of an entry of the synthesis model: beyond it the Riccati equations and the
#: PBH test (products and squares of entries) overflow in floating point. Physical plants are far
#: below it (LuGre's stiff bristles give entries near 1e5).
MODEL_MAX = 1e50

#: Where each block of A1 / B1 comes from, for the message of an unrepresentable model.
_ORIGIN = {
    ("A1", "v", "e"): "M(q_d)⁻¹ ∂G/∂q: the arm's coefficients",
    ("A1", "v", "v"): "M(q_d)⁻¹ times the friction's viscous term",
    ("A1", "v", "s"): "M(q_d)⁻¹ times the friction's ∂F/∂s",
    ("A1", "s", "v"): "the friction's ∂ṡ/∂v",
    ("A1", "s", "s"): "the friction's leak Λ at v_bar",
    ("B1", "v", "w"): "M(q_d)⁻¹ and the friction's ∂F/∂w2",
    ("B2", "v", "u"): "M(q_d)⁻¹: the arm's coefficients",
}


def _representable(problem: Problem, blocks: dict, n: int) -> None:
    """ParameterError naming the plant if an entry of the synthesis model is not finite or larger
    in magnitude than MODEL_MAX (extreme but finite coefficients, e.g. fc = 1e-300)."""
    for name, a in blocks.items():
        bad = ~np.isfinite(a) | (np.abs(np.nan_to_num(a, nan=np.inf)) > MODEL_MAX)
        if not bad.any():
            continue
        i, j = (int(k) for k in np.argwhere(bad)[0])
        row = "evs"[i // n]
        col = "evs"[j // n] if name.startswith("A1") else "w" if name.startswith("B1") else "u"
        origin = _ORIGIN.get((name.replace("_literal", ""), row, col), "the plant's coefficients")
        raise ParameterError(
            "plant",
            Shown(f"<synthesis model entry {name}[{i}, {j}] = {a[i, j]:.3g}>"),
            f"the linearization at q_d must have finite entries of magnitude <= {MODEL_MAX:g} "
            f"(this one is {origin}); check the plant's coefficients, q_d and v_bar",
        )


def _readonly(a) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class LinearModel:
    """The linear plant (7) used for synthesis, with labels.

    ``ẋ = A1 x + B1 w + B2 ũ``, ``z = C1 x + D12 ũ``, ``ỹ = C2 x + D21 w``, x = (e, v, s) (with
    integral action (e, v, s, σ)), w = (w0, w1, w2) (with integral action also w3), in the
    standard form of the module docstring: ũ = W_u u, ỹ the scaled measurement. With the
    paper's weights ũ = u and ỹ = y − q_d. The arrays are read-only.

    Attributes
    ----------
    problem : Problem
        The problem linearized (plant, q_d, weights, ε, v̄).
    A1, B1, B2, C1, C2, D12, D21 : numpy.ndarray
        The matrices of (8) in standard form, A1 with the synthesis leak of §5.
    A1_literal, B1_literal : numpy.ndarray
        A1 and B1 without the leak (the literal linearization of the paper, §3).
    weights : JointWeights
        The weights per joint.
    integral : bool
        Whether x carries the integrator σ (the last n states).
    leak : numpy.ndarray, shape (n,)
        Λ [1/s], the diagonal of −∂ṡ/∂s at v̄.
    friction_rate_v : numpy.ndarray, shape (n,)
        ∂ṡ/∂v (σ1 for Dahl, 1 for LuGre): the conserved quantity of §4 is s − friction_rate_v·e.
    state_labels, disturbance_labels, input_labels, output_labels, measurement_labels : tuple of str
        Names of the components of x, w, u, z and y.
    """

    problem: Problem
    A1: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    C2: np.ndarray
    D12: np.ndarray
    D21: np.ndarray
    A1_literal: np.ndarray
    B1_literal: np.ndarray
    leak: np.ndarray
    friction_rate_v: np.ndarray
    weights: JointWeights
    integral: bool
    state_labels: tuple
    disturbance_labels: tuple
    input_labels: tuple
    output_labels: tuple
    measurement_labels: tuple

    @property
    def dof(self) -> int:
        """Number of joints n."""
        return self.problem.dof

    @property
    def nx(self) -> int:
        """Number of states, 3n (4n with integral action)."""
        return self.A1.shape[0]

    @property
    def plant_states(self) -> slice:
        """The plant's states (e, v, s) within x: the first 3n."""
        return slice(0, 3 * self.dof)

    @property
    def B2_physical(self) -> np.ndarray:
        """g2 at the linearization, the input matrix of the physical u (= B2 W_u)."""
        return self.B2 * self.weights.u[None, :]

    @property
    def q_d(self) -> tuple:
        return self.problem.q_d

    @property
    def rho(self) -> float | None:
        return self.problem.rho

    @property
    def v_bar(self):
        return self.problem.v_bar


def _blocks(n, m_inv, k_d, fr):
    """A1 and B1 from M⁻¹, ∂G/∂q and the friction's linear blocks."""
    zero, eye = np.zeros((n, n)), np.eye(n)
    a = np.block(
        [
            [zero, eye, zero],
            [-m_inv @ k_d, -m_inv @ np.diag(fr["torque_v"]), -m_inv @ np.diag(fr["torque_s"])],
            [zero, np.diag(fr["rate_v"]), np.diag(fr["rate_s"])],
        ]
    )
    b1 = np.block(
        [[zero, zero, zero], [zero, m_inv, -m_inv @ np.diag(fr["torque_w2"])], [zero, zero, np.diag(fr["rate_w2"])]]
    )
    return a, b1


def _plant_blocks(problem: Problem, n: int):
    """M(q_d)⁻¹, the friction's linear blocks at v̄, and (A1, g1) with the leak and without it,
    checked representable (formulation §3, §5)."""
    plant, q_d = problem.plant, np.array(problem.q_d)
    mass = plant.arm.mass(q_d)
    with np.errstate(all="ignore"):  # extreme coefficients overflow: checked below, named
        try:
            m_inv = np.linalg.inv(mass) if np.all(np.isfinite(mass)) else np.full((n, n), np.inf)
        except np.linalg.LinAlgError:  # positive definite, yet singular in floating point
            m_inv = np.full((n, n), np.inf)
        k_d = plant.arm.gravity_jacobian(q_d)
        at_v_bar = plant.friction.linear_blocks(problem.v_bar_vector)
        a1, b1 = _blocks(n, m_inv, k_d, at_v_bar)
        a_lit, b1_lit = _blocks(n, m_inv, k_d, plant.friction.linear_blocks(np.zeros(n)))
    _representable(
        problem,
        {
            "B2": np.vstack([np.zeros((n, n)), m_inv, np.zeros((n, n))]),
            "A1": a1,
            "B1": b1,
            "A1_literal": a_lit,
            "B1_literal": b1_lit,
        },
        n,
    )
    return m_inv, at_v_bar, (a1, b1), (a_lit, b1_lit)


def _weighted_outputs(n: int, wt) -> tuple:
    """(C1, C2, D21) of the weighted problem without the integral: z = (W_u u, W_e e[, W_v v]),
    ỹ = W_n⁻¹(y − q_d) (formulation §10)."""
    zero, eye = np.zeros((n, n)), np.eye(n)
    c1_rows = [np.hstack([zero, zero, zero]), np.hstack([np.diag(wt.e), zero, zero])]
    if wt.velocity_rows:
        c1_rows.append(np.hstack([zero, np.diag(wt.v), zero]))
    c1 = np.vstack(c1_rows)
    c2 = np.hstack([np.diag(1.0 / wt.noise), zero, zero])  # ỹ = W_n⁻¹(y − q_d)
    d21 = np.hstack([eye, zero, zero])
    return c1, c2, d21


def _signal_labels(n: int, s: str, wt) -> tuple[list, list, list, list]:
    """The labels of the states, disturbances, performance outputs and measurements (s: the
    friction state's name; σ, w3, z_i and the measured σ with the integral)."""
    j = range(1, n + 1)
    states = [f"{b}{i}" for b in ("e", "v", s) for i in j]
    disturbances = [f"w{k}_{i}" for k in (0, 1, 2) for i in j]
    outputs = [f"z_u{i}" for i in j] + [f"z_e{i}" for i in j] + ([f"z_v{i}" for i in j] if wt.velocity_rows else [])
    measurements = [f"y{i}" for i in j]
    if wt.integral:
        states += [f"sigma{i}" for i in j]
        disturbances += [f"w3_{i}" for i in j]
        outputs += [f"z_i{i}" for i in j]
        measurements += [f"sigma{i}" for i in j]
    return states, disturbances, outputs, measurements


def linearize(problem: Problem) -> LinearModel:
    """Linearize the deviation-coordinate plant at x = 0 for synthesis (formulation §3, §5).

    Parameters
    ----------
    problem : Problem
        Plant, target, weights and the leak's joint speed v̄.

    Returns
    -------
    LinearModel
        A1 (with the leak), B1, B2, C1, C2, D12, D21, the leak-free A1 and B1, and the labels.

    Raises
    ------
    TypeError
        If ``problem`` is not a Problem.
    ParameterError
        Naming ``plant`` if an entry of the model is not finite or beyond :data:`MODEL_MAX` in
        magnitude (extreme coefficients: the synthesis would overflow).
    """
    if not isinstance(problem, ProblemData):
        raise TypeError(f"problem={problem!r}: must be a Problem")
    n = problem.dof
    plant = problem.plant
    wt = problem.joint_weights
    m_inv, at_v_bar, (a1, b1), (a_lit, b1_lit) = _plant_blocks(problem, n)

    zero, eye = np.zeros((n, n)), np.eye(n)
    b2 = np.vstack([zero, m_inv, zero])
    # Disturbance weights as column scalings (exact for unit weights): B1 = g1 diag(W_n, W_d, W_f).
    w_in = np.concatenate([wt.noise, wt.torque, wt.friction])
    b1, b1_lit = b1 * w_in[None, :], b1_lit * w_in[None, :]
    b2 = b2 / wt.u[None, :]  # ũ = W_u u
    c1, c2, d21 = _weighted_outputs(n, wt)
    if wt.integral:
        # x = (e, v, s, σ), σ̇ = e; w3 measures σ as σ + δ w3; z gains W_i σ.
        a1, a_lit = _augment(a1, n), _augment(a_lit, n)
        b1, b1_lit = _pad(b1, n), _pad(b1_lit, n)
        b2 = np.vstack([b2, zero])
        c1 = np.vstack([np.hstack([c1, np.zeros((c1.shape[0], n))]), np.hstack([zero, zero, zero, np.diag(wt.i)])])
        c2 = np.block([[c2, zero], [zero, zero, zero, eye / wt.delta]])
        d21 = np.block([[d21, zero], [zero, zero, zero, eye]])
    d12 = np.vstack([eye, np.zeros((c1.shape[0] - n, n))])
    states, disturbances, outputs, measurements = _signal_labels(n, plant.friction.state_name, wt)
    j = range(1, n + 1)

    return LinearModel(
        problem=problem,
        A1=_readonly(a1),
        B1=_readonly(b1),
        B2=_readonly(b2),
        C1=_readonly(c1),
        C2=_readonly(c2),
        D12=_readonly(d12),
        D21=_readonly(d21),
        A1_literal=_readonly(a_lit),
        B1_literal=_readonly(b1_lit),
        leak=_readonly(-at_v_bar["rate_s"]),
        friction_rate_v=_readonly(at_v_bar["rate_v"]),
        weights=wt,
        integral=wt.integral,
        state_labels=tuple(states),
        disturbance_labels=tuple(disturbances),
        input_labels=tuple(f"u{i}" for i in j),
        output_labels=tuple(outputs),
        measurement_labels=tuple(measurements),
    )


def _augment(a: np.ndarray, n: int) -> np.ndarray:
    """A of (e, v, s) → A of (e, v, s, σ) with σ̇ = e."""
    out = np.zeros((4 * n, 4 * n))
    out[: 3 * n, : 3 * n] = a
    out[3 * n :, :n] = np.eye(n)
    return out


def _pad(b: np.ndarray, n: int) -> np.ndarray:
    """B1 of (w0, w1, w2) → B1 of (w0, w1, w2, w3) with a zero σ row and zero w3 columns."""
    out = np.zeros((4 * n, 4 * n))
    out[: 3 * n, : 3 * n] = b
    return out
