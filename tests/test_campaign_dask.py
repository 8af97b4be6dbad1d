"""Campaigns on a real dask.distributed LocalCluster (worker processes): the results do not depend
on the workers or the chunk size, survive a killed worker and a killed client, and resume.

One 2-worker cluster is shared by the module; campaigns are small (short horizons, tens of runs).
No test asserts a time.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import time
import warnings
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import nlhinf
from conftest import CLI_FROM_A_SHELL, HANG_GUARD
from nlhinf.study.campaign import Uncertain, run_campaign
from nlhinf.study.campaign.engine import evaluate, monte_carlo_chunk
from nlhinf.study.campaign.store import CampaignStore

distributed = pytest.importorskip("dask.distributed")

SPEC = """
[campaign]
name = "test campaign"
runs = {runs}
seed = 3
chunk_runs = {chunk}

[simulation]
horizon = {horizon}

[uncertain]
"*" = "±5%"
"initial.q" = {{ range = [-0.05, 0.05] }}

[[disturbances]]
kind = "sinusoid"
channel = "w1"
amplitude = [0.0, 0.5]
frequency = [0.2, 5.0]

[[disturbances]]
kind = "noise"
channel = "w0"
joints = [1]
amplitude = [0.0, 0.002]
band = [1.0, 40.0]

[failure]
final_error = 0.05

[summary]
worst = 2
"""


def spec(tmp_path, runs=24, chunk=5, horizon=1.0, name="c.toml") -> Path:
    path = tmp_path / name
    path.write_text(SPEC.format(runs=runs, chunk=chunk, horizon=horizon))
    return path


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=logging.CRITICAL
    ) as c:
        yield c


@pytest.fixture(scope="module")
def client(cluster):
    with distributed.Client(cluster) as cl:
        yield cl


def columns(table) -> dict:
    return {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}


def assert_same_table(a, b):
    assert a.column_names == b.column_names and a.num_rows == b.num_rows
    ca, cb = columns(a), columns(b)
    for name in a.column_names:
        if ca[name].dtype.kind == "f":
            assert np.array_equal(ca[name], cb[name], equal_nan=True), name  # bit for bit (NaN = NaN)
        else:
            assert list(ca[name]) == list(cb[name]), name


def chunk_files(out: Path) -> list[str]:
    return sorted(p.name for p in (out / "chunks").iterdir())


@pytest.fixture(scope="module")
def reference(tmp_path_factory, client):
    """An uninterrupted campaign (chunks of 5 on the 2-worker cluster), with its summary."""
    tmp = tmp_path_factory.mktemp("reference")
    path = spec(tmp)
    result = run_campaign(
        nlhinf.load_campaign(path), tmp / "out", client=client, progress=False, source_text=path.read_text()
    )
    return result


def test_reference_campaign_holds_every_run_once_and_its_summary(reference):
    table = reference.table()
    assert list(columns(table)["run"]) == list(range(24))
    assert chunk_files(reference.out) == [f"chunk-{i:08d}.parquet" for i in range(5)]  # 24 runs in chunks of 5
    s = json.loads((reference.out / "summary.json").read_text())
    assert s["runs"] == 24 and s["failure"]["valid_runs"] == 24
    k = int(columns(table)["failed"].sum())
    assert s["failure"]["failed"] == k and s["failure"]["probability"] == pytest.approx(k / 24, rel=1e-15)
    assert [w["reproduced"] for w in s["worst_runs"]] == [True, True]
    for name in ("summary.md", "histograms.png", "envelope.png", "worst_run.png", "worst_runs.npz", "campaign.toml"):
        assert (reference.out / name).is_file(), name
    # the envelope bounds every run: the worst runs' trajectories lie inside it
    env = CampaignStore(reference.out, reference.plan).envelope()
    traj = np.load(reference.out / "worst_runs.npz")
    run = s["worst_runs"][0]["run"]
    e = traj[f"run{run}.q"] - traj[f"run{run}.q_d"]
    edges = np.searchsorted(traj[f"run{run}.t"], env["t"])
    tol = 1e-15  # e here is (e + q_d) - q_d of the stored q: a rounding away from the simulator's e
    for b in range(len(edges)):
        rows = slice(edges[b], edges[b + 1] if b + 1 < len(edges) else None)
        assert np.all(e[rows].min(axis=0) >= env["e_min"][:, b] - tol)
        assert np.all(e[rows].max(axis=0) <= env["e_max"][:, b] + tol)


def test_same_parquet_content_for_another_chunk_size_and_in_process(tmp_path, client, reference):
    path = spec(tmp_path, chunk=7)
    other = run_campaign(nlhinf.load_campaign(path), tmp_path / "out", client=client, progress=False, summarize=False)
    assert chunk_files(other.out) == [f"chunk-{i:08d}.parquet" for i in range(4)]
    assert_same_table(reference.table(), other.table())
    # and the same as evaluating every run here, in one chunk, without Dask
    local = monte_carlo_chunk(reference.plan, 0, 24)["columns"]
    for name in reference.table().column_names:
        a, b = columns(reference.table())[name], np.asarray(local[name])
        assert np.array_equal(a, b, equal_nan=True) if a.dtype.kind == "f" else list(a) == list(b), name


def test_same_parquet_content_with_one_worker_on_an_embedded_cluster(tmp_path, reference):
    path = spec(tmp_path, chunk=4)
    one = run_campaign(nlhinf.load_campaign(path), tmp_path / "out", workers=1, progress=False, summarize=False)
    assert_same_table(reference.table(), one.table())


def test_a_worker_killed_mid_campaign_loses_and_duplicates_nothing(tmp_path, client, reference):
    path = spec(tmp_path, chunk=2, horizon=1.0)  # 12 chunks
    pids = client.run(os.getpid)
    killed = []

    def kill_one_worker(index, path):
        if not killed:
            pid = next(iter(pids.values()))
            os.kill(pid, signal.SIGKILL)  # a process this test's cluster started
            killed.append(pid)

    result = run_campaign(
        nlhinf.load_campaign(path),
        tmp_path / "out",
        client=client,
        progress=False,
        summarize=False,
        on_chunk=kill_one_worker,
    )
    assert killed and result.computed_chunks == 12
    assert chunk_files(result.out) == [f"chunk-{i:08d}.parquet" for i in range(12)]
    assert_same_table(reference.table(), result.table())
    client.wait_for_workers(2, timeout=HANG_GUARD)  # the nanny restarts the worker for the next tests


def test_resume_after_killing_the_client_process_equals_an_uninterrupted_run(tmp_path, cluster, client, reference):
    # 60 chunks of one run each, so that the kill lands mid-campaign
    path = spec(tmp_path, runs=60, chunk=1, horizon=1.0)
    full = run_campaign(
        nlhinf.load_campaign(path), tmp_path / "full", client=client, progress=False, source_text=path.read_text()
    )
    out = tmp_path / "out"
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(
            filter(None, [str(Path(nlhinf.__file__).parents[1]), os.environ.get("PYTHONPATH")])
        ),
    }
    proc = subprocess.Popen(
        [*CLI_FROM_A_SHELL, "campaign", str(path), "--out", str(out), "--scheduler", cluster.scheduler_address],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
    )
    deadline = time.monotonic() + HANG_GUARD
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / "chunks").is_dir() and any(p.name.startswith("chunk-") for p in (out / "chunks").iterdir()):
            break
        time.sleep(0.002)
    os.kill(proc.pid, signal.SIGKILL)  # the client process this test started
    proc.wait(timeout=HANG_GUARD)
    visible = [n for n in chunk_files(out) if n.startswith("chunk-")]
    assert 1 <= len(visible) < 60, f"the kill did not land mid-campaign ({len(visible)} of 60 chunks)"
    for name in visible:  # every visible chunk is whole
        assert pq.read_metadata(out / "chunks" / name).num_rows == 1
    assert not (out / "summary.json").exists()
    resumed = run_campaign(
        nlhinf.load_campaign(path), out, client=client, resume=True, progress=False, source_text=path.read_text()
    )
    assert resumed.computed_chunks == 60 - len(visible)
    assert chunk_files(out) == [f"chunk-{i:08d}.parquet" for i in range(60)]  # no temporary file left
    assert_same_table(full.table(), resumed.table())
    assert json.loads((out / "summary.json").read_text()) == json.loads(
        (tmp_path / "full" / "summary.json").read_text()
    )
    # and its first 24 runs are the 24 runs of the reference campaign (same seed, other chunking)
    assert_same_table(reference.table(), resumed.table().slice(0, 24))


def test_resume_refuses_another_campaign_and_a_second_start(tmp_path, client, reference):
    other = spec(tmp_path, runs=25)
    with pytest.raises(nlhinf.CampaignError, match=r"different campaign \(runs differs\)"):
        run_campaign(nlhinf.load_campaign(other), reference.out, client=client, resume=True, progress=False)
    with pytest.raises(nlhinf.CampaignError, match="holds a campaign already"):
        run_campaign(nlhinf.load_campaign(other), reference.out, client=client, progress=False)


def test_a_folder_written_before_18_resumes_and_names_no_module(tmp_path, client, reference):
    """Before #18 a campaign's description named the arm's last knob (initial.s[1] on the 2-DOF
    arm) as its controller's type, and its digest was that description's: such a folder (built
    here as that nlhinf wrote it: manifest, two of five chunks) resumes with its digest, its runs
    are the reference's, and its summary names the controller. Nothing in it names a module of
    the package (the campaign's moved from nlhinf.analysis to nlhinf.study in #18)."""
    import hashlib
    from dataclasses import replace

    from nlhinf.study.campaign.plan import nlhinf_version

    plan = reference.plan
    described = {**plan.description, "controller": {**plan.description["controller"], "type": "initial.s[1]"}}
    text = json.dumps({**described, "nlhinf": nlhinf_version()}, sort_keys=True, separators=(",", ":"), allow_nan=True)
    before = replace(plan, description=described, digest=hashlib.sha256(text.encode()).hexdigest()[:32])
    assert before.digest != plan.digest
    out = tmp_path / "out"
    store = CampaignStore.create(out, before, spec(tmp_path).read_text())
    for i in (0, 3):
        store.write_chunk(i, monte_carlo_chunk(before, *before.chunk_range(i)))
    resumed = run_campaign(nlhinf.load_campaign(spec(tmp_path)), out, client=client, resume=True, progress=False)
    assert resumed.computed_chunks == 3 and resumed.plan.digest == before.digest
    assert_same_table(reference.table(), resumed.table())
    s = json.loads((out / "summary.json").read_text())
    assert s["digest"] == before.digest and s["controller"]["type"] == "hinf"
    for path in [out / "campaign.json", *sorted((out / "chunks").iterdir())]:
        data = path.read_bytes()
        assert b"nlhinf.study" not in data and b"nlhinf.analysis" not in data, path.name
    # another campaign in such a folder is still refused
    with pytest.raises(nlhinf.CampaignError, match=r"different campaign \(runs differs\)"):
        run_campaign(nlhinf.load_campaign(spec(tmp_path, runs=25)), out, client=client, resume=True, progress=False)


def test_a_finished_campaign_resumes_to_the_same_summary_without_a_cluster(tmp_path, reference):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(reference.out, out)
    (out / "summary.json").unlink()
    again = run_campaign(
        nlhinf.load_campaign(out / "campaign.toml"), out, resume=True, progress=False, scheduler="tcp://127.0.0.1:1"
    )  # never contacted: nothing is missing
    assert again.computed_chunks == 0
    ref = json.loads((reference.out / "summary.json").read_text())
    assert json.loads((out / "summary.json").read_text())["failure"] == ref["failure"]


def test_a_chunk_that_fails_while_written_leaves_no_file(tmp_path, reference, monkeypatch):
    store = CampaignStore(tmp_path, reference.plan)
    store.chunk_dir.mkdir()
    chunk = monte_carlo_chunk(reference.plan, 0, 5)

    def broken(self, table, *args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(pq.ParquetWriter, "write_table", broken)
    with pytest.raises(OSError, match="disk full"):
        store.write_chunk(0, chunk)
    assert list(store.chunk_dir.iterdir()) == []


def test_worst_case_search_through_the_cluster_is_at_least_the_campaign_worst(tmp_path, client):
    campaign = nlhinf.Campaign(
        runs=16,
        seed=5,
        chunk_runs=4,
        parameters={"arm.m11": Uncertain.percent(10), "friction.fc": Uncertain.percent(20)},
        scenario=nlhinf.Scenario(horizon=1.0),
        worst_case=nlhinf.study.campaign.WorstCaseOptions(metric="iae", population=6, generations=2, seeded_from=3),
    )
    result = run_campaign(campaign, tmp_path / "out", client=client, progress=False)
    wc = result.worst_case
    cols = columns(result.table())
    assert wc.campaign_worst == np.max(cols["iae"])
    assert wc.value >= wc.campaign_worst  # the campaign's worst run is in the first population
    assert 6 <= wc.evaluations <= 6 * 3 and wc.evaluations % 6 == 0 and len(wc.seeded_runs) == 3
    # the reported point, simulated again here, has the reported value
    plan = result.plan
    again = evaluate(plan, np.array([0]), np.array([wc.seed]), np.array([[wc.parameters[k] for k in plan.knob_names]]))
    assert again["columns"]["iae"][0] == wc.value
    for name in ("worst_case.png", "worst_case.npz"):
        assert (tmp_path / "out" / name).is_file()
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["worst_case"]["value"] == wc.value


def test_an_unreachable_scheduler_is_a_named_error_and_writes_nothing(tmp_path):
    from nlhinf.study.campaign.runner import CampaignRunError, dask_client

    with pytest.raises(CampaignRunError, match=r"--scheduler tcp://127.0.0.1:9: cannot connect"):
        with dask_client("tcp://127.0.0.1:9", timeout=1.0):
            pass
    campaign = nlhinf.load_campaign(spec(tmp_path, runs=2))
    with pytest.raises(CampaignRunError, match="cannot connect"):
        run_campaign(campaign, tmp_path / "out", scheduler="tcp://127.0.0.1:9", progress=False, connect_timeout=1.0)
    assert not (tmp_path / "out").exists()


def test_a_controller_registered_only_here_runs_on_the_workers(tmp_path, client):
    from nlhinf.study.campaign import CONTROLLERS, ControllerKind, register_controller

    def build(recipe):  # a closure: it travels with the plan (cloudpickle), the workers need no registry entry
        return nlhinf.PDGravity(recipe["plant"], recipe["q_d"], kp=recipe["gain"], kd=recipe["gain"] / 10)

    register_controller(
        ControllerKind(
            "test_pd",
            ("gain",),
            lambda table, n: {"gain": float(table.get("gain", 50.0))},
            lambda nominal, q_d, params, design: {"plant": nominal, "q_d": tuple(q_d), **params},
            build,
        )
    )
    try:
        campaign = nlhinf.Campaign(
            controller="test_pd",
            controller_params={"gain": 80.0},
            runs=6,
            chunk_runs=3,
            parameters={"arm.m11": Uncertain.percent(5)},
            scenario=nlhinf.Scenario(horizon=0.5),
        )
        result = run_campaign(campaign, tmp_path / "out", client=client, progress=False, summarize=False)
        local = monte_carlo_chunk(result.plan, 0, 6)["columns"]
        assert np.array_equal(columns(result.table())["iae"], local["iae"])
    finally:
        del CONTROLLERS["test_pd"]


def test_a_chunk_that_fails_on_a_worker_is_one_named_error_and_keeps_the_folder_resumable(tmp_path, client):
    from nlhinf.study.campaign import CONTROLLERS, ControllerKind, register_controller
    from nlhinf.study.campaign.runner import CampaignRunError

    here = os.getpid()

    def build(recipe):  # builds here (the plan checks it), fails in the worker processes
        if os.getpid() != here:
            raise RuntimeError("no controller on this worker")
        return nlhinf.PDGravity(recipe["plant"], recipe["q_d"], kp=50.0, kd=5.0)

    register_controller(
        ControllerKind(
            "broken_on_workers",
            (),
            lambda table, n: {},
            lambda nominal, q_d, params, design: {"plant": nominal, "q_d": tuple(q_d)},
            build,
        )
    )
    try:
        campaign = nlhinf.Campaign(
            controller="broken_on_workers", runs=4, chunk_runs=2, scenario=nlhinf.Scenario(horizon=0.2)
        )
        with pytest.raises(CampaignRunError, match=r"chunk \d \(runs \d\.\.\d\) failed: RuntimeError: no controller"):
            run_campaign(campaign, tmp_path / "out", client=client, progress=False)
        assert (tmp_path / "out" / "campaign.json").is_file() and chunk_files(tmp_path / "out") == []
    finally:
        del CONTROLLERS["broken_on_workers"]


# ----------------------------------------------------------------- issue #23, class 8: integrity and signals


def _copy_of_reference(tmp_path, reference) -> Path:
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(reference.out, out)
    (out / "summary.json").unlink()
    return out


def _flip_a_data_byte(path: Path) -> None:
    """Flip one byte inside the column data (after the 4-byte magic, well before the footer)."""
    data = bytearray(path.read_bytes())
    footer = int.from_bytes(data[-8:-4], "little")  # Parquet: ... footer, its length, "PAR1"
    at = 4 + (len(data) - 8 - footer - 4) // 2
    data[at] ^= 0xFF
    path.write_bytes(bytes(data))


def _same_values_but_one(path: Path) -> None:
    """Rewrite a chunk as valid Parquet (its pages' CRCs right) with one IAE changed, keeping its
    metadata: only the content checksum can tell (the issue's impossible IAE minimum)."""
    import pyarrow as pa

    meta = pq.read_metadata(path).metadata
    table = pq.read_table(path)
    iae = table.column("iae").to_numpy().copy()
    iae[0] = -27.3
    table = table.set_column(table.column_names.index("iae"), "iae", pa.array(iae)).replace_schema_metadata(None)
    with pq.ParquetWriter(path, table.schema, store_schema=False, write_page_checksum=True) as writer:
        writer.write_table(table)
        writer.add_key_value_metadata(meta)


@pytest.mark.parametrize(
    "damage, reason",
    [
        (_flip_a_data_byte, "damaged"),
        (_same_values_but_one, "damaged: its content does not match its checksum"),
        (lambda p: p.write_bytes(p.read_bytes()[: len(p.read_bytes()) // 2]), "not a readable chunk file"),
        (
            lambda p: p.write_bytes(p.with_name("chunk-00000001.parquet").read_bytes()),
            "belongs to another campaign or chunk",
        ),
    ],
    ids=["flipped byte", "valid parquet, changed value", "truncated", "foreign"],
)
def test_resume_names_and_recomputes_a_damaged_chunk(tmp_path, client, reference, damage, reason):
    out = _copy_of_reference(tmp_path, reference)
    chunk = out / "chunks" / "chunk-00000002.parquet"
    damage(chunk)
    with pytest.warns(UserWarning) as warned:
        again = run_campaign(
            nlhinf.load_campaign(out / "campaign.toml"), out, client=client, resume=True, progress=False
        )
    messages = [str(w.message) for w in warned]
    assert any(f"{chunk.name}': {reason}" in m and "computing it again" in m for m in messages), messages
    assert again.computed_chunks == 1
    assert chunk_files(out) == sorted(
        [f"chunk-{i:08d}.parquet" for i in range(5)] + ["chunk-00000002.parquet.rejected"]
    )
    assert_same_table(reference.table(), again.table())  # bit for bit the uninterrupted campaign
    ref = json.loads((reference.out / "summary.json").read_text())
    assert json.loads((out / "summary.json").read_text())["failure"] == ref["failure"]


@st.composite
def chunk_damage(draw):
    """(chunk index, damage): 1-4 bytes flipped anywhere (magic, pages, footer, its length), the
    file cut at any length, bytes appended, a range zeroed, or another chunk's bytes."""
    index = draw(st.integers(0, 4))
    kind = draw(st.sampled_from(["flip", "cut", "append", "zero", "other"]))
    if kind == "flip":
        where = draw(st.lists(st.floats(0.0, 1.0, exclude_max=True), min_size=1, max_size=4))
        return index, ("flip", where)
    if kind == "cut":
        return index, ("cut", draw(st.floats(0.0, 1.0, exclude_max=True)))
    if kind == "append":
        return index, ("append", draw(st.binary(min_size=1, max_size=64)))
    if kind == "zero":
        return index, ("zero", draw(st.floats(0.0, 1.0, exclude_max=True)), draw(st.integers(1, 256)))
    return index, ("other", draw(st.integers(1, 4)))


def _damaged(data: bytes, damage, chunks: Path, index: int) -> bytes:
    out = bytearray(data)
    if damage[0] == "flip":
        for at in damage[1]:
            out[int(at * len(out))] ^= 0xFF
    elif damage[0] == "cut":
        del out[int(damage[1] * len(out)) :]
    elif damage[0] == "append":
        out += damage[1]
    elif damage[0] == "zero":
        start = int(damage[1] * len(out))
        out[start : start + damage[2]] = bytes(len(out[start : start + damage[2]]))
    else:
        out = bytearray((chunks / f"chunk-{(index + damage[1]) % 5:08d}.parquet").read_bytes())
    return bytes(out)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(chunk_damage())
def test_generated_chunk_damage_is_never_used(tmp_path_factory, client, reference, case):
    """Issue #23 class 8, generated: whatever is done to a chunk's bytes, --resume either finds it
    usable (its data intact) or names it and computes it again; the campaign's table is the
    uninterrupted one, bit for bit."""
    index, damage = case
    out = _copy_of_reference(tmp_path_factory.mktemp("damage"), reference)
    chunk = out / "chunks" / f"chunk-{index:08d}.parquet"
    original = chunk.read_bytes()
    chunk.write_bytes(_damaged(original, damage, out / "chunks", index))
    changed = chunk.read_bytes() != original
    with warnings.catch_warnings(record=True) as warned:
        warnings.simplefilter("always")
        again = run_campaign(
            nlhinf.load_campaign(out / "campaign.toml"), out, client=client, resume=True, progress=False
        )
    named = [str(w.message) for w in warned if chunk.name in str(w.message) and "computing it again" in str(w.message)]
    # recomputed and named, or kept: then only because its data are intact (a byte of metadata no
    # check covers may differ), which the bit-for-bit table below proves
    assert again.computed_chunks == len(named) <= (1 if changed else 0), named
    assert_same_table(reference.table(), again.table())


def test_a_second_run_on_the_same_folder_is_refused_while_the_first_holds_it(tmp_path, client, reference):
    from nlhinf.study.campaign.store import CampaignLocked, lock_folder

    out = _copy_of_reference(tmp_path, reference)
    held, _ = lock_folder(out)  # as a running campaign holds it (flock: per open file)
    try:
        with pytest.raises(CampaignLocked, match=r"another nlhinf campaign is running in this folder \(process \d+\)"):
            run_campaign(nlhinf.load_campaign(out / "campaign.toml"), out, client=client, resume=True, progress=False)
    finally:
        held.close()
    new = tmp_path / "new"
    held, _ = lock_folder(new)  # a new campaign just started there
    try:
        with pytest.raises(CampaignLocked):
            run_campaign(nlhinf.load_campaign(out / "campaign.toml"), new, client=client, progress=False)
    finally:
        held.close()
    again = run_campaign(nlhinf.load_campaign(out / "campaign.toml"), out, client=client, resume=True, progress=False)
    assert again.computed_chunks == 0  # released: it runs


def test_a_closed_scheduler_port_is_refused_by_the_probe_not_the_client_timeout(tmp_path):
    from nlhinf.study.campaign.runner import CampaignRunError

    campaign = nlhinf.load_campaign(spec(tmp_path, runs=2))
    with pytest.raises(CampaignRunError, match=r"tcp://127.0.0.1:9: cannot connect \(Connection refused\)"):
        run_campaign(campaign, tmp_path / "out", scheduler="tcp://127.0.0.1:9", progress=False, connect_timeout=600)
    assert not (tmp_path / "out").exists()


def test_chunks_are_submitted_in_a_bounded_window(tmp_path, client, reference):
    """Never more than IN_FLIGHT_PER_WORKER x workers chunk tasks at once, whatever the campaign's size."""
    from nlhinf.study.campaign.runner import IN_FLIGHT_PER_WORKER

    path = spec(tmp_path, runs=24, chunk=1)
    seen = []

    def count(index, path):  # the chunk tasks not finished yet (the one just written is finished)
        seen.append(
            sum(
                1
                for key, state in client.futures.items()
                if str(key).startswith("nlhinf-campaign-") and state.status != "finished"
            )
        )

    result = run_campaign(
        nlhinf.load_campaign(path), tmp_path / "out", client=client, progress=False, summarize=False, on_chunk=count
    )
    assert len(seen) == 24 and max(seen) <= IN_FLIGHT_PER_WORKER * 2
    assert_same_table(reference.table(), result.table())


def test_resume_without_the_worst_case_search_removes_its_old_files(tmp_path, client):
    campaign = nlhinf.Campaign(
        runs=8,
        seed=5,
        chunk_runs=4,
        parameters={"arm.m11": Uncertain.percent(10)},
        scenario=nlhinf.Scenario(horizon=0.5),
        worst_case=nlhinf.study.campaign.WorstCaseOptions(metric="iae", population=5, generations=1, seeded_from=2),
    )
    out = tmp_path / "out"
    run_campaign(campaign, out, client=client, progress=False)
    assert (out / "worst_case.png").is_file() and (out / "worst_case.npz").is_file()
    (out / "notes.txt").write_text("mine\n")  # not the summary's: never touched
    run_campaign(campaign, out, client=client, resume=True, worst_case=False, progress=False)
    s = json.loads((out / "summary.json").read_text())
    assert not any(name.startswith("worst_case") for name in s["files"]) and s.get("worst_case") is None
    assert not (out / "worst_case.png").exists() and not (out / "worst_case.npz").exists()
    assert all((out / name).is_file() for name in s["files"]) and (out / "notes.txt").read_text() == "mine\n"


def _cli_until_first_chunk(tmp_path, path, out):
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(
            filter(None, [str(Path(nlhinf.__file__).parents[1]), os.environ.get("PYTHONPATH")])
        ),
    }
    proc = subprocess.Popen(
        [*CLI_FROM_A_SHELL, "campaign", str(path), "--out", str(out), "--workers", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,  # its own process group, as a terminal's foreground job
    )
    deadline = time.monotonic() + HANG_GUARD
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / "chunks").is_dir() and any(p.name.startswith("chunk-") for p in (out / "chunks").iterdir()):
            break
        time.sleep(0.01)
    return proc


@pytest.mark.parametrize(
    "sig, to_group, status, words",
    [(signal.SIGINT, True, 130, "interrupted"), (signal.SIGTERM, False, 143, "terminated (SIGTERM)")],
    ids=["ctrl-c to the group", "sigterm"],
)
def test_a_signal_ends_the_cli_with_one_line_and_a_resumable_folder(tmp_path, client, sig, to_group, status, words):
    path = spec(tmp_path, runs=200, chunk=1, horizon=1.0)
    out = tmp_path / "out"
    proc = _cli_until_first_chunk(tmp_path, path, out)
    assert proc.poll() is None, proc.communicate()
    if to_group:  # Ctrl-C at a terminal: the CLI and its cluster's worker processes all get SIGINT
        os.killpg(proc.pid, sig)
    else:
        os.kill(proc.pid, sig)
    _, err = proc.communicate(timeout=HANG_GUARD)
    assert proc.returncode == status
    assert err.splitlines() == [
        f"nlhinf campaign: {words}; the finished chunks are in {out}/chunks: finish with --resume"
    ], err
    resumed = run_campaign(nlhinf.load_campaign(path), out, client=client, resume=True, progress=False, summarize=False)
    assert resumed.table().num_rows == 200
