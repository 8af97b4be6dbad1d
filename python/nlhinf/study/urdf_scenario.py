"""Scenario files for URDF arms: the ``[robot] urdf = "…"`` part of :mod:`nlhinf.study.scenario`.

    [robot]        urdf = "arm.urdf"                 path (relative to the scenario file) or
                                                     "example-robot-data:ur5" / ":panda" / ":<path>"
                   joints = ["j1", "j2", ...]        the arm's joints (default: every movable joint
                                                     not locked), in the file's kinematic order
                   locked = { finger = 0.0 }         joints held fixed at a position
                   gravity = [0.0, 0.0, -9.81]       [m/s²] in the URDF's base frame
                   torque_limit                      a float, n floats, a table by joint (a joint
                                                     left out has none) or "none"
                                                     (default: the URDF's <limit effort>)
    [friction]     model = "dahl" | "lugre"
                   <parameter> = 1.0                 one value for every joint,
                   <parameter> = [...]               n values in joint order,
                   [friction.<joint>]                or a table per joint (overrides the above):
                   fv = 2.0  sigma1 = 50.0  fc = 5.0

Every per-joint key of the other tables ([target] q_d, [initial] q/v/s, [disturbance] w0/w1/w2,
[controller] kp/kd/tf, [design] v_bar) takes n values in joint order or a table by joint name
({ shoulder_pan_joint = 0.3, ... }); in [initial] and [disturbance] a joint left out is 0, in
[target] every joint must be given.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..errors import ParameterError, ScenarioError
from ..errors import short_repr as _short
from ..models.friction import friction_models
from ..models.plant import Plant
from ..models.urdf import UrdfArm, UrdfSupportError
from .tables import number

ROBOT_KEYS = ("urdf", "joints", "locked", "gravity", "torque_limit")
FRICTION_KEYS = {name: model.parameters() for name, model in friction_models().items()}


def _error(where: str, message: str):
    return ScenarioError(f"{where}: {message}")


def _number(where: str, value) -> float:
    table, key = where[1:].split("] ", 1)
    return number(table, key, value)


def joint_values(where: str, value, names: tuple, *, default: float | None = None) -> tuple:
    """n floats from a list of n, one float for all joints, or a table by joint name (a joint
    left out takes ``default``; with no default every joint is required)."""
    n = len(names)
    if isinstance(value, dict):
        unknown = [k for k in value if k not in names]
        if unknown:
            raise _error(where, f"unknown joint {_short(unknown[0])}; the arm's joints: {', '.join(names)}")
        out = []
        for j in names:
            if j not in value:
                if default is None:
                    raise _error(where, f"missing joint {j!r} (give every joint: {', '.join(names)})")
                out.append(default)
            else:
                out.append(_number(f"{where}[{j}]", value[j]))
        return tuple(out)
    if isinstance(value, list):
        if len(value) != n:
            raise _error(
                where,
                f"expected a list of {n} numbers (one per joint: {', '.join(names)}) or a table by "
                f"joint name, got {_short(value)}",
            )
        return tuple(_number(f"{where}[{i}]", v) for i, v in enumerate(value))
    raise _error(
        where, f"expected a list of {n} numbers or a table by joint name, got {type(value).__name__} {_short(value)}"
    )


def joint_values_or_number(where: str, value, names: tuple):
    """One float (kept as a float) or per-joint values as :func:`joint_values`."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return _number(where, value)
    return joint_values(where, value, names)


def urdf_plant(robot: dict, friction: dict, base_dir=None) -> Plant:
    """The plant of a ``[robot] urdf`` scenario: the arm, its friction per joint, its limits."""
    for key in robot:
        if key not in ROBOT_KEYS:
            raise _error(
                f"[robot] {key[:60]}",
                f"not a key of a URDF robot; expected one of {', '.join(ROBOT_KEYS)} (m11 … g2 are the built-in arm's)",
            )
    path = robot["urdf"]
    if not isinstance(path, str):
        raise _error("[robot] urdf", f"expected a path (string), got {type(path).__name__} {_short(path)}")
    joints = robot.get("joints")
    if joints is not None and (not isinstance(joints, list) or not all(isinstance(j, str) for j in joints)):
        raise _error("[robot] joints", f"expected a list of joint names, got {_short(joints)}")
    locked = robot.get("locked", {})
    if not isinstance(locked, dict):
        raise _error("[robot] locked", f"expected a table {{ joint = position }}, got {_short(locked)}")
    locked = {k: _number(f"[robot] locked.{k}", v) for k, v in locked.items()}
    gravity = robot.get("gravity", [0.0, 0.0, -9.81])
    if not isinstance(gravity, list) or len(gravity) != 3:
        raise _error("[robot] gravity", f"expected a list of 3 numbers [m/s²], got {_short(gravity)}")
    gravity = tuple(_number(f"[robot] gravity[{i}]", g) for i, g in enumerate(gravity))
    from ..models.urdf import EXAMPLE_PREFIX

    if not path.startswith(EXAMPLE_PREFIX) and not Path(path).expanduser().is_absolute() and base_dir is not None:
        path = str(Path(base_dir) / path)
    try:
        arm = UrdfArm.from_urdf(path, joints=joints, gravity=gravity, locked=locked)
    except UrdfSupportError as exc:
        raise _error("[robot] urdf", str(exc)) from None
    except ParameterError as exc:
        key = {"path": "urdf", "gravity": "gravity"}.get(
            exc.name, "locked" if exc.name.startswith("locked") else "joints" if exc.name == "joints" else "urdf"
        )
        raise _error(f"[robot] {key}", f"{exc.rule}, got {_short(exc.value)}") from None
    names = arm.joint_names
    fr = friction_of("friction", friction, names)
    limit: Any = robot.get("torque_limit")
    if limit == "none":
        limit = float("inf")
    elif isinstance(limit, dict):
        limit = joint_values("[robot] torque_limit", limit, names, default=float("inf"))
    elif limit is not None:
        limit = joint_values_or_number("[robot] torque_limit", limit, names)
    try:
        return Plant(arm, fr, limit)
    except ParameterError as exc:
        raise _error("[robot] torque_limit", f"{exc.rule}, got {_short(exc.value)}") from None


def friction_of(table: str, friction: dict, names: tuple):
    """The friction model of a ``[friction]``-like table (``table`` names it in errors) for the
    joints ``names``: ``model``, per-parameter values, ``[<table>.<joint>]`` tables."""
    model = friction.get("model", "dahl")
    if model not in FRICTION_KEYS:
        raise _error(f"[{table}] model", f"expected one of {', '.join(map(repr, FRICTION_KEYS))}, got {_short(model)}")
    keys = FRICTION_KEYS[model]
    values: dict[str, list] = {k: [None] * len(names) for k in keys}
    for key, value in friction.items():
        if key == "model":
            continue
        if isinstance(value, dict):  # [friction.<joint>]
            if key not in names:
                raise _error(f"[{table}.{key[:60]}]", f"no such joint; the arm's joints: {', '.join(names)}")
            i = names.index(key)
            for k, v in value.items():
                if k not in keys:
                    raise _error(
                        f"[{table}.{key}] {k[:60]}",
                        f"not a parameter of the {model} model; expected one of {', '.join(keys)}",
                    )
                values[k][i] = _number(f"[{table}.{key}] {k}", v)
            continue
        if key not in keys:
            raise _error(
                f"[{table}] {key[:60]}",
                f"not a parameter of the {model} model nor a joint of the arm; "
                f"expected one of {', '.join(keys)} or a table [{table}.<joint>]",
            )
        per_joint = joint_values_or_number(f"[{table}] {key}", value, names)
        if isinstance(per_joint, float):
            per_joint = (per_joint,) * len(names)
        for i, v in enumerate(per_joint):
            if values[key][i] is None:  # a [friction.<joint>] table wins over the common value
                values[key][i] = v
    for k in keys:
        for i, v in enumerate(values[k]):
            if v is None:
                raise _error(
                    f"[{table}] {k}",
                    f"missing for joint {names[i]!r}: give {k} = <float> for every joint, a "
                    f"list of {len(names)}, or [{table}.{names[i]}] {k}",
                )
    try:
        return friction_models()[model](**{k: tuple(v) for k, v in values.items()})
    except ParameterError as exc:
        raise _error(f"[{table}] {exc.name}", f"{exc.rule}, got {_short(exc.value)}") from None


def robot_toml(plant: Plant) -> list[str]:
    """The [robot] lines of a URDF plant (for scenario_to_toml)."""
    arm = plant.arm
    assert isinstance(arm, UrdfArm)

    def vec(v):
        return "[" + ", ".join(repr(float(x)) for x in v) + "]"

    lines = [
        "[robot]",
        f"urdf = {_toml_str(arm.path)}",
        "joints = [" + ", ".join(_toml_str(j) for j in arm.joint_names) + "]",
        f"gravity = {vec(arm.gravity_vector)}",
    ]
    if arm.locked:
        lines.append("locked = { " + ", ".join(f"{_toml_str(k)} = {float(v)!r}" for k, v in arm.locked) + " }")
    limit = plant.limits
    if all(v == float("inf") for v in limit):
        lines.append('torque_limit = "none"')
    elif any(v == float("inf") for v in limit):
        lines.append(
            "torque_limit = { "
            + ", ".join(f"{_toml_str(j)} = {float(v)!r}" for j, v in zip(arm.joint_names, limit) if v != float("inf"))
            + " }"
        )
    else:
        lines.append(f"torque_limit = {vec(limit)}")
    return lines


def _toml_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'
