"""No function in python/nlhinf longer than MAX_LINES (issue #18: studies as small stage functions).

A function's length is counted from its ``def`` line to its last line, docstring and nested
functions included (decorators not). Read with ``ast`` from the sources, without importing them.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "python" / "nlhinf"

#: Longest function allowed [lines].
MAX_LINES = 80

#: Known longer functions (none left). The test fails when one of them is no longer too long (or
#: no longer exists), so the list can only shrink.
KNOWN: set[str] = set()


def function_lengths(source: str, module: str) -> dict[str, int]:
    """{qualified name: lines from ``def`` to the last line} of every function and method in source."""
    out: dict[str, int] = {}

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = f"{prefix}.{child.name}"
                out[name] = (child.end_lineno or child.lineno) - child.lineno + 1
                visit(child, name)
            elif isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}.{child.name}")
            else:  # an if/try/with block: its functions belong to the enclosing scope
                visit(child, prefix)

    visit(ast.parse(source), module)
    return out


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def too_long(package: Path = PACKAGE) -> dict[str, int]:
    found = {}
    for path in sorted(package.rglob("*.py")):
        for name, lines in function_lengths(path.read_text(encoding="utf-8"), module_name(path)).items():
            if lines > MAX_LINES:
                found[name] = lines
    return found


def test_no_function_is_longer_than_max_lines():
    found = too_long()
    assert {n: k for n, k in found.items() if n not in KNOWN} == {}
    assert sorted(KNOWN - set(found)) == [], "fixed: remove these from KNOWN"


# ------------------------------------------------------------------------- the counter itself


def test_the_counter_counts_def_to_last_line_with_docstring_methods_and_nested_functions():
    body = "\n".join(f"    x{i} = {i}" for i in range(78))
    source = (
        "import functools\n"
        "\n"
        "@functools.cache\n"  # a decorator is not counted
        f'def long():\n    """Doc."""\n{body}\n'  # 1 + 1 + 78 = 80 lines
        "class A:\n"
        "    def method(self):\n"
        f"        def inner():\n            return 1\n{body.replace('    ', '        ')}\n"  # 1 + 2 + 78 = 81
        "if True:\n"
        "    def guarded():\n        pass\n"
    )
    lengths = function_lengths(source, "m")
    assert lengths == {"m.long": 80, "m.A.method": 81, "m.A.method.inner": 2, "m.guarded": 2}
    assert {n for n, k in lengths.items() if k > MAX_LINES} == {"m.A.method"}


def test_the_shared_parameter_descriptions_leave_complete_docstrings():
    """simulate and simulate_batch describe their shared loop parameters once (LOOP_PARAMETERS):
    every parameter of their signatures is still described in their docstrings, in order, and no
    placeholder is left."""
    import importlib
    import inspect
    import re

    import nlhinf

    module = importlib.import_module("nlhinf.sim.simulate")

    for function in (nlhinf.simulate, nlhinf.simulate_batch):
        doc = inspect.getdoc(function) or ""
        assert not re.search(r"^\s*\{\w+\}\s*$", doc, flags=re.MULTILINE), function.__name__
        section = doc.split("Parameters\n----------\n")[1].split("\n\n")[0]
        described = [
            name.strip()
            for line in section.splitlines()
            if not line.startswith(" ")
            for name in line.split(":")[0].split(",")
        ]
        assert described == list(inspect.signature(function).parameters), function.__name__
        for entry in module.LOOP_PARAMETERS.values():
            assert entry in doc, function.__name__
