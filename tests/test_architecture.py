"""The one-way dependencies of the package, read from the source (every import statement, including the
ones inside functions): formulations imports no other layer; solvers and baselines import only
formulations; bench and the package root (handeye_bench/) may import everything."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from .conftest import REPO

ROOT = "handeye_bench"
#: source folder → layer (the folders install as handeye_bench.<folder>; handeye_bench/ is the root).
LAYERS = ("formulations", "solvers", "baselines", "bench")
ALLOWED = {
    "formulations": {"formulations"},
    "solvers": {"solvers", "formulations"},
    "baselines": {"baselines", "formulations"},
    "bench": {*LAYERS, "root"},
    "root": {*LAYERS, "root"},
}


def module_of(path: Path) -> str:
    """handeye_bench.<folder>.<...> of a source file of the repository."""
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts if parts[0] == ROOT else [ROOT, *parts])


def layer_of(module: str) -> str | None:
    """Layer of a module name of the project; None for third-party and standard-library modules."""
    parts = module.split(".")
    if parts[0] != ROOT:
        return None
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else "root"


def imported(source: str, module: str, is_package: bool) -> list[tuple[int, str]]:
    """(line, module) of every project module ``source`` imports (relative imports resolved)."""
    package = module if is_package else module.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            # `from handeye_bench import solvers` imports the layer solvers, not only the root
            out += [(node.lineno, f"{target}.{a.name}" if target == ROOT else target) for a in node.names]
    return [(line, m) for line, m in out if layer_of(m) is not None]


def violations(source: str, module: str, is_package: bool = False) -> list[str]:
    """Imports of ``source`` (the text of ``module``) that run against the one-way dependencies."""
    own = layer_of(module)
    return [f"{module}:{line} imports {target} ({own} may not import {layer_of(target)})"
            for line, target in imported(source, module, is_package) if layer_of(target) not in ALLOWED[own]]


def source_files() -> list[Path]:
    return sorted(p for d in (ROOT, *LAYERS) for p in (REPO / d).rglob("*.py"))


def test_dependencies_point_one_way():
    files = source_files()
    layers = {layer_of(module_of(p)) for p in files}
    assert layers == {*LAYERS, "root"}, "every layer's source must be found"
    found = [v for p in files for v in violations(p.read_text(), module_of(p), p.name == "__init__.py")]
    assert found == []


@pytest.mark.parametrize(("module", "source", "target"), [
    ("handeye_bench.formulations.cone", "from handeye_bench.solvers import solve\n", "handeye_bench.solvers"),
    ("handeye_bench.formulations.cone", "def f():\n    import handeye_bench.bench.tasks\n",
     "handeye_bench.bench.tasks"),
    ("handeye_bench.formulations.cone", "from ..baselines import closed_form\n", "handeye_bench.baselines"),
    ("handeye_bench.formulations.cone", "from .. import __version__\n", "handeye_bench.__version__"),
    ("handeye_bench.solvers.ecos_solver", "from handeye_bench import baselines\n", "handeye_bench.baselines"),
    ("handeye_bench.solvers.ecos_solver", "from ..bench.config import Config\n", "handeye_bench.bench.config"),
    ("handeye_bench.baselines.hd", "from handeye_bench.solvers.base import Settings\n",
     "handeye_bench.solvers.base"),
    ("handeye_bench.baselines.hd", "from handeye_bench.bench import tasks\n", "handeye_bench.bench"),
])
def test_a_forbidden_import_is_reported(module, source, target):
    found = violations(source, module)
    assert len(found) == 1 and f"imports {target} " in found[0]


@pytest.mark.parametrize(("module", "source"), [
    ("handeye_bench.formulations.cone", "from . import blocks\nfrom .geometry import hamilton\nimport numpy\n"),
    ("handeye_bench.solvers.ecos_solver", "from ..formulations.cone import ConeData\nfrom . import base\n"),
    ("handeye_bench.baselines.hd", "from handeye_bench.formulations import motions\n"),
    ("handeye_bench.bench.tasks", "from handeye_bench import solvers\nfrom ..baselines import hd\n"),
    ("handeye_bench", "from handeye_bench.bench.methods import estimate\n"),
])
def test_an_allowed_import_is_not_reported(module, source):
    assert violations(source, module, is_package=module == ROOT) == []
