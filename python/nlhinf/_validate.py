"""Checks of the arguments that only the Python layer sees (synthesis, simulation options).

The value rules of models and controllers live in the C++ core (``cpp/include/nlhinf/check.hpp``)
and reach Python as :class:`~nlhinf.ParameterError`; nothing here repeats them. What this module
adds is strict typing at the Python boundary: real numbers only (bool, complex, str and object
values are refused with the argument's name, never silently converted) and shapes.
"""

from __future__ import annotations

import functools
import inspect
import math
import numbers
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np

from .errors import ParameterError
from .errors import short_repr as _short


def _type_name(value) -> str:
    return type(value).__name__


def real_scalar(value, name: str) -> float:
    """A finite real number (bool and complex are refused: they are almost always a mistake)."""
    if isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "fiu":
        value = value.item()
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        raise TypeError(f"{name}={_short(value)}: must be a real number, got {_type_name(value)}")
    try:
        value = float(value)
    except OverflowError:  # a Python int beyond float range
        raise ParameterError(name, value, "must be finite") from None
    if not math.isfinite(value):
        raise ParameterError(name, value, "must be finite")
    return value


def file_number(value, where: str, error: type[Exception]) -> float:
    """A number read from a file (int or float, not bool) as a finite float, or ``error`` naming
    ``where`` (the file's table and key as the user wrote them)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        raise error(f"{where}: expected a number, got {_type_name(value)} {_short(value)}")
    try:
        value = float(value)
    except OverflowError:  # a TOML integer beyond float range
        raise error(f"{where}: must be finite, got {_short(value)}") from None
    if not math.isfinite(value):
        raise error(f"{where}: must be finite, got {value!r}")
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


def integer(value, name: str, minimum: int | None = None, maximum: int | None = None) -> int:
    """An integer (bool refused) within [minimum, maximum]."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Integral, np.integer)):
        raise TypeError(f"{name}={_short(value)}: must be an integer, got {_type_name(value)}")
    value = int(value)
    if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
        rule = (
            f"must be an integer >= {minimum}"
            if maximum is None
            else f"must be an integer in [{minimum}, {maximum}]"
            if minimum is not None
            else f"must be <= {maximum}"
        )
        raise ParameterError(name, value, rule)
    return value


def positive_int(value, name: str) -> int:
    """An integer ≥ 1 (bool refused)."""
    return integer(value, name, minimum=1)


def ndim(value) -> int:
    """np.ndim(value), or -1 for what numpy cannot make an array of (a ragged list): then
    :func:`array` says what is wrong, naming the argument, instead of numpy."""
    try:
        return int(np.ndim(value))
    except (ValueError, TypeError, OverflowError, RecursionError):
        return -1


def array(value, name: str, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """A finite float64 array (a C-ordered copy) of this shape (None: any), from real numbers only."""
    if isinstance(value, (str, bytes)) or value is None:
        raise TypeError(
            f"{name}={_short(value)}: must be a real numeric array" + (f" of shape {shape}" if shape else "")
        )
    try:
        arr = np.asarray(value) if not isinstance(value, np.ndarray) else value
    except (ValueError, TypeError, OverflowError, RecursionError):  # ragged, or an object numpy refuses
        raise TypeError(
            f"{name}: must be a real numeric array"
            + (f" of shape {shape}" if shape else "")
            + " (got a ragged or non-numeric sequence)"
        ) from None
    if arr.dtype.kind not in "fiu":
        if arr.dtype.kind == "O":  # a ragged or mixed list: say so, not numpy's message
            raise TypeError(
                f"{name}: must be a real numeric array"
                + (f" of shape {shape}" if shape else "")
                + " (got a ragged or non-numeric sequence)"
            )
        extra = " (complex values are refused rather than losing their imaginary part)" if arr.dtype.kind == "c" else ""
        raise TypeError(f"{name}: must be a real numeric array, got dtype {arr.dtype}{extra}")
    arr = np.array(arr, dtype=np.float64, order="C")
    if shape is not None and arr.shape != tuple(shape):
        raise ParameterError(name, f"<array of shape {arr.shape}>", f"must have shape {tuple(shape)}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(name, value, "must be finite (no NaN or inf)")
    return arr


def vector(value, name: str, size: int) -> np.ndarray:
    return array(value, name, (size,))


def nonnegative_vector(value, name: str, size: int) -> np.ndarray:
    arr = vector(value, name, size)
    if np.any(arr < 0.0):
        raise ParameterError(name, value, "every entry must be >= 0")
    return arr


def symmetric_matrix(value, name: str, size: int, rtol: float = 1e-10) -> np.ndarray:
    arr = array(value, name, (size, size))
    scale = max(1.0, float(np.max(np.abs(arr)))) if arr.size else 1.0
    if arr.size and np.max(np.abs(arr - arr.T)) > rtol * scale:
        raise ParameterError(name, "<matrix>", f"must be symmetric (|A - A^T| <= {rtol:g} max|A|)")
    return arr


# ------------------------------------------------------------------------------- results


def _finite_everywhere(value) -> bool:
    if isinstance(value, tuple):
        return all(_finite_everywhere(v) for v in value)
    try:
        return bool(np.all(np.isfinite(value)))
    except TypeError:  # not numbers (a dict, a label): nothing to check
        return True


def _magnitude(value) -> float:
    try:
        a = np.abs(np.asarray(value, dtype=float))
        return float(np.max(a)) if a.size else 0.0
    except (TypeError, ValueError):
        return 0.0


_Method = TypeVar("_Method", bound=Callable[..., Any])


def finite_result(method: _Method) -> _Method:
    """Decorator of a model's or controller's Python face: a result that is not finite (the C++
    arithmetic overflowed for inputs that are each finite, e.g. ``bias(v=1e200)``) raises
    :class:`ParameterError` naming the argument of the largest magnitude (the one that drove it
    out of range), its value and the method, instead of returning inf/NaN."""
    signature = inspect.signature(method)

    @functools.wraps(method)
    def checked(self, *args, **kwargs):
        out = method(self, *args, **kwargs)
        if _finite_everywhere(out):
            return out
        given = signature.bind(self, *args, **kwargs).arguments
        given.pop(next(iter(signature.parameters)))  # self
        name = max(given, key=lambda k: _magnitude(given[k])) if given else "state"
        where = f"{type(self).__name__}.{method.__name__}"
        raise ParameterError(
            name,
            np.asarray(given[name]).tolist() if name in given else None,
            f"too large: {where} is not finite at it (the arithmetic overflows); use values of a physical size",
        )

    return cast(_Method, checked)


# ------------------------------------------------------------------------------- file schemas

#: In a schema: any JSON value (its depth is bounded by the reader).
ANY = object()
#: In a schema: a finite real number (an int or a float, not a bool).
NUMBER = float


def _expected(schema) -> str:
    if schema is ANY:
        return "any value"
    if schema is None:
        return "null"
    if isinstance(schema, tuple):
        return " or ".join(_expected(s) for s in schema)
    if isinstance(schema, list):
        return f"a list of {_expected(schema[0])}"
    if isinstance(schema, dict):
        return "an object"
    return {str: "a string", bool: "true or false", int: "an integer", float: "a finite number"}[schema]


def _matches(value, schema) -> bool:
    """The value's own type against a leaf schema (containers are walked by conform)."""
    if schema is ANY:
        return True
    if schema is None:
        return value is None
    if schema is float:  # an int beyond the float range is not a finite number either
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return False
        try:
            return math.isfinite(float(value))
        except OverflowError:
            return False
    if schema is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if isinstance(schema, list):
        return isinstance(value, list)
    if isinstance(schema, dict):
        return isinstance(value, dict)
    return isinstance(value, schema)


def conform(value, schema, error, where: str, path: str = "") -> None:
    """Raise ``error`` (a FileError kind) unless the parsed JSON ``value`` has the shape
    ``schema``; the message is ``where: path = value: expected ...`` naming the first misfit.

    A schema is a type (``str``, ``bool``, ``int``; ``float`` = NUMBER, a finite number),
    ``None`` (null), ``ANY``, a tuple (any of), a one-item list (a list of), a dict of keys (each
    required, ``"key?"`` optional; any other key refused) or ``{str: schema}`` (any keys).
    """
    shown = path or "the file"
    if isinstance(schema, tuple):
        for option in schema:
            try:
                conform(value, option, error, where, path)
                return
            except error:
                continue
        raise error(f"{where}: {shown} = {_short(value)}: expected {_expected(schema)}")
    if not _matches(value, schema):
        raise error(f"{where}: {shown} = {_short(value)}: expected {_expected(schema)}")
    if isinstance(schema, list):
        for i, item in enumerate(value):
            conform(item, schema[0], error, where, f"{path}[{i}]")
    elif isinstance(schema, dict) and set(schema) == {str}:
        for key, item in value.items():
            conform(item, schema[str], error, where, f"{path}.{key}" if path else str(key))
    elif isinstance(schema, dict):
        keys = {k.rstrip("?"): s for k, s in schema.items()}
        for key in value:
            if key not in keys:
                raise error(f"{where}: {path + '.' if path else ''}{_short(key)}: unknown key; known: {sorted(keys)}")
        for key, sub in schema.items():
            name = key.rstrip("?")
            if name in value:
                conform(value[name], sub, error, where, f"{path}.{name}" if path else name)
            elif not key.endswith("?"):
                raise error(f"{where}: {path + '.' if path else ''}{name}: missing")
