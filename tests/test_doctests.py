"""The examples in the package's docstrings run, and show what they say (issue #18): every
``>>>`` line of every module of the installed nlhinf, as doctest runs it (``# doctest: +SKIP``
marks the few that take more than a second or need an optional extra)."""

from __future__ import annotations

import doctest
import importlib
import os
import pkgutil

import pytest

import nlhinf


def modules_with_examples() -> list[str]:
    names = []
    for info in pkgutil.walk_packages(nlhinf.__path__, prefix="nlhinf."):
        if info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        if any(t.examples for t in doctest.DocTestFinder().find(module)):
            names.append(info.name)
    return names


MODULES = modules_with_examples()


def test_there_are_examples_to_run():
    assert len(MODULES) >= 5, MODULES  # the finder really sees the docstrings


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    if name == "nlhinf.models.urdf" and not os.environ.get("NLHINF_REQUIRE_URDF"):
        pytest.importorskip("nlhinf._urdf", reason="the URDF example needs the optional URDF part")
    module = importlib.import_module(name)
    flags = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
    result = doctest.testmod(module, optionflags=flags, verbose=False, report=True)
    assert result.failed == 0, f"{name}: {result.failed} of {result.attempted} examples failed (see the output above)"
