"""Linearization (8) of the deviation-coordinate plant at x = 0 (formulation §3 and §5).

The synthesis model is the linearization with the third block row of A1 replaced by
``[0, σ1, −Λ]``, ``Λ = σ1 v̄ FC⁻¹`` (the describing-function "leak" of the Dahl term at a
typical joint speed v̄). With v̄ = 0 it is the literal linearization of the paper, whose Dahl
states carry the conserved quantity F − σ1 e (formulation §4).

Everything here is analytic: M(q_d) and ∂G/∂q(q_d) come from the numpy model of the arm
(:mod:`nlhinf.reference`); no finite differences.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _validate as check
from .params import PlantParams
from .reference import gravity_jacobian, mass_matrix


def _readonly(a) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class LinearModel:
    """The linear plant (7) used for synthesis, with labels.

    ``ẋ = A1 x + B1 w + B2 u``, ``z = C1 x + D12 u``, ``y − q_d = C2 x + D21 w``, x = (e, v, F),
    w = (w0, w1, w2). The arrays are read-only.

    Attributes
    ----------
    A1, B1, B2, C1, C2, D12, D21 : numpy.ndarray
        The matrices of (8), A1 with the synthesis leak of §5.
    A1_literal : numpy.ndarray
        A1 without the leak (the literal linearization of the paper, §3).
    leak : numpy.ndarray, shape (n,)
        Diagonal of Λ = σ1 v̄ FC⁻¹ [1/s].
    state_labels, disturbance_labels, input_labels, output_labels, measurement_labels : tuple of str
        Names of the components of x, w, u, z and y.
    q_d : tuple of float
        Linearization point [rad].
    rho : float
        Weight of the position error in z.
    v_bar : float or tuple of float
        The describing-function joint speed [rad/s] (0: literal paper).
    """

    A1: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    C2: np.ndarray
    D12: np.ndarray
    D21: np.ndarray
    A1_literal: np.ndarray
    leak: np.ndarray
    state_labels: tuple
    disturbance_labels: tuple
    input_labels: tuple
    output_labels: tuple
    measurement_labels: tuple
    q_d: tuple
    rho: float
    v_bar: object

    @property
    def dof(self) -> int:
        """Number of joints n."""
        return len(self.q_d)

    @property
    def nx(self) -> int:
        """Number of states, 3n."""
        return self.A1.shape[0]


def _v_bar(v_bar, n: int):
    """v̄ as given (a float or a tuple of n floats) and as a vector of n entries, all ≥ 0."""
    if np.ndim(v_bar) == 0:
        value = check.nonnegative(v_bar, "v_bar")
        return value, np.full(n, value)
    vec = check.nonnegative_vector(v_bar, "v_bar", n)
    return tuple(vec.tolist()), vec


def linearize(plant: PlantParams, q_d, rho: float = 1.45, v_bar=0.05) -> LinearModel:
    """Linearize the deviation-coordinate plant at x = 0 for synthesis (formulation §3, §5).

    Parameters
    ----------
    plant : PlantParams
        Arm and friction coefficients.
    q_d : array_like, shape (n,)
        Target joint positions [rad], finite.
    rho : float, optional
        Weight of the position error in z = [u; ρ e]; > 0. Default 1.45 (the paper's).
    v_bar : float or array_like of shape (n,), optional
        Joint speed [rad/s] of the describing-function leak Λ = σ1 v̄ FC⁻¹; ≥ 0. Default 0.05.
        0 gives the literal linearization (no leak), for which no γ works (formulation §4).

    Returns
    -------
    LinearModel
        A1 (with the leak), B1, B2, C1, C2, D12, D21, the leak-free A1 and the labels.

    Raises
    ------
    TypeError
        If ``plant`` is not a PlantParams or an argument is not numeric.
    ParameterError
        If ``q_d`` has the wrong shape or is not finite, ``rho`` ≤ 0 or ``v_bar`` < 0
        (the message names the argument).
    """
    if not isinstance(plant, PlantParams):
        raise TypeError(f"plant={plant!r}: must be a PlantParams")
    n = plant.dof
    q_d = check.vector(q_d, "q_d", n)
    rho = check.positive(rho, "rho")
    v_bar_value, v_bar_vec = _v_bar(v_bar, n)

    fr = plant.friction
    fv = np.diag(fr.fv)
    sigma1 = np.diag(fr.sigma1)
    leak = np.asarray(fr.sigma1) * v_bar_vec / np.asarray(fr.fc)
    m_inv = np.linalg.inv(mass_matrix(plant.arm, q_d))
    k_d = gravity_jacobian(plant.arm, q_d)

    zero = np.zeros((n, n))
    eye = np.eye(n)
    a_lit = np.block([[zero, eye, zero],
                      [-m_inv @ k_d, -m_inv @ fv, -m_inv],
                      [zero, sigma1, zero]])
    a1 = a_lit.copy()
    a1[2 * n:, 2 * n:] = -np.diag(leak)
    b1 = np.block([[zero, zero, zero], [zero, m_inv, zero], [zero, zero, eye]])
    b2 = np.vstack([zero, m_inv, zero])
    c1 = np.block([[zero, zero, zero], [rho * eye, zero, zero]])
    d12 = np.vstack([eye, zero])
    c2 = np.hstack([eye, zero, zero])
    d21 = np.hstack([eye, zero, zero])

    j = range(1, n + 1)
    return LinearModel(
        A1=_readonly(a1), B1=_readonly(b1), B2=_readonly(b2), C1=_readonly(c1), C2=_readonly(c2),
        D12=_readonly(d12), D21=_readonly(d21), A1_literal=_readonly(a_lit), leak=_readonly(leak),
        state_labels=tuple(f"{s}{i}" for s in ("e", "v", "F") for i in j),
        disturbance_labels=tuple(f"w{k}_{i}" for k in (0, 1, 2) for i in j),
        input_labels=tuple(f"u{i}" for i in j),
        output_labels=tuple(f"z_u{i}" for i in j) + tuple(f"z_e{i}" for i in j),
        measurement_labels=tuple(f"y{i}" for i in j),
        q_d=tuple(q_d.tolist()), rho=rho, v_bar=v_bar_value,
    )
