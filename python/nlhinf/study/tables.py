"""Values of a scenario file's tables, read with messages that name ``[table] key`` (shared by
the scenario reader and its URDF part, :mod:`nlhinf.study.urdf_scenario`)."""

from __future__ import annotations

import math

from ..errors import ScenarioError, short_repr


def where(table: str, key: str) -> str:
    """How a message names a key: ``[table] key``."""
    return f"[{table}] {key}"


def number(table: str, key: str, value) -> float:
    """A finite real number (int or float, not bool) as float, or a ScenarioError naming ``[table] key``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where(table, key)}: expected a number, got {type(value).__name__} {short_repr(value)}")
    try:
        value = float(value)
    except OverflowError:
        raise ScenarioError(f"{where(table, key)}: must be finite, got {short_repr(value)}") from None
    if not math.isfinite(value):
        raise ScenarioError(f"{where(table, key)}: must be finite, got {value!r}")
    return value
