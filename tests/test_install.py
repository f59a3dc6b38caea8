"""A user's first hour, for real (slow: a fresh venv and a non-editable ``pip install .``; CI runs these with
``python -m pytest -m slow``).

- fresh clone: a copy of the repository's files in a temporary folder with nothing beside it, installed with
  ``pip install .`` into a fresh venv, ``handeye-bench reproduce --quick`` from another folder: the report
  has the real-data rows (the recordings ship inside the package), no claim reads "no data", and the
  ``.sqlite`` file copied alone renders the same report;
- installed package: site-packages gains only ``handeye_bench`` (and its dist-info; plus the console
  script), the old top-level names are not importable, and the shipped recordings are inside, byte-identical.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import DATASETS, REPO

pytestmark = pytest.mark.slow
SKIP_DIRS = {".venv", ".git", ".tox", "__pycache__", ".pytest_cache", ".ruff_cache", ".hypothesis", "build",
             "dist", ".benchmarks", "handeye-report"}


def _repo_files() -> list[Path]:
    """The repository's files: git's list (tracked + untracked, not ignored) when git works, else the tree
    without virtualenvs and caches."""
    try:
        r = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=REPO,
                           capture_output=True, check=True, timeout=30)
        files = [Path(f) for f in r.stdout.decode().split("\0") if f]
        return [f for f in files if (REPO / f).is_file()]
    except (OSError, subprocess.SubprocessError):
        return [p.relative_to(REPO) for p in REPO.rglob("*") if p.is_file()
                and not SKIP_DIRS & set(p.relative_to(REPO).parts) and not p.name.endswith((".pyc", ".egg-info"))]


def _run(cmd: list[str], cwd: Path, env: dict, timeout: float = 600) -> subprocess.CompletedProcess:
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"{cmd} failed ({r.returncode}):\n{r.stdout[-2000:]}\n{r.stderr[-4000:]}"
    return r


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(venv bin folder, clone, site-packages, env) of a fresh non-editable install of a fresh copy."""
    root = tmp_path_factory.mktemp("fresh")
    clone = root / "isolated" / "handeye-bench"  # nothing beside it: no ../shared, no ../main
    for rel in _repo_files():
        dst = clone / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / rel, dst)
    assert sorted(p.name for p in clone.parent.iterdir()) == ["handeye-bench"]
    venv = root / "venv"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "HANDEYE_DATASETS")}
    env.update(CI="1", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    _run([sys.executable, "-m", "venv", str(venv)], root, env)
    bindir = venv / "bin"
    env["PATH"] = f"{bindir}{os.pathsep}{env.get('PATH', '')}"
    _run([str(bindir / "python"), "-m", "pip", "install", "-q", "."], clone, env, timeout=900)
    site = Path(_run([str(bindir / "python"), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                     root, env).stdout.strip())
    return bindir, clone, site, env


def test_fresh_clone_reproduce_quick_has_the_real_data(installed, tmp_path):
    bindir, clone, _, env = installed
    # in the clone, as the README's command does (its ./handeye_bench source folder must not shadow the
    # installed package, in this process or in the workers)
    r = _run([str(bindir / "handeye-bench"), "reproduce", "--quick", "--no-progress"], clone, env)
    out = clone / "handeye-report"
    work = tmp_path / "elsewhere"  # and from any other folder below
    work.mkdir()
    report = (out / "report.md").read_text()
    assert "**no data**" not in report, r.stderr  # no claim without data (the rules name the word)
    # the report renders whole: figures, the ledger, one page per test set at its quick sizing and the
    # recommendations, linked from the report (CI runs no `reproduce --quick` of its own: this is it)
    assert list(out.glob("*.png")) and "## Claims ledger" in report
    assert (out / "testsets.md").stat().st_size and (out / "testset-small.md").stat().st_size
    assert "### Test sets of the backend benchmark" in report
    assert "skipped scenario" not in r.stderr and "dataset file absent" not in report
    real = report[report.index("## 4. Real data"):report.index("## 5.")]
    for name in ("moveit", "camodocal"):
        assert sum(ln.startswith(f"| {name} |") for ln in real.splitlines()) >= 3, real
    ledger = report[report.index("## Claims ledger"):report.index("## 1.")]
    for claim in ("C5", "C7"):
        row = next(ln for ln in ledger.splitlines() if ln.startswith(f"| {claim} |"))
        assert "**no data**" not in row, row
    # no lost results: the .sqlite files alone (the matrix store and the test-set store beside it; no -wal,
    # no -shm) render the same report
    (tmp_path / "copy").mkdir()
    for name in ("quick.sqlite", "testsets-quick.sqlite"):
        shutil.copyfile(out / name, tmp_path / "copy" / name)
    _run([str(bindir / "handeye-bench"), "report", str(tmp_path / "copy" / "quick.sqlite"), "--out",
          str(tmp_path / "again")], work, env)
    assert (tmp_path / "again" / "report.md").read_text() == report
    # a plain `pip install .` has no pyarrow (extra [parquet]): no Parquet export, and the run says so
    assert not (out / "quick.parquet").exists() and "no Parquet export" in r.stderr
    # the README's worked example works from any folder
    r = _run([str(bindir / "handeye-bench"), "calibrate", "@datasets/moveit/pose_samples.json", "--setup",
              "eye-to-hand", "--method", "linf-dq"], work, env)
    assert "optimal, 49 motions" in r.stdout
    # the camera position in the base, against the MoveIt project's own test: (0.659, -0.249, 0.830) m within 1 %
    rows = [ln.split() for ln in r.stdout.splitlines()[2:5]]
    t = np.array([float(row[3]) for row in rows])
    assert np.allclose(t, [0.659, -0.249, 0.830], rtol=0.01), r.stdout
    # a second run into the same folder is allowed (its marker), a foreign folder is not
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "x.txt").write_text("mine")
    r = subprocess.run([str(bindir / "handeye-bench"), "reproduce", "--quick", "--out", str(tmp_path / "foreign")],
                       cwd=work, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--force" in r.stderr and "Traceback" not in r.stderr


def test_installed_package_adds_only_handeye_bench(installed, tmp_path):
    bindir, _, site, env = installed
    dist_info = [p for p in site.glob("handeye_bench-*.dist-info")]
    assert len(dist_info) == 1
    record = (dist_info[0] / "RECORD").read_text().splitlines()
    tops = {Path(line.split(",")[0]).parts[0] for line in record if line}
    assert tops <= {"handeye_bench", dist_info[0].name, ".."}, tops  # "..": the console script in bin/
    scripts = [line.split(",")[0] for line in record if line.startswith("..")]
    assert all(s.endswith("/bin/handeye-bench") for s in scripts), scripts
    py = str(bindir / "python")
    r = _run([py, "-c", "import handeye_bench as h; print(h.__version__)"], tmp_path, env)
    assert r.stdout.strip() == _run([py, "-c", "from importlib.metadata import version; "
                                     "print(version('handeye-bench'))"], tmp_path, env).stdout.strip()
    for name in ("bench", "solvers", "formulations", "baselines"):
        r = subprocess.run([py, "-c", f"import {name}"], cwd=tmp_path, env=env, capture_output=True, text=True)
        assert r.returncode != 0 and "ModuleNotFoundError" in r.stderr, name
    data = site / "handeye_bench" / "data"  # the library ships the recordings
    shipped = sorted(p.relative_to(DATASETS) for p in DATASETS.rglob("*") if p.is_file())
    assert shipped and sorted(p.relative_to(data) for p in data.rglob("*") if p.is_file()) == shipped
    for rel in shipped:
        assert (data / rel).read_bytes() == (DATASETS / rel).read_bytes(), rel
