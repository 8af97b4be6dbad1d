"""Issue #13, class 5: no input crashes the C++ core.

Batches of hostile calls straight into ``nlhinf._core`` (every function and constructor, every
argument replaced by None, bool, complex, str, objects, huge integers, wrong shapes and dtypes,
NaN/inf, strided and read-only arrays, objects whose __array__/__float__/__index__/__len__ lie)
run in a child process (tests/data/fuzz/hostile_core_calls.py), which checks that each call
returns finite results or raises TypeError/ValueError/ArithmeticError naming an argument. The
test asserts the child ends normally: a segfault, an abort or an OOM kill would end it by a
signal, and the last line of its log names the call that did it.
"""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import nlhinf
from conftest import HANG_GUARD

PYTHONPATH = str(Path(nlhinf.__file__).resolve().parents[1])
CHILD = Path(__file__).parent / "data" / "fuzz" / "hostile_core_calls.py"


def run_child(tmp_path, seed, count):
    log = tmp_path / f"calls-{seed}.log"
    proc = subprocess.run(
        [sys.executable, str(CHILD), str(seed), str(count), str(log)],
        capture_output=True,
        text=True,
        timeout=HANG_GUARD,
        env={**os.environ, "PYTHONPATH": PYTHONPATH},
    )
    if proc.returncode < 0:
        last = log.read_text().splitlines()[-1:] if log.exists() else ["(no log)"]
        pytest.fail(f"the core crashed ({signal.Signals(-proc.returncode).name}) at: {last[0]}")
    assert proc.returncode == 0, f"rule violations:\n{proc.stdout}\n{proc.stderr[-2000:]}"
    return json.loads(proc.stdout.splitlines()[-1])


def test_the_issues_crashers_are_clean_errors(tmp_path):
    """steps=2**63-1 (segfaulted: steps + 1 overflowed), more steps than memory (OOM kill), a
    friction model of other than 2 joints in a 2-joint plant (0 joints segfaulted), a
    zero-row disturbance (read past its buffer), control_every=2**31, dt=1e-320, dt='a',
    non-finite and huge measurements to the real-time step."""
    counts = run_child(tmp_path, "known", 0)
    assert counts["ParameterError"] >= 5 and counts["TypeError"] >= 2 and counts["ControllerFault"] >= 2


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**32 - 1))
def test_random_hostile_batches_never_crash_the_core(tmp_path, seed):
    counts = run_child(tmp_path, seed, 1200)
    # the batch really exercised both sides: calls that worked and calls refused for each reason
    assert counts["ok"] > 100 and counts["TypeError"] > 100 and counts["ParameterError"] > 100
