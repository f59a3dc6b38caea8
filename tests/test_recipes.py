"""The README's recipes, followed literally: the code blocks of its Extending section marked ``file=PATH``
are written to a temporary copy of the repository, the blocks marked ``edit=PATH`` are applied as the edits
they show (``from . import (..., name)`` adds ``name`` to the import list, ``LIST = [..., item]`` appends
``item`` to the list), and the new backend and formulation then run through ``calibrate``, the active set, a
benchmark matrix and the report of the copy — with no other change anywhere. So the recipes cannot rot."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import REPO

pytestmark = [pytest.mark.slow, pytest.mark.timeout(900)]

#: The fenced blocks of the README marked ``file=`` or ``edit=``: (kind, path, code).
BLOCK = re.compile(r"^```python (file|edit)=(\S+)\n(.*?)^```\n", re.M | re.S)
FOLDERS = ("formulations", "solvers", "baselines", "bench")


def recipes(readme: str) -> list[tuple[str, str, str]]:
    return [(m.group(1), m.group(2), m.group(3)) for m in BLOCK.finditer(readme)]


def apply_edit(source: str, edit: str) -> str:
    """``source`` with the edits ``edit`` shows (module docstring); raises when a line cannot be applied."""
    for line in (ln.strip() for ln in edit.splitlines() if ln.strip()):
        if m := re.fullmatch(r"from \. import \(?\.\.\., (\w+)\)?", line):
            name = m.group(1)
            block = re.search(r"^from \. import \(\n(.*?)^\)", source, re.M | re.S)
            if block:  # a parenthesised list, one name a line
                source = source[:block.end(1)] + f"    {name},\n" + source[block.end(1):]
            else:
                single = re.search(r"^from \. import ([\w, ]+)$", source, re.M)
                assert single, f"no 'from . import' line for {line!r}"
                source = source[:single.end(1)] + f", {name}" + source[single.end(1):]
        elif m := re.fullmatch(r"(\w+)(: [^=]+)? = \[\.\.\., ([\w.]+)\]", line):
            head = re.search(rf"^{m.group(1)}(: [^=]+)? = \[\n(.*?)^\]", source, re.M | re.S)
            assert head, f"no list {m.group(1)} for {line!r}"
            source = source[:head.end(2)] + f"    {m.group(3)},\n" + source[head.end(2):]
        else:
            raise AssertionError(f"the test does not know the edit {line!r}")
    return source


def test_the_edit_interpreter_applies_the_edits_and_refuses_others():
    src = "from . import (\n    a,\n    b,\n)\nfrom . import x, y\nL: list[int] = [\n    a.B,\n]\n"
    out = apply_edit(src, "from . import (..., c)\nL: list[int] = [..., c.B]\n")
    assert "    b,\n    c,\n)" in out and "    a.B,\n    c.B,\n]" in out
    assert "from . import x, y, z" in apply_edit("from . import x, y\n", "from . import ..., z")
    with pytest.raises(AssertionError, match="does not know"):
        apply_edit(src, "import os")


@pytest.fixture(scope="module")
def tree(tmp_path_factory) -> Path:
    """A copy of the repository with the README's recipes applied, importable as ``handeye_bench``."""
    root = tmp_path_factory.mktemp("recipes")
    tracked = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True, check=True).stdout
    for rel in tracked.split("\n"):
        if rel and (REPO / rel).is_file() and not rel.startswith("reports/"):
            (root / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / rel, root / rel)
    blocks = recipes((REPO / "README.md").read_text(encoding="utf-8"))
    kinds = sorted((k, p) for k, p, _ in blocks)
    assert kinds == [("edit", "formulations/__init__.py"), ("edit", "solvers/__init__.py"),
                     ("file", "formulations/wdq.py"), ("file", "solvers/kkt_solver.py")]
    for kind, rel, code in blocks:
        path = root / rel
        if kind == "file":
            assert not path.exists(), f"the recipe's {rel} exists already"
            path.write_text(code, encoding="utf-8")
        else:
            path.write_text(apply_edit(path.read_text(encoding="utf-8"), code), encoding="utf-8")
    # the package as installed: handeye_bench/ holds the library and the four folders
    pkg = root / "site" / "handeye_bench"
    shutil.copytree(root / "handeye_bench", pkg)
    for d in FOLDERS:
        shutil.copytree(root / d, pkg / d)
    return root


def cli(tree: Path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(tree / "site")}
    return subprocess.run([sys.executable, "-m", "handeye_bench.bench.cli", *args], cwd=tree / "site",
                          capture_output=True, text=True, env=env, timeout=600)


def calibrate(tree: Path, *args: str) -> dict:
    r = cli(tree, "calibrate", "--demo", "--json", *args)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_the_copy_runs_the_copy(tree):
    r = subprocess.run([sys.executable, "-c", "import handeye_bench.solvers as s; print(s.__file__)"],
                       cwd=tree / "site", env={**os.environ, "PYTHONPATH": str(tree / "site")},
                       capture_output=True, text=True, check=True)
    assert r.stdout.strip().startswith(str(tree / "site"))


def test_the_new_backend_passes_the_shared_backend_battery(tree):
    """The recipe's backend is a registered declaration like any other: the battery
    (tests/solvers/test_backends.py) runs it against what its declaration says, unchanged."""
    site = tree / "site"
    if not (site / "tests").exists():
        shutil.copytree(tree / "tests", site / "tests")
    argv = ["tests/solvers/test_backends.py", "-q", "-p", "no:cacheprovider", "-m", "not slow", "-k", "kkt-numpy"]
    r = subprocess.run([sys.executable, "-m", "pytest", *argv], cwd=site, capture_output=True, text=True,
                       env={**os.environ, "PYTHONPATH": str(site)}, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    counts = re.search(r"(\d+) passed", r.stdout)
    assert counts and int(counts.group(1)) >= 6 and "failed" not in r.stdout, r.stdout[-2000:]


def test_the_new_backend_and_formulation_calibrate(tree):
    listed = cli(tree, "solvers", "--json")
    assert listed.returncode == 0 and "kkt-numpy" in listed.stdout
    mine = calibrate(tree, "--method", "l2-dq", "--solver", "kkt-numpy")
    ref = calibrate(tree, "--method", "l2-dq", "--solver", "clarabel")
    assert mine["status"] == "optimal" and mine["solver"] == "kkt-numpy"
    assert max(abs(a - b) for ra, rb in zip(mine["X"], ref["X"], strict=True)
               for a, b in zip(ra, rb, strict=True)) < 1e-6
    weighted = calibrate(tree, "--method", "linf-wdq", "--option", "weight=2")
    plain = calibrate(tree, "--method", "linf-wdq")
    assert weighted["status"] == plain["status"] == "optimal" and weighted["X"] != plain["X"]
    active = calibrate(tree, "--method", "linf-wdq", "--strategy", "active-set")
    assert active["status"] in ("optimal", "inaccurate") and active["lower_bound"] <= active["upper_bound"]
    bad = cli(tree, "calibrate", "--demo", "--method", "linf-wdq", "--option", "weight=-1")
    assert bad.returncode == 2 and "weight" in bad.stderr and "Traceback" not in bad.stderr


CONFIG = """
[run]
seed = 5
[[scenario]]
name = "s"
sigma = [0.01]
trials = 2
[[study]]
name = "backend"
scenarios = ["s"]
methods = ["l2-dq"]
solvers = ["kkt-numpy", "clarabel"]
[[study]]
name = "formulation"
scenarios = ["s"]
methods = ["linf-wdq", "l2-wdq"]
formulation = { weight = 2.0 }
"""


def test_the_new_backend_and_formulation_run_in_the_matrix_and_the_report(tree):
    (tree / "recipes.toml").write_text(CONFIG)
    store, out = tree / "recipes.sqlite", tree / "report"
    r = cli(tree, "run", str(tree / "recipes.toml"), "--store", str(store), "--no-progress")
    assert r.returncode == 0, r.stderr
    r = cli(tree, "export", str(store), "--csv", str(tree / "tasks.csv"))
    assert r.returncode == 0, r.stderr
    rows = (tree / "tasks.csv").read_text()
    assert rows.count(",kkt-numpy,") == 2 and rows.count("linf-wdq") >= 2 and rows.count("l2-wdq") >= 2
    r = cli(tree, "report", str(store), "--out", str(out))
    assert r.returncode == 0, r.stderr
    report = (out / "report.md").read_text()
    assert "kkt-numpy" in report and "linf-wdq" in report
