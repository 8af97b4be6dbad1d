"""Linearization (8) of the deviation-coordinate plant at x = 0 (formulation §3 and §5).

The synthesis model is the linearization with the friction rows taken from the friction
model's linear blocks at the describing-function joint speed v̄: for Dahl the third block row
of A1 becomes ``[0, σ1, −Λ]``, ``Λ = σ1 v̄ FC⁻¹`` (the "leak"). With v̄ = 0 it is the literal
linearization of the paper, whose friction states carry a conserved quantity (formulation §4).

Everything here is analytic: M(q_d) and ∂G/∂q(q_d) come from the arm (the C++ core), the friction
blocks from the friction model; no finite differences.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError, Shown
from .problem import Problem

#: Largest magnitude of an entry of the synthesis model: beyond it the Riccati equations and the
#: PBH test (products and squares of entries) overflow in floating point. Physical plants are far
#: below it (LuGre's stiff bristles give entries near 1e5).
MODEL_MAX = 1e50

#: Where each block of A1 / B1 comes from, for the message of an unrepresentable model.
_ORIGIN = {("A1", "v", "e"): "M(q_d)⁻¹ ∂G/∂q: the arm's coefficients",
           ("A1", "v", "v"): "M(q_d)⁻¹ times the friction's viscous term",
           ("A1", "v", "s"): "M(q_d)⁻¹ times the friction's ∂F/∂s",
           ("A1", "s", "v"): "the friction's ∂ṡ/∂v",
           ("A1", "s", "s"): "the friction's leak Λ at v_bar",
           ("B1", "v", "w"): "M(q_d)⁻¹ and the friction's ∂F/∂w2",
           ("B2", "v", "u"): "M(q_d)⁻¹: the arm's coefficients"}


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
        raise ParameterError("plant", Shown(f"<synthesis model entry {name}[{i}, {j}] = {a[i, j]:.3g}>"),
                             f"the linearization at q_d must have finite entries of magnitude <= {MODEL_MAX:g} "
                             f"(this one is {origin}); check the plant's coefficients, q_d and v_bar")


def _readonly(a) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class LinearModel:
    """The linear plant (7) used for synthesis, with labels.

    ``ẋ = A1 x + B1 w + B2 u``, ``z = C1 x + D12 u``, ``y − q_d = C2 x + D21 w``, x = (e, v, s),
    w = (w0, w1, w2). The arrays are read-only.

    Attributes
    ----------
    problem : Problem
        The problem linearized (plant, q_d, ρ, ε, v̄).
    A1, B1, B2, C1, C2, D12, D21 : numpy.ndarray
        The matrices of (8), A1 with the synthesis leak of §5.
    A1_literal, B1_literal : numpy.ndarray
        A1 and B1 without the leak (the literal linearization of the paper, §3).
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
        """Number of states, 3n."""
        return self.A1.shape[0]

    @property
    def q_d(self) -> tuple:
        return self.problem.q_d

    @property
    def rho(self) -> float:
        return self.problem.rho

    @property
    def v_bar(self):
        return self.problem.v_bar


def _blocks(n, m_inv, k_d, fr):
    """A1 and B1 from M⁻¹, ∂G/∂q and the friction's linear blocks."""
    zero, eye = np.zeros((n, n)), np.eye(n)
    a = np.block([[zero, eye, zero],
                  [-m_inv @ k_d, -m_inv @ np.diag(fr["torque_v"]), -m_inv @ np.diag(fr["torque_s"])],
                  [zero, np.diag(fr["rate_v"]), np.diag(fr["rate_s"])]])
    b1 = np.block([[zero, zero, zero], [zero, m_inv, -m_inv @ np.diag(fr["torque_w2"])], [zero, zero, eye]])
    return a, b1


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
    if not isinstance(problem, Problem):
        raise TypeError(f"problem={problem!r}: must be a Problem")
    n = problem.dof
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
    _representable(problem, {"B2": np.vstack([np.zeros((n, n)), m_inv, np.zeros((n, n))]), "A1": a1, "B1": b1,
                             "A1_literal": a_lit, "B1_literal": b1_lit}, n)

    zero, eye = np.zeros((n, n)), np.eye(n)
    b2 = np.vstack([zero, m_inv, zero])
    c1 = np.block([[zero, zero, zero], [problem.rho * eye, zero, zero]])
    d12 = np.vstack([eye, zero])
    c2 = np.hstack([eye, zero, zero])
    d21 = np.hstack([eye, zero, zero])

    j = range(1, n + 1)
    s = plant.friction.state_name
    return LinearModel(
        problem=problem,
        A1=_readonly(a1), B1=_readonly(b1), B2=_readonly(b2), C1=_readonly(c1), C2=_readonly(c2),
        D12=_readonly(d12), D21=_readonly(d21), A1_literal=_readonly(a_lit), B1_literal=_readonly(b1_lit),
        leak=_readonly(-at_v_bar["rate_s"]), friction_rate_v=_readonly(at_v_bar["rate_v"]),
        state_labels=tuple(f"{b}{i}" for b in ("e", "v", s) for i in j),
        disturbance_labels=tuple(f"w{k}_{i}" for k in (0, 1, 2) for i in j),
        input_labels=tuple(f"u{i}" for i in j),
        output_labels=tuple(f"z_u{i}" for i in j) + tuple(f"z_e{i}" for i in j),
        measurement_labels=tuple(f"y{i}" for i in j),
    )
