"""Joint logs: reading a CSV or Parquet file (or arrays) and checking it is usable.

The columns of a log, one row per sample (the shape of a robot's joint-state log):

    t                 time stamps [s], strictly increasing (non-uniform: jitter is fine); also
                      accepted as ``time``
    q_<joint>         joint position [rad] (or [m] for a prismatic joint), one per arm joint
    dq_<joint>        joint velocity [rad/s], optional (all joints or none)
    tau_<joint>       measured joint torque [N m], one per arm joint

``<joint>`` is the arm's joint name (``shoulder_pan_joint`` for the UR5, ``panda_joint1`` for the
Panda, ``1`` and ``2`` for the built-in 2-DOF arm). Other columns are ignored; a ``q_``/``dq_``/
``tau_`` column of a joint the arm does not have is an error (a misspelt name would otherwise be
dropped silently).

Every problem is a :class:`LogError` (a :class:`~nlhinf.ParameterError`) naming the column or
argument, the value and the rule. Only regular files are read, at most ``max_bytes`` of them.
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._files import read_bytes
from ..errors import FileError, ParameterError, shown_path
from ..errors import short_repr as _short

#: Largest log file read [bytes] unless told otherwise (a 7-joint 1 kHz CSV of 20 s is ~ 6 MB).
MAX_BYTES = 512 * 1024 * 1024
#: Fewest samples a log must hold (the derivative filter and the fit need many more than the
#: parameters; the parameter count is checked later, see MIN_SAMPLES_PER_PARAMETER).
MIN_SAMPLES = 200
#: A time step longer than this many times the median step is a gap (a dropped stretch of log).
GAP_FACTOR = 5.0
TIME_COLUMNS = ("t", "time")
PREFIXES = ("q_", "dq_", "tau_")


class LogError(ParameterError):
    """A joint log cannot be used: the message names the column (or argument), the value and the rule."""


@dataclass(frozen=True)
class JointLog:
    """A checked joint log.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Time stamps [s], strictly increasing.
    q : ndarray, shape (N, n)
        Joint positions, columns in the order of ``joints``.
    tau : ndarray, shape (N, n)
        Measured joint torques [N m].
    dq : ndarray, shape (N, n) or None
        Measured joint velocities, when the log has them.
    joints : tuple of str
        The joint names, in the arm's order.
    source : str
        Where the log came from (a path, or ``"arrays"``).
    """

    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    dq: np.ndarray | None
    joints: tuple
    source: str = "arrays"

    @property
    def samples(self) -> int:
        return int(self.t.size)

    @property
    def median_step(self) -> float:
        return float(np.median(np.diff(self.t)))

    def columns(self) -> dict:
        """The log as named columns (the file format above), e.g. for :meth:`to_csv`."""
        out = {"t": self.t}
        for k, j in enumerate(self.joints):
            out[f"q_{j}"] = self.q[:, k]
            if self.dq is not None:
                out[f"dq_{j}"] = self.dq[:, k]
            out[f"tau_{j}"] = self.tau[:, k]
        return out

    def to_csv(self, path) -> None:
        """Write the log as CSV in the format :func:`read_log` reads (full float precision)."""
        cols = self.columns()
        data = np.column_stack(list(cols.values()))
        np.savetxt(path, data, delimiter=",", header=",".join(cols), comments="", fmt="%.17g")

    def to_parquet(self, path) -> None:
        """Write the log as a Parquet file in the format :func:`read_log` reads."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        pq.write_table(pa.table({k: np.asarray(v) for k, v in self.columns().items()}), path)


# ------------------------------------------------------------------------------- reading files


class _UnreadableLog(FileError):
    """read_bytes's refusal, turned into a LogError naming the argument (log=...)."""


def _read_capped(path: Path, max_bytes: int) -> bytes:
    """The bytes of a regular file, at most max_bytes: the package's one reader (nlhinf._files:
    non-blocking open, only regular files, the cap counted while reading)."""
    try:
        return read_bytes(path, "log file", _UnreadableLog, max_bytes)
    except _UnreadableLog as exc:  # "<path>: <rule>": the rule, under the argument's name
        rule = str(exc).removeprefix(f"{shown_path(path)}: ")
        raise LogError("log", path, rule) from None


def _table_columns(data: bytes, path: Path) -> dict:
    """Named float columns of a CSV or Parquet file's bytes (Parquet recognized by its magic)."""
    import pyarrow as pa

    try:
        if data[:4] == b"PAR1":
            import pyarrow.parquet as pq

            table = pq.read_table(pa.BufferReader(data))
        else:
            import pyarrow.csv as pcsv

            if not data.strip():
                raise LogError("log", path, "is empty (expected a CSV header t,q_<joint>,...,tau_<joint>)")
            table = pcsv.read_csv(io.BytesIO(data))
    except LogError:
        raise
    except (pa.ArrowException, ValueError, OSError) as exc:
        kind = "Parquet" if data[:4] == b"PAR1" else "CSV"
        raise LogError("log", path, f"is not a readable {kind} file ({_short(str(exc))})") from None
    out = {}
    for name in table.column_names:
        column = table.column(name)
        try:
            out[name] = np.asarray(column.to_numpy(zero_copy_only=False), dtype=float)
        except (TypeError, ValueError, pa.ArrowException):
            if _wanted(name):
                first = next((v for v in column.to_pylist() if not _is_number(v)), None)
                raise LogError(f"column {name}", first, "must hold numbers only") from None
    return out


def _is_number(v) -> bool:
    try:
        float(v)
    except (TypeError, ValueError):
        return False
    return True


def _wanted(name: str) -> bool:
    return name in TIME_COLUMNS or name.startswith(PREFIXES)


# ------------------------------------------------------------------------------- checking


def _finite_column(name: str, values: np.ndarray) -> np.ndarray:
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        raise LogError(
            f"column {name}", float(values[bad[0]]), f"must be finite (row {int(bad[0])}; {bad.size} bad rows)"
        )
    return values


def check_time(t: np.ndarray, name: str = "t", gap_factor: float = GAP_FACTOR) -> None:
    """Strictly increasing time stamps without gaps longer than gap_factor × the median step."""
    dt = np.diff(t)
    bad = np.flatnonzero(~(dt > 0.0))
    if bad.size:
        k = int(bad[0])
        raise LogError(
            f"column {name}",
            float(t[k + 1]),
            f"time stamps must increase strictly: row {k + 1} ({t[k + 1]:.9g} s) follows row {k} ({t[k]:.9g} s)",
        )
    median = float(np.median(dt))
    gaps = np.flatnonzero(dt > gap_factor * median)
    if gaps.size:
        k = int(gaps[0])
        raise LogError(
            f"column {name}",
            float(t[k]),
            f"gap of {dt[k]:.4g} s after {t[k]:.6g} s (row {k}), more than {gap_factor:g} × the median step "
            f"{median:.4g} s ({gaps.size} gaps): split the log or fill it",
        )


def columns_to_log(columns: dict, joints, source: str = "arrays", gap_factor: float = GAP_FACTOR) -> JointLog:
    """A checked :class:`JointLog` from named columns (the file format of this module).

    Parameters
    ----------
    columns : mapping of str to array_like
        ``t`` (or ``time``), ``q_<joint>``, ``tau_<joint>`` and optionally ``dq_<joint>`` per joint.
    joints : sequence of str
        The arm's joint names, in its order.
    source : str
        Named in messages.
    gap_factor : float
        A time step longer than this times the median step is refused as a gap.

    Raises
    ------
    LogError
        A missing or unknown column, a non-finite value, non-monotonic time, a gap, too few samples.
    """
    joints = tuple(joints)
    names = list(columns)
    time_name = next((c for c in TIME_COLUMNS if c in columns), None)
    if time_name is None:
        raise LogError("log", source, f"has no time column (expected one named {' or '.join(TIME_COLUMNS)})")
    for name in names:
        for prefix in PREFIXES:
            if name.startswith(prefix) and name[len(prefix) :] not in joints:
                raise LogError(
                    f"column {name}",
                    name[len(prefix) :],
                    f"unknown joint; the arm's joints are {', '.join(joints)}",
                )
    cols = {}
    for name in names:
        if not _wanted(name):
            continue
        values = np.asarray(columns[name])
        if values.dtype.kind not in "fiu" or values.ndim != 1:
            raise LogError(f"column {name}", _short(values), "must be a 1-D array of real numbers")
        cols[name] = _finite_column(name, values.astype(float))
    lengths = {n: v.size for n, v in cols.items()}
    if len(set(lengths.values())) > 1:
        first = next(iter(lengths))
        other = next(n for n in lengths if lengths[n] != lengths[first])
        raise LogError(
            f"column {other}", lengths[other], f"has a different length than column {first} ({lengths[first]})"
        )
    for prefix in ("q_", "tau_"):
        missing = [j for j in joints if prefix + j not in cols]
        if missing:
            raise LogError(
                "log",
                source,
                f"has no column {prefix}{missing[0]} (every joint needs {prefix}<joint>: {', '.join(joints)})",
            )
    have_dq = [j for j in joints if "dq_" + j in cols]
    if have_dq and len(have_dq) != len(joints):
        missing = next(j for j in joints if j not in have_dq)
        raise LogError("log", source, f"has dq_ columns for some joints but not dq_{missing} (give all or none)")
    t = cols[time_name]
    if t.size < MIN_SAMPLES:
        raise LogError("log", source, f"has {t.size} samples; at least {MIN_SAMPLES} are needed")
    check_time(t, time_name, gap_factor)
    q = np.column_stack([cols["q_" + j] for j in joints])
    tau = np.column_stack([cols["tau_" + j] for j in joints])
    dq = np.column_stack([cols["dq_" + j] for j in joints]) if have_dq else None
    return JointLog(t=t, q=q, tau=tau, dq=dq, joints=joints, source=source)


def read_log(source, joints, *, max_bytes: int = MAX_BYTES, gap_factor: float = GAP_FACTOR) -> JointLog:
    """Read and check a joint log.

    Parameters
    ----------
    source : str, os.PathLike, mapping or JointLog
        A CSV or Parquet file (Parquet recognized by its content), named columns (see the module
        docstring), or a :class:`JointLog` (checked again against ``joints``).
    joints : sequence of str
        The arm's joint names.
    max_bytes : int
        Largest file read.
    gap_factor : float
        See :func:`columns_to_log`.

    Returns
    -------
    JointLog

    Raises
    ------
    LogError
        See :func:`columns_to_log`; also a missing, special, unreadable or too large file.
    """
    if isinstance(source, JointLog):
        if tuple(source.joints) != tuple(joints):
            raise LogError(
                "log", source.source, f"holds joints {', '.join(source.joints)}; the arm's are {', '.join(joints)}"
            )
        return columns_to_log(source.columns(), joints, source.source, gap_factor)
    if isinstance(source, dict):
        return columns_to_log(source, joints, "arrays", gap_factor)
    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        return columns_to_log(_table_columns(_read_capped(path, max_bytes), path), joints, str(path), gap_factor)
    raise TypeError(f"log={_short(source)}: must be a path, a mapping of columns or a JointLog")
