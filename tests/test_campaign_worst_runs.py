"""A campaign summary's "worst runs" are the top of an independent sort of its run table.

The rule (docs/campaign.md, the summary module): over the valid runs, the diverged ones first,
earliest divergence first, then the largest values of ``rank_by``; ties by run index. Here the
table is sorted again with Python's ``sorted`` on that rule and compared with summary.json. The
campaign is small but has every kind of row: a state bound of 3 makes two of its 16 runs diverge
(at different times), ±60 % on the inertias makes one sample invalid (a refused model).
"""

from __future__ import annotations

import json
import logging
import math

import numpy as np
import pytest

import nlhinf

distributed = pytest.importorskip("dask.distributed")

WORST = 6


@pytest.fixture(scope="module")
def client():
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0", silence_logs=logging.CRITICAL
        ) as cluster,
        distributed.Client(cluster) as cl,
    ):
        yield cl


def run(tmp_path, client, rank_by):
    path = tmp_path / "c.toml"
    path.write_text(
        f"""
[campaign]
runs = 16
seed = 1
chunk_runs = 8

[simulation]
horizon = 0.5
state_bound = 3.0

[uncertain]
"*" = "±60%"
"initial.q" = {{ range = [-0.3, 0.3] }}

[summary]
worst = {WORST}
rank_by = "{rank_by}"
"""
    )
    c = nlhinf.load_campaign(path)
    return c.run(tmp_path / "out", client=client, progress=False)


def independent_worst(table: dict, rank_by: str, n: int) -> list[int]:
    rows = [{k: table[k][i] for k in table} for i in range(len(table["run"]))]
    valid = [r for r in rows if not r["invalid"]]

    def key(r):
        if r["diverged"]:
            return (0, r["diverged_at"], 0.0, r["run"])
        v = r[rank_by]
        return (1, 0.0, -(v if v is not None and not math.isnan(v) else -math.inf), r["run"])

    return [r["run"] for r in sorted(valid, key=key)[:n]]


@pytest.mark.parametrize("rank_by", ["iae", "peak_tau"])
def test_the_worst_runs_are_the_top_of_an_independent_sort(tmp_path, client, rank_by):
    result = run(tmp_path, client, rank_by)
    table = result.table().to_pydict()
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    # The campaign has the rows the rule is about (else the test would check less than it says).
    assert sum(table["diverged"]) >= 2 and sum(table["invalid"]) >= 1
    assert len(set(x for x, d in zip(table["diverged_at"], table["diverged"]) if d)) >= 2
    expected = independent_worst(table, rank_by, WORST)
    got = [w["run"] for w in summary["worst_runs"]]
    assert got == expected
    by_run = {r: i for i, r in enumerate(table["run"])}
    for w in summary["worst_runs"]:
        i = by_run[w["run"]]
        assert w["rank_by"] == rank_by
        assert w["diverged"] == table["diverged"][i]
        assert w["seed"] == table["seed"][i]
        if not w["diverged"]:
            assert w["value"] == table[rank_by][i]
        for name in result.plan.knob_names:
            assert w["parameters"][name] == table[name][i]
    # The first non-diverged worst run is the largest value of the valid, non-diverged runs.
    ok = [table[rank_by][i] for i in range(len(table["run"])) if not table["invalid"][i] and not table["diverged"][i]]
    first_value = next(w["value"] for w in summary["worst_runs"] if not w["diverged"])
    assert first_value == np.max(ok)
