"""``handeye-bench report STORE --out DIR``: render the Markdown + PNG report of a results store."""

from __future__ import annotations

import argparse
from pathlib import Path

from handeye_bench.formulations.errors import HandEyeError

NAME = "report"
HELP = "render the Markdown + PNG report of a results store"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("store", help="SQLite results store written by 'handeye-bench run'")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (report.md and PNG figures)")


def run(args: argparse.Namespace) -> int:
    from handeye_bench.bench.report import render

    if not Path(args.store).is_file():
        raise HandEyeError(f"{args.store}: results store not found")
    path = render(args.store, args.out)
    print(f"report: {path}")
    return 0
