"""The architecture of the package, read from the source (every import statement, including the ones inside
functions and under ``if TYPE_CHECKING:``).

Layers, bottom to top (a layer imports only its own modules and the layers below it):

1. ``formulations`` (installed as ``handeye_bench.formulations``): the blocks, cones and recoveries;
2. ``solvers`` and ``baselines``: the backends and the non-conic methods; each imports only formulations;
3. the library, the modules of ``handeye_bench/`` itself (``calibrate``, ``estimate``, the method table,
   options, certificates, pose files): everything ``calibrate`` and ``diagnose`` need;
4. ``bench``: the benchmark (tasks, store, executors, report, command line), which may import everything.

Rules checked here, each with cases built to break it:

- no upward import (:func:`violations`);
- no import cycle between modules, within a layer too (:func:`cycles`; a package's ``__init__`` is a module
  like any other, so ``pkg/__init__`` importing ``pkg.a`` while ``pkg.a`` imports ``pkg`` is a cycle);
- no import inside a function except of an optional dependency of :data:`OPTIONAL_IMPORTS`
  (:func:`function_level_imports`), so that every dependency is stated at the top of its module.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from tests.conftest import REPO

ROOT = "handeye_bench"
#: source folder → layer (the folders install as handeye_bench.<folder>; handeye_bench/ is the library).
FOLDERS = ("formulations", "solvers", "baselines", "bench")
LIBRARY = "library"
ALLOWED = {
    "formulations": {"formulations"},
    "solvers": {"solvers", "formulations"},
    "baselines": {"baselines", "formulations"},
    LIBRARY: {"formulations", "solvers", "baselines", LIBRARY},
    "bench": {"formulations", "solvers", "baselines", LIBRARY, "bench"},
}

#: The one list of modules that may be imported inside a function: optional dependencies, whose absence a
#: caller reports instead of failing to import (a backend's solver library: the backend is listed as not
#: installed; an extra of pyproject.toml; CasADi: its methods are unavailable). Top-level names
#: (``cvxpy`` covers ``cvxpy.settings``). Heavy required libraries (pandas, matplotlib, rich) are imported
#: at the top of the modules that use them: the command line imports only the module of the command run.
OPTIONAL_IMPORTS = frozenset({
    # backend solver libraries (solvers/*_solver.py)
    "clarabel", "cvxopt", "cvxpy", "daqp", "ecos", "_ecos", "highspy", "moreau", "osqp", "piqp", "proxsuite",
    "qoco", "scs", "sdpap", "sedumipy", "mosek",
    # baselines: CasADi/Ipopt and OpenCV
    "casadi", "cv2",
    # extras of pyproject.toml: Parquet export, the Dask executor, the KinHEC test set
    "pyarrow", "dask", "distributed", "kinhec",
})

#: TEMPORARY, to be removed by the coordinator after merging issue 20 (which rewrites these kernels): the
#: one known cycle, formulations/fast_residuals ↔ the formulation files. Nothing else may be added here.
KNOWN_CYCLES_ISSUE_20: frozenset = frozenset()
#: The function-level imports of that same cycle (same removal).
KNOWN_FUNCTION_IMPORTS_ISSUE_20: frozenset = frozenset()


# --- reading the source ---------------------------------------------------------------------------------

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
    return parts[1] if len(parts) > 1 and parts[1] in FOLDERS else LIBRARY


def _target(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    if not node.level:
        return node.module or ""
    package = module if is_package else module.rpartition(".")[0]
    base = package.split(".")
    base = base[:len(base) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(tree: ast.AST, module: str, is_package: bool, known: frozenset[str]
             ) -> list[tuple[int, str, bool]]:
    """(line, imported module, inside a function) of every import statement under ``tree``. ``from p
    import name`` imports the module ``p.name`` when that is a module of the project (``known``), else
    ``p``; ``from handeye_bench import solvers`` imports the layer solvers."""
    out: list[tuple[int, str, bool]] = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
            if isinstance(child, ast.Import):
                out.extend((child.lineno, a.name, inner) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                target = _target(child, module, is_package)
                for a in child.names:
                    sub = f"{target}.{a.name}"
                    out.append((child.lineno, sub if sub in known or target == ROOT else target, inner))
            visit(child, inner)

    visit(tree, False)
    return out


class Source:
    """The modules of a tree (name → source text) and their imports."""

    def __init__(self, texts: dict[str, tuple[str, bool]]):
        self.texts = texts  # module → (source, is_package)
        known = frozenset(texts)
        self.imports = {m: _imports(ast.parse(src), m, pkg, known) for m, (src, pkg) in texts.items()}

    @classmethod
    def of_repository(cls) -> Source:
        files = sorted(p for d in (ROOT, *FOLDERS) for p in (REPO / d).rglob("*.py"))
        return cls({module_of(p): (p.read_text(), p.name == "__init__.py") for p in files})

    def graph(self) -> dict[str, set[str]]:
        """module → the project modules it imports (anywhere in it). Importing ``p.q.r`` runs the packages
        ``p`` and ``p.q`` first, so they are imported too, unless they enclose the importer (Python has
        them already, being initialised, when one of their modules runs); a package named in the import
        itself (``from . import name``) is always an edge: its ``__init__`` must have run far enough."""
        out = {}
        for m, imps in self.imports.items():
            own = {".".join(m.split(".")[:i]) for i in range(1, m.count(".") + 1)}
            edges = set()
            for _, t, _ in imps:
                parts = t.split(".")
                edges |= {t} | ({".".join(parts[:i]) for i in range(1, len(parts))} - own)
            out[m] = {t for t in edges if t in self.texts and t != m}
        return out


def layer_violations(module: str, imports: list[tuple[int, str, bool]]) -> list[str]:
    """The imports of ``module`` (as :func:`_imports` lists them) that run against the layers."""
    own = layer_of(module)
    return [f"{module}:{line} imports {target} ({own} may not import {layer_of(target)})"
            for line, target, _ in imports if layer_of(target) is not None and layer_of(target) not in ALLOWED[own]]


def violations(source: str, module: str, is_package: bool = False) -> list[str]:
    """Imports of ``source`` (the text of ``module``) that run against the layers."""
    return layer_violations(module, _imports(ast.parse(source), module, is_package, frozenset()))


def not_optional(imports: list[tuple[int, str, bool]]) -> list[tuple[int, str]]:
    """(line, module) of the imports inside functions that :data:`OPTIONAL_IMPORTS` does not allow."""
    return [(line, target) for line, target, inner in imports
            if inner and target.split(".")[0] not in OPTIONAL_IMPORTS]


def function_level_imports(source: str, module: str, is_package: bool = False,
                           known: frozenset[str] = frozenset()) -> list[tuple[int, str]]:
    """(line, module) of the imports inside functions of ``source`` that :data:`OPTIONAL_IMPORTS` does not
    allow."""
    return not_optional(_imports(ast.parse(source), module, is_package, known))


def cycles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """The import cycles of ``graph``: its strongly connected components of more than one module, and the
    modules that import themselves (Tarjan's algorithm, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[frozenset[str]] = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in graph:
                    continue
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = set()
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.add(w)
                    if w == v:
                        break
                if len(comp) > 1 or v in graph[v]:
                    found.append(frozenset(comp))
    return found


# --- the rules on the repository ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def repo() -> Source:
    return Source.of_repository()


def test_every_layer_is_found(repo):
    assert {layer_of(m) for m in repo.texts} == {*FOLDERS, LIBRARY}


def test_dependencies_point_one_way(repo):
    # the imports parsed once by the fixture (``violations`` parses a text; its tests are below)
    found = [v for m, imps in repo.imports.items() for v in layer_violations(m, imps)]
    assert found == []


def test_the_library_never_imports_the_benchmark(repo):
    lib = [m for m in repo.texts if layer_of(m) == LIBRARY]
    assert "handeye_bench.calibration" in lib and "handeye_bench.methods" in lib
    graph = repo.graph()
    assert [(m, t) for m in lib for t in graph[m] if layer_of(t) == "bench"] == []


def test_no_import_cycle(repo):
    assert [sorted(c) for c in cycles(repo.graph()) if c not in KNOWN_CYCLES_ISSUE_20] == []


def test_no_function_level_import_but_optional_dependencies(repo):
    found = [f"{m}:{line} imports {t} inside a function"
             for m, imps in repo.imports.items() for line, t in not_optional(imps)
             if (m, t) not in KNOWN_FUNCTION_IMPORTS_ISSUE_20]
    assert found == []


# --- the rules on source built to break them ------------------------------------------------------------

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
    ("handeye_bench.baselines.hd", "from handeye_bench.methods import estimate\n", "handeye_bench.methods"),
    ("handeye_bench.solvers.verify", "from handeye_bench import calibration\n", "handeye_bench.calibration"),
    # the library never imports the benchmark, not even inside a function or under TYPE_CHECKING
    ("handeye_bench.methods", "from handeye_bench.bench.store import Store\n", "handeye_bench.bench.store"),
    ("handeye_bench.calibration", "def f():\n    from .bench import tasks\n", "handeye_bench.bench"),
    ("handeye_bench.options", "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                              "    from handeye_bench.bench.tasks import Task\n", "handeye_bench.bench.tasks"),
])
def test_an_upward_import_is_reported(module, source, target):
    found = violations(source, module)
    assert len(found) == 1 and f"imports {target} " in found[0]


@pytest.mark.parametrize(("module", "source"), [
    ("handeye_bench.formulations.cone", "from . import blocks\nfrom .geometry import hamilton\nimport numpy\n"),
    ("handeye_bench.solvers.ecos_solver", "from ..formulations.cone import ConeData\nfrom . import base\n"),
    ("handeye_bench.baselines.hd", "from handeye_bench.formulations import motions\n"),
    ("handeye_bench.bench.tasks", "from handeye_bench import solvers\nfrom ..baselines import hd\n"),
    ("handeye_bench.bench.tasks", "from handeye_bench.methods import estimate\n"),
    ("handeye_bench.methods", "from handeye_bench import solvers, baselines\nfrom .options import parse\n"),
])
def test_a_downward_import_is_not_reported(module, source):
    assert violations(source, module) == []


def _tree(**modules: str) -> Source:
    return Source({name.replace("__", "."): (src, False) for name, src in modules.items()})


def test_a_crafted_cycle_is_reported():
    # a → b → c → a (c's import hidden in a function), beside d → a, which is no cycle
    src = _tree(handeye_bench__a="from handeye_bench import b\n",
                handeye_bench__b="from handeye_bench.c import f\n",
                handeye_bench__c="def f():\n    from handeye_bench.a import g\n",
                handeye_bench__d="import handeye_bench.a\n")
    assert cycles(src.graph()) == [frozenset({"handeye_bench.a", "handeye_bench.b", "handeye_bench.c"})]


def test_a_cycle_through_a_package_init_is_reported():
    # pkg/__init__ imports pkg.x; pkg.x imports a name of pkg (the formulations cycle's shape)
    src = Source({"handeye_bench.pkg": ("from .x import X\n", True),
                  "handeye_bench.pkg.x": ("from . import registry\n", False)})
    assert cycles(src.graph()) == [frozenset({"handeye_bench.pkg", "handeye_bench.pkg.x"})]


def test_a_cycle_through_the_package_of_an_imported_module_is_reported():
    # importing handeye_bench.q.data runs the package handeye_bench.q, which imports handeye_bench.a
    src = Source({"handeye_bench.a": ("from handeye_bench.q.data import rows\n", False),
                  "handeye_bench.q": ("from handeye_bench.a import seed_of\n", True),
                  "handeye_bench.q.data": ("import numpy\n", False)})
    assert cycles(src.graph()) == [frozenset({"handeye_bench.a", "handeye_bench.q"})]


def test_a_module_importing_its_own_package_sibling_is_no_cycle():
    src = Source({"handeye_bench.q": ("from . import data\n", True),
                  "handeye_bench.q.data": ("from handeye_bench.q.rows import f\n", False),
                  "handeye_bench.q.rows": ("import numpy\n", False)})
    assert cycles(src.graph()) == []


def test_a_cycle_only_for_type_checking_is_reported():
    src = _tree(handeye_bench__a="from handeye_bench.b import B\n",
                handeye_bench__b="from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                                 "    from handeye_bench.a import A\n")
    assert cycles(src.graph()) == [frozenset({"handeye_bench.a", "handeye_bench.b"})]


def test_a_chain_is_no_cycle():
    src = _tree(handeye_bench__a="from handeye_bench import b\n", handeye_bench__b="import handeye_bench.c\n",
                handeye_bench__c="import numpy\n")
    assert cycles(src.graph()) == []


def test_a_function_level_import_is_reported_unless_optional():
    src = ("import numpy\n"
           "def f():\n    import json\n    from handeye_bench import solvers\n    import cvxpy.settings\n"
           "class C:\n    def g(self):\n        import pandas\n        from casadi import SX\n")
    assert function_level_imports(src, "handeye_bench.bench.x") == [
        (3, "json"), (4, "handeye_bench.solvers"), (8, "pandas")]
    assert function_level_imports("import json\nfrom handeye_bench import solvers\n", "handeye_bench.x") == []


def test_the_known_cycle_list_is_only_the_formulations_one():
    # the temporary entry names modules of formulations only, so it cannot excuse any other cycle
    assert all(layer_of(m) == "formulations" for c in KNOWN_CYCLES_ISSUE_20 for m in c)
    assert all(layer_of(a) == layer_of(b) == "formulations" for a, b in KNOWN_FUNCTION_IMPORTS_ISSUE_20)
