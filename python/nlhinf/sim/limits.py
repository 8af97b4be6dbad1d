"""Joint limits as the bounds of a run: a URDF arm's ``<limit lower upper velocity>``.

:func:`nlhinf.simulate` checks a run of a plant whose arm has limits (a
:class:`~nlhinf.UrdfArm`) against them and raises :class:`JointLimitError` at the first sample
beyond one (``joint_limits="raise"``, the default; ``"ignore"`` skips the check). A batch reports
each run's first violation in ``result.meta["joint_limit_violations"]`` instead of raising.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError

MODES = ("raise", "ignore")


class JointLimitError(ArithmeticError):
    """A simulated joint left its URDF position range or exceeded its velocity limit.

    Attributes
    ----------
    time : float
        Time [s] of the first sample beyond the limit.
    joint : str
        Name of the joint.
    kind : str
        ``"position"`` or ``"velocity"``.
    value, limit : float
        The sample and the limit it broke.
    result : SimulationResult
        The whole run (it was completed; the limit was checked afterwards).
    """

    def __init__(self, message, time, joint, kind, value, limit, result=None):
        self.time, self.joint, self.kind, self.value, self.limit, self.result = time, joint, kind, value, limit, result
        super().__init__(message)


def has_limits(plant) -> bool:
    return hasattr(plant.arm, "lower_limit")


def check_mode(value) -> str:
    if value not in MODES:
        raise ParameterError("joint_limits", value, 'must be "raise" or "ignore"')
    return value


def check_initial(plant, q0, v0) -> None:
    """q0 within the position limits and |v0| within the velocity limits (ParameterError)."""
    arm = plant.arm
    lo, hi, vmax = arm.lower_limit, arm.upper_limit, arm.velocity_limit
    for i, name in enumerate(arm.joint_names):
        if not lo[i] <= q0[i] <= hi[i]:
            raise ParameterError(
                "q0",
                q0.tolist(),
                f"joint {name!r} at {q0[i]:.6g} is outside its limits "
                f'[{lo[i]:.6g}, {hi[i]:.6g}] (or pass joint_limits="ignore")',
            )
        if abs(v0[i]) > vmax[i]:
            raise ParameterError(
                "v0",
                v0.tolist(),
                f"joint {name!r} at {v0[i]:.6g} exceeds its velocity limit "
                f'{vmax[i]:.6g} (or pass joint_limits="ignore")',
            )


def first_violation(arm, t, q, v, rows=None):
    """(time, joint, kind, value, limit) of the first sample beyond a limit, or None."""
    if rows is not None:
        t, q, v = t[:rows], q[:rows], v[:rows]
    lo, hi, vmax = arm.lower_limit, arm.upper_limit, arm.velocity_limit
    bad = (q < lo) | (q > hi) | (np.abs(v) > vmax)
    if not bad.any():
        return None
    k = int(np.argmax(bad.any(axis=1)))
    i = int(np.argmax(bad[k]))
    name = arm.joint_names[i]
    if q[k, i] < lo[i]:
        return float(t[k]), name, "position", float(q[k, i]), float(lo[i])
    if q[k, i] > hi[i]:
        return float(t[k]), name, "position", float(q[k, i]), float(hi[i])
    return float(t[k]), name, "velocity", float(v[k, i]), float(np.sign(v[k, i]) * vmax[i])


def raise_if_violated(arm, result) -> None:
    found = first_violation(arm, result.t, result.q, result.v)
    if found is None:
        return
    time, joint, kind, value, limit = found
    what = "left its position range at" if kind == "position" else "exceeded its velocity limit at"
    raise JointLimitError(
        f"joint {joint!r} {what} t = {time:.6g} s: {kind} {value:.6g} beyond the URDF limit "
        f'{limit:.6g} (the run is in .result; pass joint_limits="ignore" to skip this check)',
        time,
        joint,
        kind,
        value,
        limit,
        result,
    )


def batch_violations(result) -> list:
    """Per run: the first violation (see :func:`first_violation`) or None."""
    out = []
    for i, plant in enumerate(result.plants):
        rows = None if result.rows is None else int(result.rows[i])
        out.append(first_violation(plant.arm, result.t, result.q[i], result.v[i], rows))
    return out
