"""The ``[move]`` table of scenario and spec files: a point-to-point move instead of a step.

    [move]   duration = 1.2 | "auto"     [s] the minimum-jerk move's length T, or "auto" (default):
                                         the shortest T within the limits below (nlhinf.Move.timed)
             velocity_fraction = 0.5     peak speed ≤ this fraction of each joint's URDF velocity
                                         limit (in (0, 1]; "auto" only)
             torque_fraction = 0.5       feed-forward torque ≤ this fraction of each torque limit
                                         (in (0, 1]; "auto" only)

The move goes from the file's start position (a scenario's ``[initial] q``, a spec's ``[target]
q0``) to its ``q_d``; every controller tracks it (:class:`nlhinf.Tracking`). This module is the one
place these keys are read; errors name ``[move] <key>``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..control.tracking import Move
from ..errors import ParameterError
from ..errors import short_repr as _short
from ..models.plant import Plant

KEYS = ("duration", "velocity_fraction", "torque_fraction")


@dataclass(frozen=True)
class MoveSpec:
    """What a ``[move]`` table asks for; :meth:`resolve` makes the :class:`Move` of a model."""

    duration: float | None = None  # None: "auto"
    velocity_fraction: float = 0.5
    torque_fraction: float = 0.5

    def resolve(self, model: Plant, q0, q_d) -> Move:
        """The move from q0 to q_d on ``model`` (timed from its limits when duration is "auto")."""
        if self.duration is not None:
            return Move(tuple(q0), tuple(q_d), self.duration)
        return Move.timed(
            model, q0, q_d, velocity_fraction=self.velocity_fraction, torque_fraction=self.torque_fraction
        )

    def to_toml_lines(self) -> list[str]:
        """The ``[move]`` lines :func:`read_move` reads back as this spec."""
        if self.duration is not None:  # the fractions only time an "auto" move: read_move refuses them here
            return ["[move]", f"duration = {self.duration!r}"]
        return [
            "[move]",
            'duration = "auto"',
            f"velocity_fraction = {self.velocity_fraction!r}",
            f"torque_fraction = {self.torque_fraction!r}",
        ]


def read_move(table, error: type[Exception]) -> MoveSpec:
    """The MoveSpec of a ``[move]`` table; ``error`` (ScenarioError, SpecError) names ``[move] <key>``."""
    if not isinstance(table, dict):
        raise error(f"[move]: expected a table, got {type(table).__name__} {_short(table)}")
    for key in table:
        if key not in KEYS:
            raise error(f"[move] {_short(key)}: unknown key; expected one of {', '.join(KEYS)}")
    values: dict = {}
    duration = table.get("duration", "auto")
    if duration != "auto":
        if isinstance(duration, bool) or not isinstance(duration, (int, float)):
            raise error(f'[move] duration: expected a time [s] or "auto", got {_short(duration)}')
        if not (duration > 0 and math.isfinite(duration)):
            raise error(f"[move] duration: must be a finite time > 0 [s], got {_short(duration)}")
        values["duration"] = float(duration)
    for key in ("velocity_fraction", "torque_fraction"):
        if key not in table:
            continue
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v <= 1:
            raise error(f"[move] {key}: must be a number in (0, 1], got {_short(v)}")
        if duration != "auto":
            raise error(f'[move] {key}: only with duration = "auto" (the duration is given)')
        values[key] = float(v)
    return MoveSpec(**values)


def resolved(spec: MoveSpec, model: Plant, q0, q_d, error: type[Exception]) -> Move:
    """spec.resolve, with a model's refusal reported as ``[move]``'s."""
    try:
        return spec.resolve(model, q0, q_d)
    except ParameterError as exc:
        raise error(f"[move]: {exc.rule}") from None
