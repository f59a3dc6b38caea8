"""``handeye-bench reproduce [--quick] [--out DIR] [--force]``: the main job.

Runs the built-in paper matrix (``bench/configs/paper.toml``, or ``quick.toml`` with ``--quick``) into
``DIR/<config>.sqlite`` on 2 worker processes, adds the scaling study of ``linf-dq`` to the same store,
runs every test set of the backend benchmark at its ``main`` sizing (``quick`` with ``--quick``; see
:mod:`bench.testsets`) into ``DIR/testsets-<sizing>.sqlite`` with one results page per test set
(``DIR/testset-NAME.md``, ``DIR/testsets.md``), runs KinHEC's benchmark on its smoke tier with our methods
into ``DIR/kinhec-results`` when the kinhec package is installed (:func:`bench.kinhec_solvers.reproduce_kinhec`),
renders ``DIR/report.md`` with its figures (linking the pages), and exports the report's columns of the task table to
``DIR/<config>.parquet`` (when pyarrow is installed; ``handeye-bench report DIR/<config>.parquet`` renders
the same report from it alone). Re-running resumes: stored tasks are not run again.

``DIR`` defaults to ``handeye-report``. A folder this command wrote holds the marker file
:data:`MARKER`; any other non-empty folder is refused unless ``--force`` is given (so a typo does not write
into, say, a home directory), and a file of that name is refused outright.
"""

from __future__ import annotations

import argparse
import contextlib
import shlex
import sys
import time
from pathlib import Path

import pandas as pd
from handeye_bench.bench.backend_bench import ALL, reproduce_test_set, run_test_set
from handeye_bench.bench.backend_bench_page import write_pages
from handeye_bench.bench.config import load_config
from handeye_bench.bench.coverage import reproduce as coverage_study
from handeye_bench.bench.kinhec_solvers import check_folder as check_kinhec_folder
from handeye_bench.bench.kinhec_solvers import kinhec_tier, reproduce_kinhec
from handeye_bench.bench.parquet import export
from handeye_bench.bench.progress import Phase
from handeye_bench.bench.report.render import RENDER_STEPS, render
from handeye_bench.bench.runner import run as run_matrix
from handeye_bench.bench.scaling import default_solvers, scaling_study
from handeye_bench.bench.store import load_scaling, save_scaling
from handeye_bench.formulations.errors import HandEyeError

from handeye_bench import solvers

#: Scaling grids (motions) of the report's section 6.
SCALING_QUICK = (10, 100)  # the quick report keeps the section; N = 1000 alone took ~15 s of it
SCALING_FULL = (10, 100, 1000, 10_000, 100_000, 1_000_000)
DEFAULT_OUT = "handeye-report"
#: Written into every output folder of ``reproduce``: the folder may be written again without --force.
MARKER = ".handeye-report"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quick", action="store_true", help="the small matrix (quick.toml): seconds, for CI")
    p.add_argument("--out", default=DEFAULT_OUT, metavar="DIR", help="output folder (default %(default)s)")
    p.add_argument("--force", action="store_true",
                   help="write into DIR even when it is a non-empty folder that reproduce did not write")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--no-scaling", action="store_true", help="skip the scaling study")
    p.add_argument("--no-test-sets", action="store_true",
                   help="skip the backend benchmark's test sets (their sized subsets run by default)")
    kh = p.add_mutually_exclusive_group()
    kh.add_argument("--kinhec", default=None, metavar="DATA",
                    help="the KinHEC folder to benchmark (kinhec generate --tier T --out DATA) instead of the smoke "
                         "tier that reproduce generates; with the [kinhec] extra installed, reproduce runs KinHEC's "
                         "benchmark with every handeye-bench method registered into DIR/kinhec-results for the "
                         "report's KinHEC section")
    kh.add_argument("--no-kinhec", action="store_true", help="skip KinHEC's benchmark (the report says so)")
    p.add_argument("--whole-test-sets", action="store_true",
                   help="run every test set whole (not its main/quick sizing) into DIR/testsets-whole.sqlite: "
                        "the committed reference pages (tox -e report)")
    p.add_argument("--test-set", default=None, metavar="NAME",
                   help="run only this test set of the backend benchmark (bench/testsets) into "
                        "DIR/testset-NAME.sqlite and write its results page DIR/testset-NAME.md")
    bar = p.add_mutually_exclusive_group()
    bar.add_argument("--progress", dest="progress", action="store_true", default=None,
                     help="always show progress bars (default: bars on a terminal outside CI, else a line per "
                          "phase and one every 30 s on stderr)")
    bar.add_argument("--no-progress", dest="progress", action="store_false")


def prepare_out(out: Path, force: bool) -> None:
    """Create ``out`` for writing, or refuse: a file, or a non-empty folder without :data:`MARKER`."""
    if out.exists() and not out.is_dir():
        raise HandEyeError(f"--out {out}: is a file, not a folder")
    if out.is_dir() and not (out / MARKER).exists() and any(out.iterdir()) and not force:
        raise HandEyeError(f"--out {out}: folder is not empty and was not written by 'handeye-bench reproduce' "
                           "(no marker file); choose another folder or pass --force")
    out.mkdir(parents=True, exist_ok=True)
    (out / MARKER).write_text("written by handeye-bench reproduce; this folder may be overwritten by it\n",
                              encoding="utf-8")


def run(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    if args.workers < 1:
        raise HandEyeError(f"--workers must be >= 1, got {args.workers}")
    out = Path(args.out)
    if args.kinhec is not None:
        check_kinhec_folder(args.kinhec)  # before the hours of work, not after
    prepare_out(out, args.force)
    if args.test_set is not None:
        page = reproduce_test_set(args.test_set, out, args.workers, args.progress,
                                  shlex.join(["handeye-bench", *sys.argv[1:]]),
                                  sizing="quick" if args.quick else None)
        print(f"results page: {page} ({time.perf_counter() - t0:.1f} s in all)")
        return 0
    cfg = load_config("quick" if args.quick else "paper")
    for note in cfg.skipped:
        print(f"handeye-bench: note: skipped {note}", file=sys.stderr)
    store = out / f"{cfg.name}.sqlite"
    s = run_matrix(cfg, store, workers=args.workers, progress=args.progress,
                   command=shlex.join(["handeye-bench", *sys.argv[1:]]))
    print(f"{cfg.name}: {s.n_tasks} tasks, {s.n_skipped} already stored, {s.n_done} run ({s.n_failed} failed) "
          f"in {s.wall_s:.1f} s -> {store}")
    if not args.no_scaling:
        _scaling(store, SCALING_QUICK if args.quick else SCALING_FULL, args.progress)
    testsets = None
    if not args.no_test_sets:
        sizing = None if args.whole_test_sets else "quick" if args.quick else "main"
        testsets = _test_sets(out, sizing, args.workers, args.progress)
    # One KinHEC folder (--kinhec DATA, or the smoke tier generated by KinHEC into a temporary folder; None
    # without the kinhec package or with --no-kinhec) for the coverage study and KinHEC's benchmark with our
    # methods (bench/kinhec_solvers.py).
    tier = contextlib.nullcontext(args.kinhec) if args.no_kinhec else \
        kinhec_tier(args.kinhec, args.quick, args.workers, args.progress)
    with tier as folder:
        coverage_study(store, cfg, args.workers, None if folder is None else str(folder), args.progress)
        kinhec = None if args.no_kinhec else reproduce_kinhec(out, folder, args.progress, args.workers)
    with Phase("report", RENDER_STEPS, args.progress) as phase:
        path = render(store, out, step=phase.step, testsets=testsets, kinhec=kinhec)
    _export(store, out / f"{cfg.name}.parquet")
    print(f"report: {path} ({time.perf_counter() - t0:.1f} s in all)")
    return 0


def _test_sets(out: Path, sizing: str | None, workers: int, progress: bool | None) -> Path:
    """Every built-in test set at ``sizing`` (``main`` or ``quick``, each file's ``[sizing.*]`` table; None:
    whole) into ``out/testsets-SIZING.sqlite`` (``testsets-whole.sqlite``), and their results pages
    ``out/testset-NAME.md`` + ``out/testsets.md`` (recommendations); returns the store (the report links
    the pages and shows the recommendations)."""
    store = out / f"testsets-{sizing or 'whole'}.sqlite"
    s = run_test_set(ALL, store, workers, progress, shlex.join(["handeye-bench", *sys.argv[1:]]), sizing=sizing)
    what = f"{sizing} sizing" if sizing else "whole sets"
    print(f"test sets ({what}): {s.n_tasks} tasks, {s.n_skipped} already stored, {s.n_done} run "
          f"({s.n_failed} failed) in {s.wall_s:.1f} s -> {store}")
    with Phase("test-set pages", 1, progress) as phase:
        phase.step("results pages")
        write_pages(store, out)
    return store


def _export(store: Path, parquet: Path) -> None:
    """The full task table as Parquet beside the report (the committed reference keeps this, not the SQLite
    file; ``handeye-bench report FILE.parquet`` re-renders the same report from it); skipped without
    pyarrow."""
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        print("handeye-bench: note: no Parquet export (pip install 'handeye-bench[parquet]')", file=sys.stderr)
        return

    export(store, parquet=parquet)  # the full task table: the report re-renders from it alone


def _scaling(store: Path, grid: tuple[int, ...], progress: bool | None) -> None:
    have = load_scaling(store)
    if have is not None and sorted(set(have["motions"])) == sorted(grid):
        return  # resume: the study is stored already
    backends = [s for s in default_solvers() if s in solvers.available_solvers]
    parts = []
    # One call per (N, backend), in the study's own order (N outer), so the rows are those of one call.
    with Phase("scaling", len(grid) * len(backends), progress) as phase:
        for n in sorted(grid):
            for solver in backends:
                phase.step(f"N = {n}, {solver}")
                parts.append(scaling_study(motions=(n,), solvers=(solver,)))
    save_scaling(store, pd.concat(parts, ignore_index=True))
