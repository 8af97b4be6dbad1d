"""Values of a scenario file's tables, read with messages that name ``[table] key`` (shared by
the scenario reader and its URDF part, :mod:`nlhinf.study.urdf_scenario`)."""

from __future__ import annotations

from .._validate import file_number
from ..errors import ScenarioError


def where(table: str, key: str) -> str:
    """How a message names a key: ``[table] key``."""
    return f"[{table}] {key}"


def number(table: str, key: str, value) -> float:
    """A finite real number (int or float, not bool) as float, or a ScenarioError naming ``[table] key``."""
    return file_number(value, where(table, key), ScenarioError)
