"""Progress without a terminal (plain lines on stderr) and ``--help`` on every entry point."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

import pytest
from handeye_bench.bench.progress import Phase, TaskProgress, duration, mode

from tests.conftest import tiny_config

TINY = tiny_config({"name": "s", "kind": "fig2", "methods": ["park", "tsai"]},
                   run={"name": "tiny", "seed": 1, "warmup": False}, trials=3)


def test_without_a_terminal_progress_is_plain_lines(capsys) -> None:
    assert mode(None) == "lines" and mode(False) == "off" and mode(True) == "bar"  # capsys: not a TTY
    bar = TaskProgress(4, None, every=0.0)
    bar.update([{"ok": 1}, {"ok": 0}])
    bar.update([])
    bar.close()
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "handeye-bench: tasks: started, 4 tasks"
    assert err[1].startswith("handeye-bench: tasks: 2/4 tasks done (1 failed), elapsed ") and "ETA " in err[1]
    assert err[-1].startswith("handeye-bench: tasks: finished: 2/4 tasks (1 failed) in ")
    with Phase("scaling", 2, None, every=0.0) as p:
        p.step("N = 10")
        p.step("N = 100")
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "handeye-bench: scaling: started, 2 steps"
    assert "1/2 steps done" in err[-2] and "now N = 100" in err[-2]
    assert err[-1].startswith("handeye-bench: scaling: finished: 2/2 steps in ")
    TaskProgress(4, False).update([{"ok": 1}])
    assert capsys.readouterr().err == ""  # --no-progress: silent


def test_duration() -> None:
    assert duration(7.2) == "7s" and duration(125) == "2m05s" and duration(3723) == "1h02m03s"


@pytest.mark.slow
def test_a_run_with_stderr_to_a_file_prints_progress_lines(tmp_path) -> None:
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(TINY)
    env = {**os.environ, "HANDEYE_PROGRESS_EVERY": "0"}
    r = subprocess.run([sys.executable, "-m", "handeye_bench.bench.cli", "run", str(cfg), "--store",
                        str(tmp_path / "t.sqlite"), "--workers", "1"], capture_output=True, text=True, env=env,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    lines = [x for x in r.stderr.splitlines() if x.startswith("handeye-bench: tasks: ")]
    assert lines[0] == "handeye-bench: tasks: started, 6 tasks"
    assert any("/6 tasks done" in x and "ETA" in x for x in lines[1:-1])
    assert lines[-1].startswith("handeye-bench: tasks: finished: 6/6 tasks in ")


@pytest.mark.parametrize("module", ["handeye_bench.bench.timing", "handeye_bench.bench.backend_bench",
                                    "handeye_bench.bench.cli", "handeye_bench.bench.executors.isolated"])
@pytest.mark.slow
def test_help_prints_help_and_runs_nothing(module) -> None:
    r = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "usage:" in r.stdout and r.stderr == ""
    assert not r.stdout.lstrip().startswith("{")  # timing's JSON would start with "{"


def test_every_subcommand_has_help(capsys) -> None:
    from handeye_bench.bench.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert len(sub.choices) >= 8
    for name in sub.choices:
        with pytest.raises(SystemExit) as exc:
            build_parser().parse_args([name, "--help"])
        assert exc.value.code == 0 and "usage:" in capsys.readouterr().out, name
