"""The output folder of a campaign: a manifest, one Parquet file per finished chunk, the summary.

Layout of ``DIR``::

    campaign.json            the manifest: format, digest, description, runs, chunk_runs, columns
    campaign.toml            the campaign file it was started from (when there was one)
    chunks/chunk-00000000.parquet ...   one file per finished chunk (rows sorted by run)
    summary.md, summary.json, *.png, *.npz   written once every chunk is there

    .nlhinf-lock             held (flock) by the process running the campaign: a second one is refused

A chunk file appears only whole: it is written to a temporary name in ``chunks/``, flushed to
disk (fsync), renamed, and the folder is fsynced. Each file's Parquet metadata names the
campaign's digest and the chunk's index, so a resumed campaign recognises its own chunks. Each
chunk also carries the min/max envelope of its runs' e(t) and τ(t) in its metadata, and the
SHA-256 of its content (every column's values and the envelope, see :func:`content_digest`);
its pages carry Parquet's CRC checksums too. A resume verifies every chunk: one that is
unreadable, truncated, of another campaign or chunk, or whose content does not match its
checksum is named, set aside as ``chunk-NNNNNNNN.parquet.rejected`` and computed again.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import re
import tempfile
from pathlib import Path
from typing import Any

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: no lock
    fcntl = None  # type: ignore[assignment]

import numpy as np

from ..._files import read_json, shown_path
from ...errors import short_repr as _short
from .plan import FORMAT, CampaignPlan, digest_of, nlhinf_version
from .uncertainty import CampaignError

_CHUNK = re.compile(r"^chunk-(\d{8})\.parquet$")
_TMP = re.compile(r"^\.chunk-\d{8}\.parquet\..*\.tmp$")
#: The lock file in a campaign folder (hidden; it stays: removing it would race with a second start).
LOCK_NAME = ".nlhinf-lock"
#: Files of the campaign folder that do not make it "not empty" for a new campaign.
_OURS_WHEN_EMPTY = {LOCK_NAME}


def _file_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_MODE = _file_mode()  # what open() would give: mkstemp's files are 0600


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory fds
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


def write_durable(path: Path, write) -> None:
    """Write a file with write(fh) via a temporary name in the same folder, fsync, rename, fsync
    the folder: the file is there complete or not at all."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, _MODE)
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    _fsync_dir(path.parent)


def write_bytes_durable(path: Path, data: bytes) -> None:
    """write_durable with the bytes data."""
    write_durable(path, lambda fh: fh.write(data))


def content_digest(table, envelope_bytes: bytes, times_bytes: bytes) -> str:
    """SHA-256 (hex) of a chunk's content: each column's name and its values in a canonical
    byte form (little-endian numbers, bools as bytes, strings as JSON), then the envelope and its
    times. Independent of how Parquet lays the data out, so it is computed again from what a
    reader gets back."""
    h = hashlib.sha256()
    import pyarrow as pa

    for name in table.column_names:
        column = table.column(name)
        h.update(name.encode() + b"\0")
        if pa.types.is_integer(column.type):
            h.update(b"i" + np.ascontiguousarray(column.to_numpy(zero_copy_only=False), dtype="<i8").tobytes())
        elif pa.types.is_floating(column.type):
            h.update(b"f" + np.ascontiguousarray(column.to_numpy(zero_copy_only=False), dtype="<f8").tobytes())
        elif pa.types.is_boolean(column.type):
            h.update(b"b" + np.ascontiguousarray(column.to_numpy(zero_copy_only=False), dtype="u1").tobytes())
        else:  # the reason strings (and None)
            h.update(b"s" + json.dumps(column.to_pylist()).encode())
        h.update(b"\1")
    h.update(envelope_bytes)
    h.update(b"\1")
    h.update(times_bytes)
    return h.hexdigest()


class CampaignLocked(CampaignError):
    """Another process is running a campaign in the same folder."""


def lock_folder(out: Path):
    """Take the campaign folder's lock (creating the folder if needed): returns the open lock
    file (keep it open while running; closing it releases the lock) and the folders created.

    Raises CampaignLocked if another process holds it."""
    from ..._files import make_dirs

    created = make_dirs(out) if not out.is_dir() else []
    path = out / LOCK_NAME
    try:
        fh = open(path, "a+")  # noqa: SIM115 - held open for the campaign's duration
    except OSError as exc:
        for d in reversed(created):
            d.rmdir()
        raise CampaignError(f"--out {shown_path(out)}: cannot create its lock file ({exc.strerror or exc})") from None
    if fcntl is None:  # pragma: no cover
        return fh, created
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        fh.seek(0)
        holder = fh.read().strip()
        fh.close()
        if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            raise CampaignLocked(
                f"--out {shown_path(out)}: another nlhinf campaign is running in this folder"
                + (f" (process {holder})" if holder.isdigit() else "")
                + "; wait for it to end, or choose another folder"
            ) from None
        raise CampaignError(f"--out {shown_path(out)}: cannot lock the folder ({exc.strerror or exc})") from None
    fh.seek(0)
    fh.truncate()
    fh.write(f"{os.getpid()}\n")
    fh.flush()
    return fh, created


def schema(plan: CampaignPlan):
    """The Arrow schema of a chunk file."""
    import pyarrow as pa

    fields = [pa.field("run", pa.int64()), pa.field("seed", pa.int64())]
    fields += [pa.field(name, pa.float64()) for name in plan.knob_names]
    fields += [pa.field(name, pa.float64()) for name in plan.metric_names]
    fields += [
        pa.field("diverged", pa.bool_()),
        pa.field("invalid", pa.bool_()),
        pa.field("failed", pa.bool_()),
        pa.field("diverged_at", pa.float64()),
        pa.field("reason", pa.string()),
    ]
    return pa.schema(fields)


def _first_difference(a, b, path: str = "") -> str | None:
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            sub = f"{path}.{key}" if path else str(key)
            if key not in a or key not in b:
                return sub
            diff = _first_difference(a[key], b[key], sub)
            if diff:
                return diff
        return None
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            diff = _first_difference(x, y, f"{path}[{i}]")
            if diff:
                return diff
        return None
    return None if a == b else path or "(top)"


def _described_before_18(plan: CampaignPlan) -> dict:
    """The description an nlhinf before issue #18 gave the same campaign: it named the arm's last
    knob (``initial.s[n-1]``, a shadowed loop variable) as the controller's type. The runs were
    the same, so such a folder resumes, keeping its digest (which its chunks carry)."""
    return {**plan.description, "controller": {**plan.description["controller"], "type": f"initial.s[{plan.dof - 1}]"}}


def _manifest_description(manifest: dict, plan: CampaignPlan) -> dict:
    """The plan's description as the folder's nlhinf wrote it (before #18, or since)."""
    theirs = manifest.get("description")
    before = _described_before_18(plan)
    controller = theirs.get("controller") if isinstance(theirs, dict) else None
    if isinstance(controller, dict) and controller.get("type") == before["controller"]["type"]:
        return before
    return plan.description


class CampaignStore:
    """A campaign's output folder (see the module docstring)."""

    def __init__(self, out: Path, plan: CampaignPlan):
        self.out = Path(out)
        self.plan = plan
        self.chunk_dir = self.out / "chunks"
        self._schema: Any = None
        #: (chunk path, why, where it was set aside) of the chunks a resume refused
        self.rejected: list[tuple[Path, str, Path]] = []

    # --- opening -------------------------------------------------------------------------
    @staticmethod
    def check_new(out) -> None:
        """Raise CampaignError if a new campaign may not start in ``out`` (nothing is written)."""
        out = Path(out)
        if out.exists() and not out.is_dir():
            raise CampaignError(f"--out {shown_path(out)}: exists and is not a folder")
        if (out / "campaign.json").exists():
            raise CampaignError(
                f"--out {shown_path(out)}: holds a campaign already (campaign.json); pass --resume to "
                "finish it, or choose another folder"
            )
        if out.is_dir() and any(p.name not in _OURS_WHEN_EMPTY for p in out.iterdir()):
            raise CampaignError(f"--out {shown_path(out)}: exists and is not empty; choose a new or empty folder")

    @classmethod
    def create(cls, out, plan: CampaignPlan, source_text: str | None = None) -> CampaignStore:
        """A new campaign folder with its manifest (and the campaign file it came from)."""
        cls.check_new(out)
        store = cls(out, plan)
        store.chunk_dir.mkdir(parents=True, exist_ok=True)
        if source_text is not None:
            write_bytes_durable(store.out / "campaign.toml", source_text.encode())
        write_bytes_durable(store.out / "campaign.json", (json.dumps(store.manifest(), indent=2) + "\n").encode())
        return store

    @classmethod
    def open_for_resume(cls, out, plan: CampaignPlan, chunk_runs_given: bool = False) -> CampaignStore:
        """The folder of an interrupted campaign, checked against ``plan`` (the same campaign).

        The manifest's chunk size is used; returns a store whose plan carries it.
        """
        from dataclasses import replace

        out = Path(out)
        where = f"--out {shown_path(out)}"
        path = out / "campaign.json"
        if not path.is_file():
            raise CampaignError(f"{where}: nothing to resume (no campaign.json); run without --resume to start")
        manifest = read_json(path, "campaign manifest", CampaignError)
        if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
            raise CampaignError(f"{where}: campaign.json is not an nlhinf campaign manifest ({FORMAT})")
        described = _manifest_description(manifest, plan)
        if described is not plan.description and manifest.get("digest") == digest_of(
            {**described, "nlhinf": nlhinf_version()}
        ):
            plan = replace(plan, digest=manifest["digest"])  # a folder from before #18: its chunks carry that digest
        if manifest.get("digest") != plan.digest:
            diff = _first_difference(manifest.get("description"), described)
            diff = None if diff == "(top)" else diff  # no description to compare: say no more than that
            raise CampaignError(
                f"{where}: was started from a different campaign"
                + (f" ({diff} differs)" if diff else " (another nlhinf version)")
                + "; resume with the same campaign file, or choose another folder"
            )
        chunk_runs = manifest.get("chunk_runs")
        if isinstance(chunk_runs, bool) or not isinstance(chunk_runs, int) or chunk_runs < 1:
            raise CampaignError(f"{where}: campaign.json has no valid chunk_runs")
        if chunk_runs_given and chunk_runs != plan.chunk_runs:
            raise CampaignError(
                f"chunk_runs={plan.chunk_runs}: the campaign in {shown_path(out)} was started with "
                f"chunk_runs = {chunk_runs}; resume with that (or leave it out)"
            )
        store = cls(out, replace(plan, chunk_runs=chunk_runs))
        if os.path.lexists(store.chunk_dir) and not store.chunk_dir.is_dir():
            raise CampaignError(f"{where}: its chunks is not a folder; the campaign's chunk files belong there")
        store.chunk_dir.mkdir(exist_ok=True)
        for item in store.chunk_dir.iterdir():  # leftovers of a chunk being written when it stopped
            if _TMP.match(item.name):
                item.unlink(missing_ok=True)
        for index in store.done():
            reason = store.chunk_fault(index)
            if reason is not None:  # set aside (never deleted: it may be someone's), computed again
                path = store.chunk_path(index)
                aside = path.with_name(path.name + ".rejected")
                os.replace(path, aside)
                store.rejected.append((path, reason, aside))
        return store

    def manifest(self) -> dict:
        p = self.plan
        return {
            "format": FORMAT,
            "digest": p.digest,
            "name": p.name,
            "runs": p.runs,
            "seed": p.seed,
            "chunk_runs": p.chunk_runs,
            "chunks": p.chunks,
            "controller": p.controller,
            "columns": schema(p).names,
            "knobs": p.knob_names,
            "metrics": p.metric_names,
            "description": p.description,
        }

    # --- chunks --------------------------------------------------------------------------
    def chunk_path(self, index: int) -> Path:
        return self.chunk_dir / f"chunk-{index:08d}.parquet"

    def done(self) -> list[int]:
        """Indices of the finished chunks on disk."""
        if not self.chunk_dir.is_dir():
            return []
        out = []
        for item in self.chunk_dir.iterdir():
            m = _CHUNK.match(item.name)
            if m and int(m.group(1)) < self.plan.chunks:
                out.append(int(m.group(1)))
        return sorted(out)

    def missing(self) -> list[int]:
        have = set(self.done())
        return [i for i in range(self.plan.chunks) if i not in have]

    def chunk_fault(self, index: int) -> str | None:
        """Why the chunk file ``index`` cannot be used (None: it is whole and this campaign's):
        unreadable or truncated, of another campaign or chunk, a page that fails its CRC, or
        content that does not match its SHA-256."""
        import pyarrow.parquet as pq

        path = self.chunk_path(index)
        try:
            meta = pq.read_metadata(path)
        except Exception as exc:  # noqa: BLE001 - any unreadable file is reported the same way
            return f"not a readable chunk file ({_short(str(exc))})"
        kv = meta.metadata or {}
        start, stop = self.plan.chunk_range(index)
        if (
            kv.get(b"nlhinf.campaign") != self.plan.digest.encode()
            or kv.get(b"nlhinf.chunk") != str(index).encode()
            or meta.num_rows != stop - start
        ):
            return "belongs to another campaign or chunk"
        expected = kv.get(b"nlhinf.sha256")
        if expected is None:
            return "has no checksum"
        try:
            table = pq.read_table(path, page_checksum_verification=True).replace_schema_metadata(None)
            actual = content_digest(table, kv[b"nlhinf.envelope"], kv[b"nlhinf.envelope.t"])
        except Exception as exc:  # noqa: BLE001 - a damaged page fails in many ways
            return f"damaged ({_short(str(exc))})"
        if actual.encode() != expected:
            return "damaged: its content does not match its checksum"
        return None

    def write_chunk(self, index: int, chunk: dict) -> Path:
        """Write one finished chunk (the engine's columns and envelope) atomically."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        if self._schema is None:
            self._schema = schema(self.plan)
        cols = chunk["columns"]
        table = pa.Table.from_pydict({name: cols[name] for name in self._schema.names}, schema=self._schema)
        env = chunk["envelope"]
        stack = np.stack([env["e_min"], env["e_max"], env["tau_min"], env["tau_max"]]).astype("<f8")
        envelope, times = stack.tobytes(), np.asarray(env["t"], "<f8").tobytes()
        meta = {
            b"nlhinf.campaign": self.plan.digest.encode(),
            b"nlhinf.chunk": str(index).encode(),
            b"nlhinf.envelope.shape": json.dumps(list(stack.shape)).encode(),
            b"nlhinf.envelope": envelope,
            b"nlhinf.envelope.t": times,
            b"nlhinf.sha256": content_digest(table, envelope, times).encode(),
        }
        path = self.chunk_path(index)

        def write(fh):
            with pq.ParquetWriter(fh, self._schema, store_schema=False, write_page_checksum=True) as writer:
                writer.write_table(table)
                writer.add_key_value_metadata(meta)

        write_durable(path, write)
        return path

    # --- reading ---------------------------------------------------------------------------
    def table(self, columns=None):
        """Every finished chunk as one Arrow table sorted by run (``columns``: a subset)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        parts = [pq.read_table(self.chunk_path(i), columns=columns).replace_schema_metadata(None) for i in self.done()]
        if not parts:
            sch = schema(self.plan)
            return sch.empty_table() if columns is None else sch.empty_table().select(columns)
        return (
            pa.concat_tables(parts).sort_by("run") if (columns is None or "run" in columns) else pa.concat_tables(parts)
        )

    def envelope(self) -> dict | None:
        """The min/max envelope over every finished run (None when no chunk has one)."""
        import pyarrow.parquet as pq

        merged, t = None, None
        for i in self.done():
            kv = pq.read_metadata(self.chunk_path(i)).metadata or {}
            shape = tuple(json.loads(kv[b"nlhinf.envelope.shape"]))
            stack = np.frombuffer(kv[b"nlhinf.envelope"], dtype="<f8").reshape(shape)
            if merged is None:
                merged = stack.copy()
                t = np.frombuffer(kv[b"nlhinf.envelope.t"], dtype="<f8").copy()
            else:
                merged[0::2] = np.fmin(merged[0::2], stack[0::2])
                merged[1::2] = np.fmax(merged[1::2], stack[1::2])
        if merged is None:
            return None
        return {"t": t, "e_min": merged[0], "e_max": merged[1], "tau_min": merged[2], "tau_max": merged[3]}
