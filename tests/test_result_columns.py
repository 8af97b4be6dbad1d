"""A run's named columns (SimulationResult.labels/columns): the names its docstrings give, each
column the matching slice of the run's arrays."""

from __future__ import annotations

import numpy as np
import pytest

import nlhinf

QD = (0.1, 0.3)


def run(friction):
    plant = nlhinf.Plant(nlhinf.TwoLinkArm(), friction)
    pd = nlhinf.PDGravity(plant, QD, kp=[200.0, 80.0], kd=[20.0, 8.0], tf=0.01)
    return nlhinf.simulate(plant, pd, horizon=0.05, dt=1e-3, q0=np.zeros(2))


@pytest.mark.parametrize(
    "friction, state", [(nlhinf.DahlFriction(), "Fd"), (nlhinf.LuGreFriction(), nlhinf.LuGreFriction().state_name)]
)
def test_the_labels_name_each_signal_per_joint(friction, state):
    r = run(friction)
    labels = r.labels()
    assert labels["q"] == ["q1", "q2"]
    assert labels["v"] == ["v1", "v2"]
    assert labels["s"] == [f"{state}1", f"{state}2"]
    assert labels["u"] == ["u1", "u2"] and labels["tau"] == ["tau1", "tau2"]
    assert labels["w"] == ["w0_1", "w0_2", "w1_1", "w1_2", "w2_1", "w2_2"]


def test_each_column_is_its_slice_of_the_run():
    r = run(nlhinf.DahlFriction())
    cols = r.columns()
    np.testing.assert_array_equal(cols["t"], r.t)
    for key, arr in (("q", r.q), ("v", r.v), ("s", r.s), ("u", r.u), ("tau", r.tau), ("w", r.w)):
        for i, label in enumerate(r.labels()[key]):
            np.testing.assert_array_equal(cols[label], arr[:, i], err_msg=label)
    assert len(cols) == 1 + 2 * 5 + 6 + len(r.controller_labels)
