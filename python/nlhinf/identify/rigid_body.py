"""The rigid-body part of τ, linear in its inertial parameters: τ_rb = Y(q, q̇, q̈) θ.

Two arms:

- :class:`TwoLinkRegressor`, the paper's 2-DOF arm (formulation §1, :class:`~nlhinf.TwoLinkArm`):
  θ = (m11, m12, m22, b, g1, g2), every one identifiable;
- :class:`UrdfRegressor`, a URDF arm: Pinocchio's joint-torque regressor
  (``pin.computeJointTorqueRegressor``), 10 parameters per body
  (m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz, the inertia at the joint frame),
  reduced to its **base parameters** by a QR decomposition with column pivoting of the
  regressor at random states (:func:`base_parameters`): β = θ_1 + K θ_2, the combinations
  that move τ at all.

Both return the regressor of N samples as an array of shape (N, n, p).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg

from ..models.arm import TwoLinkArm
from ..models.urdf import UrdfArm

TWO_LINK_NAMES = ("m11", "m12", "m22", "b", "g1", "g2")
BODY_PARAMETERS = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
#: Relative size of R's diagonal below which a regressor column is dependent (QR rank).
RANK_TOL = 1e-8


class TwoLinkRegressor:
    """Y(q, q̇, q̈) of the 2-DOF arm, from M, C, G of :class:`~nlhinf.TwoLinkArm` written out:

    τ1 = m11 q̈1 + m12 q̈2 + b (2 c2 q̈1 + c2 q̈2 − s2 (2 q̇1 q̇2 + q̇2²)) + g1 s1 + g2 s12,
    τ2 = m12 q̈1 + m22 q̈2 + b (c2 q̈1 + s2 q̇1²) + g2 s12.
    """

    names = TWO_LINK_NAMES

    def __init__(self, arm: TwoLinkArm):
        self.arm = arm
        self.dof = 2
        self.joint_names = tuple(arm.joint_names)

    def nominal(self) -> np.ndarray:
        """θ of the arm given (the prior)."""
        return np.array([getattr(self.arm, k) for k in self.names])

    def regressor(self, q, dq, ddq) -> np.ndarray:
        q, dq, ddq = (np.atleast_2d(x) for x in (q, dq, ddq))
        s1, s2, s12, c2 = np.sin(q[:, 0]), np.sin(q[:, 1]), np.sin(q[:, 0] + q[:, 1]), np.cos(q[:, 1])
        a1, a2, v1, v2 = ddq[:, 0], ddq[:, 1], dq[:, 0], dq[:, 1]
        Y = np.zeros((q.shape[0], 2, 6))
        zero = np.zeros_like(a1)
        Y[:, 0] = np.column_stack([a1, a2, zero, 2 * c2 * a1 + c2 * a2 - s2 * (2 * v1 * v2 + v2**2), s1, s12])
        Y[:, 1] = np.column_stack([zero, a1, a2, c2 * a1 + s2 * v1**2, zero, s12])
        return Y

    def arm_of(self, theta) -> TwoLinkArm:
        """The arm with coefficients θ (a ParameterError if M(q) is not positive definite)."""
        return TwoLinkArm(**dict(zip(self.names, (float(x) for x in theta))))


def reduced_pinocchio_model(arm: UrdfArm):
    """Pinocchio's model of ``arm`` built the way nlhinf's core builds it: the URDF, every joint
    that is not an arm joint locked (at its ``locked`` value, else neutral), the arm's gravity,
    and its inertia scales (mass and rotational inertia at the centre of mass)."""
    import pinocchio as pin

    full = pin.buildModelFromUrdf(arm.path)
    reference = pin.neutral(full)
    locked = dict(arm.locked)
    lock = []
    for j in range(1, full.njoints):
        name = full.names[j]
        if name in arm.joint_names:
            continue
        lock.append(j)
        jm = full.joints[j]
        if name in locked and jm.nv == 1:
            if jm.nq == 2:
                reference[jm.idx_q : jm.idx_q + 2] = np.cos(locked[name]), np.sin(locked[name])
            else:
                reference[jm.idx_q] = locked[name]
    model = pin.buildReducedModel(full, lock, reference)
    model.gravity.linear = np.asarray(arm.gravity_vector, dtype=float)
    if arm.inertia_scale is not None:
        for i, s in enumerate(arm.inertia_scale):
            inertia = model.inertias[i + 1]
            model.inertias[i + 1] = pin.Inertia(s * inertia.mass, inertia.lever, s * inertia.inertia)
    return model


class UrdfRegressor:
    """Pinocchio's joint-torque regressor of a URDF arm, 10 parameters per body (the body each
    joint moves, fixed and locked links merged in, as nlhinf's core has it)."""

    def __init__(self, arm: UrdfArm):
        import pinocchio as pin

        self.arm = arm
        self.model = reduced_pinocchio_model(arm)
        self.data = self.model.createData()
        self.dof = self.model.nv
        self.joint_names = tuple(arm.joint_names)
        joints = [self.model.joints[j] for j in range(1, self.model.njoints)]
        self._continuous = [jm.nq == 2 for jm in joints]
        self._idx_q = [jm.idx_q for jm in joints]
        self.names = tuple(f"{p}[{j}]" for j in self.joint_names for p in BODY_PARAMETERS)
        self._pin = pin

    def nominal(self) -> np.ndarray:
        """θ of the URDF (the prior), body after body."""
        return np.concatenate([self.model.inertias[j].toDynamicParameters() for j in range(1, self.model.njoints)])

    def configuration(self, q) -> np.ndarray:
        """Pinocchio's configuration of joint angles q (cos, sin for a continuous joint)."""
        if not any(self._continuous):
            return np.asarray(q, dtype=float)
        out = np.zeros(self.model.nq)
        for k, (i, c) in enumerate(zip(self._idx_q, self._continuous)):
            if c:
                out[i], out[i + 1] = np.cos(q[k]), np.sin(q[k])
            else:
                out[i] = q[k]
        return out

    def regressor(self, q, dq, ddq) -> np.ndarray:
        q, dq, ddq = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, dq, ddq))
        out = np.empty((q.shape[0], self.dof, 10 * self.dof))
        f = self._pin.computeJointTorqueRegressor
        for k in range(q.shape[0]):
            out[k] = f(self.model, self.data, self.configuration(q[k]), dq[k], ddq[k])
        return out

    def torque(self, q, dq, ddq) -> np.ndarray:
        """τ = RNEA(q, q̇, q̈) of the URDF's own inertias, one row per sample (an independent check)."""
        rnea = self._pin.rnea
        return np.array(
            [rnea(self.model, self.data, self.configuration(a), b, c).copy() for a, b, c in zip(q, dq, ddq)]
        )


@dataclass(frozen=True)
class BaseParameters:
    """The base parameters of a regressor: β = θ[independent] + K θ[dependent].

    Attributes
    ----------
    independent, dependent : ndarray of int
        Columns of θ kept, and columns folded into them.
    K : ndarray, shape (r, p − r)
    names : tuple of str
        A readable name of each β: the kept parameter, ``+ …`` when others are folded in.
    """

    independent: np.ndarray
    dependent: np.ndarray
    K: np.ndarray
    names: tuple

    @property
    def count(self) -> int:
        return int(self.independent.size)

    def of(self, theta) -> np.ndarray:
        """β of full parameters θ."""
        theta = np.asarray(theta, dtype=float)
        return theta[self.independent] + self.K @ theta[self.dependent]

    def columns(self, Y: np.ndarray) -> np.ndarray:
        """The base regressor (the independent columns of Y, last axis)."""
        return Y[..., self.independent]

    def map(self) -> np.ndarray:
        """The matrix B with β = B θ."""
        p = self.independent.size + self.dependent.size
        B = np.zeros((self.independent.size, p))
        B[np.arange(self.independent.size), self.independent] = 1.0
        B[:, self.dependent] = self.K
        return B


def base_parameters(model, samples: int = 200, seed: int = 0) -> BaseParameters:
    """Base parameters of ``model`` (a regressor class above) by a QR decomposition with column
    pivoting of its regressor at ``samples`` random states (q within the joints' limits or ±π,
    q̇, q̈ in ±2): the structural rank, not that of one trajectory."""
    rng = np.random.default_rng(seed)
    n = model.dof
    lo = getattr(model.arm, "lower_limit", np.full(n, -np.pi))
    hi = getattr(model.arm, "upper_limit", np.full(n, np.pi))
    lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    q = lo + (hi - lo) * rng.random((samples, n))
    W = model.regressor(q, rng.uniform(-2, 2, (samples, n)), rng.uniform(-2, 2, (samples, n))).reshape(samples * n, -1)
    scale = np.linalg.norm(W, axis=0)
    # a column at round-off level (e.g. the Panda's m c_z of link 2, along joint 2's axis, which
    # moves no torque) is zero: scaled to unit norm it would look independent of every other
    nonzero = scale > RANK_TOL * np.max(scale)
    _, R, perm = linalg.qr(W[:, nonzero] / scale[nonzero], mode="economic", pivoting=True)
    diag = np.abs(np.diag(R))
    rank = int(np.sum(diag > RANK_TOL * diag[0]))
    cols = np.flatnonzero(nonzero)[perm]
    independent, dependent_nz = cols[:rank], cols[rank:]
    K_nz = linalg.solve_triangular(R[:rank, :rank], R[:rank, rank:])
    # undo the column scaling: β = θ_i + Σ (s_d / s_i) K θ_d
    K_nz = K_nz * scale[dependent_nz][None, :] / scale[independent][:, None]
    K_nz[np.abs(K_nz) < 1e-10] = 0.0
    zero_cols = np.flatnonzero(~nonzero)
    dependent = np.concatenate([dependent_nz, zero_cols])
    K = np.hstack([K_nz, np.zeros((rank, zero_cols.size))])
    order = np.argsort(independent)
    independent, K = independent[order], K[order]
    names = []
    for row, i in zip(K, independent):
        extra = sum(1 for x in row if x != 0.0)
        names.append(model.names[i] + (f" (+{extra} folded in)" if extra else ""))
    return BaseParameters(independent, dependent, K, tuple(names))
