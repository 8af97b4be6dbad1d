"""Parallel tuning (issue #22): a generation's candidates evaluated on worker processes or on a
Dask cluster give the same search, evaluation for evaluation, as the serial tuner."""

from __future__ import annotations

import logging
from dataclasses import replace

import pytest

import nlhinf
from nlhinf.cli import main
from nlhinf.tuning import Case, Requirements, Spec, spec_to_toml, tune, tune_families


def small_spec(budget: int) -> Spec:
    """Nominal plant, a still and a pushed case, 2 s: quick, and the pushed case separates designs."""
    return Spec(
        name="parallel",
        plant=nlhinf.Plant(torque_limit=40.0),
        requirements=Requirements(settling_time=1.5, overshoot=20.0, peak_torque=40.0, final_error=5e-3),
        corners=0.0,
        cases=(Case("still", (0.0,) * 6), Case("pushed", (0.0, 0.0, 0.5, 0.5, 0.0, 0.0))),
        horizon=2.0,
        budget=budget,
        families=("pid",),
    ).checked()


def same_search(a, b):
    """Two searches are the same: every objective in order, the best point and its margins."""
    assert a.history == b.history
    assert a.evaluations == b.evaluations and a.failed == b.failed
    assert a.best.params == b.best.params
    assert a.best.margins == b.best.margins and a.best.values == b.best.values


@pytest.mark.parametrize("family, budget", [("pid", 24), ("hinf_weighted", 14)])
def test_worker_processes_give_the_serial_search(family, budget):
    # budget ≥ the first generation's size (5 × dim) · 0.7: the first generation runs in parallel
    spec = small_spec(budget)
    serial = tune(None, spec, family)
    parallel = tune(None, spec, family, workers=2)
    same_search(serial, parallel)
    assert serial.best.objective < 1000.0  # a real search, not every candidate failed


def test_a_dask_cluster_gives_the_serial_search_and_does_the_work():
    distributed = pytest.importorskip("distributed")
    spec = small_spec(20)
    serial = tune(None, spec, "pid")
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=logging.CRITICAL
        ) as cluster,
        distributed.Client(cluster) as client,
        distributed.get_task_stream(client) as stream,
    ):
        on_dask = tune(None, spec, "pid", executor=client)
    same_search(serial, on_dask)
    # the first generation (5 × 4 points, 70 % of the budget: 14 new ones) ran on the cluster
    evaluated = [t for t in stream.data if t["key"].startswith("_evaluate_on_dask")]
    assert len(evaluated) == 14


@pytest.mark.parametrize(
    "kwargs, exc, name",
    [
        (dict(workers=0), nlhinf.ParameterError, "workers"),
        (dict(workers=1.5), TypeError, "workers"),
        (dict(executor=object()), TypeError, "executor"),
    ],
)
def test_bad_parallel_arguments_are_named(kwargs, exc, name):
    with pytest.raises(exc, match=name):
        tune(None, small_spec(4), "pid", **kwargs)


def test_cli_workers_option(tmp_path, capsys):
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text(spec_to_toml(replace(small_spec(4), families=("pd_gravity",))))
    assert main(["tune", str(spec_file), "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert "--workers" in err and "must be >= 1" in err and "Traceback" not in err
    assert main(["tune", str(spec_file), "--workers", "2"]) == 0
    assert "PD + gravity" in capsys.readouterr().out


def test_families_side_by_side_give_each_family_alone():
    # hinf_paper is started first (the costliest); the results still come in the order asked for
    spec = replace(small_spec(10), families=("pd_gravity", "pid", "hinf_paper", "friction_observer"))
    alone = [tune(None, spec, name) for name in spec.families]
    side_by_side = tune_families(spec, workers=2)
    assert [r.family.name for r in side_by_side] == list(spec.families)
    for a, b in zip(alone, side_by_side):
        same_search(a, b)
        assert a.gains == b.gains  # the controller rebuilt in this process is the same design


def test_families_on_a_dask_cluster_come_back_in_the_order_asked_for():
    # the H∞ family is submitted first; the results are still in the spec's order, each the search alone
    distributed = pytest.importorskip("distributed")
    spec = replace(small_spec(8), families=("pid", "hinf_paper"))
    alone = [tune(None, spec, name) for name in spec.families]
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=logging.CRITICAL
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        on_dask = tune_families(spec, executor=client)
    assert [r.family.name for r in on_dask] == list(spec.families)
    for a, b in zip(alone, on_dask):
        same_search(a, b)
        assert a.gains == b.gains
