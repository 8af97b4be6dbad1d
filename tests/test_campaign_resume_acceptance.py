"""A resume accepts a chunk file only when every condition of the acceptance rule holds.

The rule (docs/campaign.md, "resume"): a chunk file is used when it is readable, of this
campaign (its digest), of this chunk (its index), holds the chunk's number of runs, carries a
checksum, its pages pass their CRCs and its content (rows and envelope) matches the checksum;
else it is set aside as ``.rejected``, named in a warning, and computed again. Each case below
forges a chunk that breaks exactly one condition and keeps all the others (tests/
test_campaign_dask.py covers truncated files, flipped bytes and a changed value): the resume
must name it and compute it again, and end with the table of an uninterrupted campaign.
"""

from __future__ import annotations

import importlib
import logging
import shutil

import numpy as np
import pytest

import nlhinf

distributed = pytest.importorskip("dask.distributed")
pq = pytest.importorskip("pyarrow.parquet")


def campaign_module(name: str):
    """A module of the campaign package (``nlhinf.study.campaign``)."""
    return importlib.import_module(f"nlhinf.study.campaign.{name}")


SPEC = """
[campaign]
runs = 12
seed = {seed}
chunk_runs = 4

[simulation]
horizon = 0.3

[uncertain]
"*" = "±5%"
"initial.q" = {{ range = [-0.05, 0.05] }}

[[disturbances]]
kind = "noise"
channel = "w0"
amplitude = [0.0, 0.002]
band = [1.0, 40.0]
"""
CHUNK = "chunk-00000002.parquet"


@pytest.fixture(scope="module")
def client():
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0", silence_logs=logging.CRITICAL
        ) as cluster,
        distributed.Client(cluster) as cl,
    ):
        yield cl


def campaign_file(folder, seed=3):
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "c.toml"
    path.write_text(SPEC.format(seed=seed))
    return path


@pytest.fixture(scope="module")
def reference(tmp_path_factory, client):
    tmp = tmp_path_factory.mktemp("reference")
    path = campaign_file(tmp)
    return nlhinf.load_campaign(path).run(tmp / "out", client=client, progress=False, summarize=False)


def rewrite(path, *, meta=None, table=None):
    """Write the chunk file again as valid Parquet (CRCs right), with the given metadata/table."""
    old_meta = pq.read_metadata(path).metadata
    old_table = pq.read_table(path).replace_schema_metadata(None)
    table = old_table if table is None else table
    meta = dict(old_meta) if meta is None else meta
    with pq.ParquetWriter(path, table.schema, store_schema=False, write_page_checksum=True) as writer:
        writer.write_table(table)
        writer.add_key_value_metadata(meta)


def another_campaigns_chunk(out, plan):
    """Chunk 2 of the same campaign but another seed: its own digest, same index, same row count."""
    store, engine = campaign_module("store"), campaign_module("engine")
    other = nlhinf.load_campaign(campaign_file(out.parent / "other", seed=4)).plan()
    assert other.digest != plan.digest and other.chunk_range(2) == plan.chunk_range(2)
    forged = store.CampaignStore(out.parent / "other-out", other)
    forged.chunk_dir.mkdir(parents=True)
    path = forged.write_chunk(2, engine.monte_carlo_chunk(other, *other.chunk_range(2)))
    shutil.copy(path, out / "chunks" / CHUNK)


def another_chunks_file(out, plan):
    """Chunk 1's file (this campaign, same row count) under chunk 2's name."""
    shutil.copy(out / "chunks" / "chunk-00000001.parquet", out / "chunks" / CHUNK)


def fewer_runs(out, plan):
    """This campaign's chunk 2 written with its first 3 runs of 4 (digest, index, checksum right)."""
    store, engine = campaign_module("store"), campaign_module("engine")
    start, stop = plan.chunk_range(2)
    forged = store.CampaignStore(out.parent / "short-out", plan)
    forged.chunk_dir.mkdir(parents=True)
    path = forged.write_chunk(2, engine.monte_carlo_chunk(plan, start, stop - 1))
    assert pq.read_metadata(path).num_rows == stop - start - 1
    shutil.copy(path, out / "chunks" / CHUNK)


def no_checksum(out, plan):
    path = out / "chunks" / CHUNK
    meta = dict(pq.read_metadata(path).metadata)
    del meta[b"nlhinf.sha256"]
    rewrite(path, meta=meta)


def changed_envelope(out, plan):
    """One envelope value changed, the rows and the checksum kept."""
    path = out / "chunks" / CHUNK
    meta = dict(pq.read_metadata(path).metadata)
    env = np.frombuffer(meta[b"nlhinf.envelope"], dtype="<f8").copy()
    env[np.flatnonzero(np.isfinite(env))[0]] += 0.25
    meta[b"nlhinf.envelope"] = env.tobytes()
    rewrite(path, meta=meta)


def changed_envelope_times(out, plan):
    path = out / "chunks" / CHUNK
    meta = dict(pq.read_metadata(path).metadata)
    t = np.frombuffer(meta[b"nlhinf.envelope.t"], dtype="<f8").copy()
    t[-1] += 0.125
    meta[b"nlhinf.envelope.t"] = t.tobytes()
    rewrite(path, meta=meta)


def reordered_rows(out, plan):
    """The same rows in another order (every value kept, only the content digest can tell)."""
    path = out / "chunks" / CHUNK
    table = pq.read_table(path).replace_schema_metadata(None)
    rewrite(path, table=table.take([1, 0, 2, 3]))


CASES = {
    "another campaign": (another_campaigns_chunk, "belongs to another campaign or chunk"),
    "another chunk": (another_chunks_file, "belongs to another campaign or chunk"),
    "fewer runs": (fewer_runs, "belongs to another campaign or chunk"),
    "no checksum": (no_checksum, "has no checksum"),
    "changed envelope": (changed_envelope, "damaged: its content does not match its checksum"),
    "changed envelope times": (changed_envelope_times, "damaged: its content does not match its checksum"),
    "reordered rows": (reordered_rows, "damaged: its content does not match its checksum"),
}


def columns(table) -> dict:
    return {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_chunk_breaking_one_condition_is_named_set_aside_and_computed_again(tmp_path, client, reference, case):
    forge, reason = CASES[case]
    out = tmp_path / "out"
    shutil.copytree(reference.out, out)
    forge(out, reference.plan)
    with pytest.warns(UserWarning) as warned:
        again = nlhinf.load_campaign(campaign_file(tmp_path)).run(
            out, client=client, resume=True, progress=False, summarize=False
        )
    messages = [str(w.message) for w in warned]
    assert any(f"{CHUNK}': {reason}" in m and "computing it again" in m for m in messages), messages
    assert again.computed_chunks == 1
    assert (out / "chunks" / (CHUNK + ".rejected")).is_file()
    a, b = columns(reference.table()), columns(again.table())
    assert list(a) == list(b)
    for name in a:  # bit for bit the uninterrupted campaign (NaN = NaN)
        if a[name].dtype.kind == "f":
            assert np.array_equal(a[name], b[name], equal_nan=True), name
        else:
            assert list(a[name]) == list(b[name]), name


def test_an_untouched_folder_resumes_without_computing_or_rejecting(tmp_path, client, reference):
    """The control: the copy itself passes every condition (else the cases above prove nothing)."""
    out = tmp_path / "out"
    shutil.copytree(reference.out, out)
    again = nlhinf.load_campaign(campaign_file(tmp_path)).run(
        out, client=client, resume=True, progress=False, summarize=False
    )
    assert again.computed_chunks == 0
    assert not list((out / "chunks").glob("*.rejected"))
