"""The house's layers point one way: optics_twin (the twin) <- rl (agents, aligners) <- viz and benchmarks.

Every import in every module, at the top or inside a function, is read from the source (the ast), so a
lazy import that reaches up is caught as well as a top-level one. The core finds its viewer through an
entry point (``optics_twin.recorders``), never by name.
"""

import ast

import pytest

from tests.conftest import REPO

ABOVE = {"optics_twin": ("rl", "viz", "benchmarks"), "rl": ("viz", "benchmarks"), "viz": ("benchmarks",)}


def imported_modules(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module, node.lineno


@pytest.mark.parametrize("package", sorted(ABOVE))
def test_imports_only_point_down(package):
    wrong = []
    for path in sorted((REPO / package).rglob("*.py")):
        for module, line in imported_modules(path):
            if module.split(".")[0] in ABOVE[package]:
                wrong.append(f"{path.relative_to(REPO)}:{line} imports {module}")
    assert not wrong, "\n".join(wrong)
