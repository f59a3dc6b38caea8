"""``handeye-bench report STORE --out DIR``: render the Markdown + PNG report of a results store, or of a
Parquet export of one (``handeye-bench export STORE --parquet FILE``, or the ``.parquet`` that
``reproduce`` writes beside its report)."""

from __future__ import annotations

import argparse
from pathlib import Path

from handeye_bench.formulations.errors import HandEyeError

NAME = "report"
HELP = "render the Markdown + PNG report of a results store (.sqlite) or of its Parquet export (.parquet)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("store", help="SQLite results store written by 'handeye-bench run', or its Parquet export")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (report.md and PNG figures)")


def run(args: argparse.Namespace) -> int:
    from handeye_bench.bench.progress import Phase
    from handeye_bench.bench.report import render

    store, out = Path(args.store), Path(args.out)
    if not store.is_file():
        raise HandEyeError(f"{store}: results store not found")
    if out.exists() and not out.is_dir():
        raise HandEyeError(f"--out {out}: is a file, not a folder")
    from handeye_bench.bench.report.render import RENDER_STEPS

    with Phase("report", RENDER_STEPS) as phase:  # a bar on a terminal (the paper store takes several seconds)
        path = render(store, out, step=phase.step)
    print(f"report: {path}")
    return 0
