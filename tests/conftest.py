"""Shared fixtures and helpers: the paper's plant, a LuGre plant, stand-in SPD designs, the
relative-agreement measure of the parity tests.

The oracle lives in tests/oracle (``from oracle import reference as ref``); it is importable
because pytest puts this directory on sys.path for the conftest (rootdir-relative imports).
"""

import os
import sys

import numpy as np
import pytest
from hypothesis import settings

import nlhinf

# The suite's verdict must not depend on the draw: every machine and CI see the same examples
# (a draw found elsewhere is added as an @example). HYPOTHESIS_PROFILE=explore draws anew.
settings.register_profile("deterministic", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))

Q_D = np.array(nlhinf.PAPER_Q_DESIRED)

#: Seconds after which a subprocess, a pause or a barrier in a test counts as hung. A guard
#: against hangs only, never a timing claim: generous, because the suite also runs on a loaded
#: shared machine (a CLI start took over 2 min at a load average of 22).
HANG_GUARD = 900

#: Parity tolerance C++ ↔ oracle: both implement the same algorithm, so only round-off differs.
RTOL = 1e-12


def close(a, b, rtol=RTOL) -> bool:
    """Relative agreement: max |a − b| ≤ rtol · max(1, max |b|), b the oracle's values."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        return False
    scale = max(1.0, float(np.max(np.abs(b), initial=0.0)))
    return float(np.max(np.abs(a - b), initial=0.0)) <= rtol * scale


def spd_matrix(seed: int, size: int = 6, scale: float = 1.0) -> np.ndarray:
    """A random symmetric positive definite matrix (well conditioned)."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(size, size))
    return scale * (A @ A.T / size + np.eye(size))


def lugre_plant(**friction) -> nlhinf.Plant:
    """The paper's arm with LuGre friction (the package's defaults unless given)."""
    return nlhinf.Plant(friction=nlhinf.LuGreFriction(**friction))


#: A LuGre model soft enough for an observer stepped at 1 ms (σ0 = 100, so the decay rate
#: σ0|v|/g(v) stays near 1e2 1/s): the nominal model of the LuGre H∞ regulators in the tests.
SOFT_LUGRE = dict(
    sigma0=(100.0, 80.0), sigma1=(10.0, 8.0), sigma2=(1.0, 1.2), fc=(5.0, 1.0), fs=(6.0, 1.5), vs=(0.1, 0.1)
)


@pytest.fixture
def plant():
    return nlhinf.Plant()


@pytest.fixture
def spd_pair():
    return spd_matrix(1, scale=3.0), spd_matrix(2, scale=2.0)


#: The slowest tests (seconds of CPU each; measured with --durations), left out of the developer's
#: quick check only (scripts/test.sh --quick, which runs -m "not slow"); the suite runs them all.
#: A file name marks every test of the file; "file::name" one test (every parametrization).
SLOW = {
    "test_campaign_dask.py",
    "test_compare.py",
    "test_study.py",
    "test_output_atomic.py",
    "test_fuzz_cli_args.py",
    "test_fuzz_scenarios.py",
    "test_tune_parallel.py",
    "test_parity.py::test_closed_loop_trajectory_parity_20s",
    "test_properties.py::test_random_scalars_to_simulate_are_clean",
    "test_lugre.py::test_stiff_lugre_step_matches_a_stiff_reference",
    "test_lugre_stiff.py",
    "test_cli_errors.py::test_subprocess_divergence_and_refusal_have_no_traceback",
    "test_fuzz_core.py::test_random_hostile_batches_never_crash_the_core",
    "test_friction_observer.py::test_dahl_estimate_converges_while_the_joints_move",
}


def pytest_collection_modifyitems(items):
    for item in items:
        file = item.path.name
        if file in SLOW or f"{file}::{item.originalname}" in SLOW:
            item.add_marker(pytest.mark.slow)


#: The CLI as a shell starts it, for the tests that signal it: SIGINT handled by Python's default
#: (KeyboardInterrupt), whatever this test process's own disposition is. An ignored SIGINT is
#: inherited across exec and Python then installs no handler; a test process may run with it
#: ignored (pytest-xdist's workers and what ran in them before), a user's shell never does.
CLI_FROM_A_SHELL = [
    sys.executable,
    "-c",
    "import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
    "from nlhinf.cli import main; sys.exit(main(sys.argv[1:]))",
]
