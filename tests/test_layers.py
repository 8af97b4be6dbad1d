"""The package's import structure (issue #18): no module imports from a layer above its own, no
import circles between modules, no private ``_name`` imported from another module.

Read with ``ast`` from the sources under python/nlhinf, without importing them. Imports under
``if TYPE_CHECKING:`` do not run and are not counted; imports inside functions are (they run).
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "python" / "nlhinf"

#: The layers, lowest first: a module may import from its own layer and the ones below.
#: Within a layer, modules may import each other but not in a circle.
LAYERS = (
    # the C++ modules, errors, value rules, file writing, progress lines
    (
        "nlhinf._core",
        "nlhinf._urdf",
        "nlhinf._version",
        "nlhinf.errors",
        "nlhinf._validate",
        "nlhinf._files",
        "nlhinf.progress",
    ),
    ("nlhinf.models",),  # arms, friction, plants and their variations
    ("nlhinf.design",),  # linearization, Riccati, the H∞ synthesis
    ("nlhinf.control",),  # the controllers' faces and their registry
    ("nlhinf.sim",),  # simulation and its result
    ("nlhinf.analysis", "nlhinf.interop"),  # the analysis kernel, the L2 check, python-control
    # the scenario files: read by the tuner's specs, the campaigns and the studies, so below them
    # all (they sit in study/, and import nothing above the controllers and the simulator)
    ("nlhinf.study.scenario", "nlhinf.study.urdf_scenario", "nlhinf.study.tables", "nlhinf.study.move_table"),
    ("nlhinf.tuning",),  # design to a spec
    # the studies and the tools that write study files (identify writes scenarios and campaigns)
    ("nlhinf.study", "nlhinf.identify"),
    ("nlhinf.commands",),  # the CLI's commands
    ("nlhinf.cli", "nlhinf"),  # the CLI and the package's face
)

#: Known violations (none left: the campaign's went with its move under study/, issue #18).
#: The test fails when one of them no longer occurs, so the list can only shrink.
KNOWN: set[tuple[str, str, str]] = set()


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    found = {module_name(p): p for p in PACKAGE.rglob("*.py")}
    for ext in ("_core", "_urdf"):  # compiled: no source, imported by name
        found.setdefault(f"nlhinf.{ext}", PACKAGE / ext)
    return found


def _type_checking_only(node: ast.AST) -> bool:
    test = getattr(node, "test", None)
    return isinstance(node, ast.If) and (
        (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING")
        or (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")
    )


def _walk(node: ast.AST):
    """Every node under node, except the bodies of ``if TYPE_CHECKING:``."""
    for child in ast.iter_child_nodes(node):
        if _type_checking_only(child):
            for sub in child.orelse:  # type: ignore[attr-defined]
                yield sub
                yield from _walk(sub)
            continue
        yield child
        yield from _walk(child)


def imports(name: str, path: Path, known: dict[str, Path]) -> list[tuple[str, str | None]]:
    """(module imported, name imported from it or None) for every import of nlhinf code in a module."""
    if not path.suffix:
        return []
    is_package = path.name == "__init__.py"
    package = name if is_package else name.rpartition(".")[0]
    out: list[tuple[str, str | None]] = []
    for node in _walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [(a.name, None) for a in node.names if a.name.split(".")[0] == "nlhinf"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "nlhinf":
                continue
            for a in node.names:
                sub = f"{target}.{a.name}"
                out.append((sub, None) if sub in known else (target, a.name))
    return out


def layer_of(module: str) -> int:
    best, depth = -1, -1
    for i, prefixes in enumerate(LAYERS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and p.count(".") > depth:
                best, depth = i, p.count(".")
    assert best >= 0, f"{module}: in no layer of LAYERS; add it"
    return best


def graph():
    known = modules()
    return known, {m: imports(m, p, known) for m, p in known.items()}


def violations() -> set[tuple[str, str, str]]:
    known, edges = graph()
    found = set()
    for m, targets in edges.items():
        for target, name in targets:
            if layer_of(target) > layer_of(m):
                found.add(("upward", m, target))
            if name is not None and name.startswith("_") and not name.startswith("__") and target != m:
                found.add(("private", m, f"{target}.{name}"))
    return found


def circles() -> list[list[str]]:
    """The strongly connected components (more than one module) of the import graph between
    modules; a package's ``__init__`` (which re-exports its modules) is left out."""
    known, edges = graph()
    packages = {m for m, p in known.items() if p.name == "__init__.py"}
    adj = {m: sorted({t for t, _ in ts if t in known and t not in packages and t != m}) for m, ts in edges.items()}
    adj = {m: ts for m, ts in adj.items() if m not in packages}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's algorithm
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in adj.get(v, []):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(adj):
        if v not in index:
            visit(v)
    return out


#: Known circles, as KNOWN (none left: the design facade and the campaign were broken up).
KNOWN_CIRCLES: list[list[str]] = []


def test_no_module_imports_from_a_layer_above_or_a_private_name():
    found = violations()
    assert sorted(found - KNOWN) == []
    assert sorted(KNOWN - found) == [], "fixed: remove these from KNOWN"


def test_no_import_circles():
    found = circles()
    assert [c for c in found if c not in KNOWN_CIRCLES] == []
    assert [c for c in KNOWN_CIRCLES if c not in found] == [], "fixed: remove these from KNOWN_CIRCLES"


# ------------------------------------------------------------------------- the checker itself


@pytest.fixture
def fake_package(tmp_path, monkeypatch):
    root = tmp_path / "nlhinf"
    for rel, text in {
        "__init__.py": "",
        "errors.py": "def _short(x): return x\n",
        "models/__init__.py": "",
        "models/plant.py": "from ..sim.result import R\nfrom ..errors import _short\n",
        "sim/__init__.py": "",
        "sim/result.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from ..study.x import Y\nR = 1\n",
        "study/__init__.py": "",
        "study/a.py": "from . import b\n",
        "study/b.py": "def f():\n    from .a import g\n",
    }.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", root)
    return root


def test_the_checker_finds_an_upward_import_a_private_name_and_a_circle(fake_package):
    found = violations()
    assert ("upward", "nlhinf.models.plant", "nlhinf.sim.result") in found
    assert ("private", "nlhinf.models.plant", "nlhinf.errors._short") in found
    assert not any(m == "nlhinf.sim.result" for _, m, _ in found)  # TYPE_CHECKING imports do not run
    assert circles() == [["nlhinf.study.a", "nlhinf.study.b"]]
