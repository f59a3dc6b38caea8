"""``handeye-bench`` command line: one module per subcommand under :mod:`bench.commands`.

Each command module defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``. A user
error (bad file, bad config, degenerate data) ends with a one-line ``handeye-bench: error: ...`` message on
stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings

from handeye_bench.formulations.errors import HandEyeError

#: Subcommand modules in display order; adding a command is one module and one entry here.
COMMANDS = ("calibrate", "solvers", "run", "export", "report", "reproduce", "time")


def _load_commands() -> list:
    mods = []
    for name in COMMANDS:
        try:
            mods.append(importlib.import_module(f"handeye_bench.bench.commands.{name}"))
        except ModuleNotFoundError as exc:
            if exc.name != f"handeye_bench.bench.commands.{name}":
                raise
    return mods


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="handeye-bench",
        description="Hand-eye calibration (AX = XB) by L-infinity SOCPs and baselines; solver benchmarks.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for mod in _load_commands():
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    warnings.filterwarnings("default")
    warnings.showwarning = _one_line_warning
    try:
        return int(args._run(args) or 0)
    except (HandEyeError, FileNotFoundError, IsADirectoryError, PermissionError) as exc:
        msg = str(exc) if isinstance(exc, HandEyeError) else f"{exc.strerror}: {exc.filename}"
        print(f"handeye-bench: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("handeye-bench: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `handeye-bench solvers --json | head`: the reader left; say nothing
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"handeye-bench: warning: {message}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
