"""``handeye-bench reproduce [--quick] [--out DIR]``: the main job.

Runs the built-in paper matrix (``bench/configs/paper.toml``, or ``quick.toml`` with ``--quick``) into
``DIR/<config>.sqlite`` on 2 worker processes, adds the scaling study of ``linf-dq`` to the same store,
renders ``DIR/report.md`` with its figures, and exports the task table to ``DIR/<config>.parquet`` (when
pyarrow is installed). Re-running resumes: stored tasks are not run again.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

NAME = "reproduce"
HELP = "run the built-in paper matrix and write the report (the main job)"

#: Scaling grids (motions) of the report's section 6.
SCALING_QUICK = (10, 100, 1000)
SCALING_FULL = (10, 100, 1000, 10_000, 100_000, 1_000_000)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quick", action="store_true", help="the small matrix (quick.toml): seconds, for CI")
    p.add_argument("--out", default="reports", metavar="DIR", help="output folder (default %(default)s)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--no-scaling", action="store_true", help="skip the scaling study")
    p.add_argument("--test-set", default=None, metavar="NAME",
                   help="run only this test set of the backend benchmark (bench/testsets) into "
                        "DIR/testset-NAME.sqlite and write its results page DIR/testset-NAME.md")
    bar = p.add_mutually_exclusive_group()
    bar.add_argument("--progress", dest="progress", action="store_true", default=None)
    bar.add_argument("--no-progress", dest="progress", action="store_false")


def run(args: argparse.Namespace) -> int:
    from handeye_bench.bench.config import load_config
    from handeye_bench.bench.report import render
    from handeye_bench.bench.runner import run as run_matrix

    t0 = time.perf_counter()
    if args.test_set is not None:
        from handeye_bench.bench.backend_bench import reproduce_test_set

        page = reproduce_test_set(args.test_set, args.out, args.workers, args.progress,
                                  shlex.join(["handeye-bench", *sys.argv[1:]]))
        print(f"results page: {page} ({time.perf_counter() - t0:.1f} s in all)")
        return 0
    cfg = load_config("quick" if args.quick else "paper")
    for note in cfg.skipped:
        print(f"handeye-bench: note: skipped {note}", file=sys.stderr)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    store = out / f"{cfg.name}.sqlite"
    s = run_matrix(cfg, store, workers=args.workers, progress=args.progress,
                   command=shlex.join(["handeye-bench", *sys.argv[1:]]))
    print(f"{cfg.name}: {s.n_tasks} tasks, {s.n_skipped} already stored, {s.n_done} run ({s.n_failed} failed) "
          f"in {s.wall_s:.1f} s -> {store}")
    if not args.no_scaling:
        _scaling(store, SCALING_QUICK if args.quick else SCALING_FULL)
    path = render(store, out)
    _export(store, out / f"{cfg.name}.parquet")
    print(f"report: {path} ({time.perf_counter() - t0:.1f} s in all)")
    return 0


def _export(store: Path, parquet: Path) -> None:
    """A Parquet export of the task table beside the report (the committed reference keeps this, not the
    SQLite file); skipped without pyarrow."""
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return
    from handeye_bench.bench.store import export

    export(store, parquet=parquet)


def _scaling(store: Path, grid: tuple[int, ...]) -> None:
    try:
        from handeye_bench.bench.scaling import scaling_study
    except ImportError:  # the scaling module is optional for the report
        print("handeye-bench: note: scaling study unavailable", file=sys.stderr)
        return
    from handeye_bench.bench.report.scaling_store import load_scaling, save_scaling

    have = load_scaling(store)
    if have is not None and sorted(set(have["motions"])) == sorted(grid):
        return  # resume: the study is stored already
    save_scaling(store, scaling_study(motions=grid))
