"""Argument checks shared by the public entry points: one place for the rules and messages."""

from __future__ import annotations

import math
import numbers

import numpy as np

from .errors import ParameterError


def real_scalar(value, name: str) -> float:
    """A finite real number (bool is refused: it is almost always a mistake)."""
    if isinstance(value, bool) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        if isinstance(value, np.ndarray) and value.shape == () and np.issubdtype(value.dtype, np.number):
            value = value.item()
        else:
            raise TypeError(f"{name}={value!r}: must be a real number, got {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(name, value, "must be finite")
    return value


def positive(value, name: str) -> float:
    value = real_scalar(value, name)
    if value <= 0.0:
        raise ParameterError(name, value, "must be > 0")
    return value


def nonnegative(value, name: str) -> float:
    value = real_scalar(value, name)
    if value < 0.0:
        raise ParameterError(name, value, "must be >= 0")
    return value


def positive_int(value, name: str) -> int:
    """An integer ≥ 1 (bool refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ParameterError(name, value, "must be an integer >= 1")
    return int(value)


def array(value, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """A finite float64 array of exactly this shape (a copy, C-ordered)."""
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name}={value!r}: must be a numeric array of shape {shape}")
    try:
        arr = np.array(value, dtype=np.float64, order="C")
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name}: must be a numeric array of shape {shape} ({exc})") from None
    if arr.shape != shape:
        raise ParameterError(name, value, f"must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(name, value, "must be finite (no NaN or inf)")
    return arr


def vector(value, name: str, size: int) -> np.ndarray:
    return array(value, name, (size,))


def positive_vector(value, name: str, size: int) -> np.ndarray:
    arr = vector(value, name, size)
    if np.any(arr <= 0.0):
        raise ParameterError(name, value, "every entry must be > 0")
    return arr


def nonnegative_vector(value, name: str, size: int) -> np.ndarray:
    arr = vector(value, name, size)
    if np.any(arr < 0.0):
        raise ParameterError(name, value, "every entry must be >= 0")
    return arr


def symmetric_matrix(value, name: str, size: int, rtol: float = 1e-10) -> np.ndarray:
    arr = array(value, name, (size, size))
    scale = max(1.0, float(np.max(np.abs(arr))))
    if np.max(np.abs(arr - arr.T)) > rtol * scale:
        raise ParameterError(name, "<matrix>", f"must be symmetric (|A - A^T| <= {rtol:g} max|A|)")
    return arr
