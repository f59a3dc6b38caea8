"""One writer per store (bench/store_lock.py), tasks killed by a signal are retried on resume, and a
report rendered without the test-set store its run wrote names that store in its Skipped section."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import psutil
import pytest
from handeye_bench.bench.config import load_config
from handeye_bench.bench.report.render import render
from handeye_bench.bench.runner import run as run_matrix
from handeye_bench.bench.store import Store
from handeye_bench.bench.store_lock import writer_lock
from handeye_bench.bench.tasks import expand
from handeye_bench.formulations.errors import HandEyeError

from tests.conftest import tiny_config

SLEEPY = tiny_config({"name": "s", "kind": "fig2", "methods": ["debug-sleep"], "options": {"seconds": 60}},
                     run={"name": "sleepy", "seed": 1, "warmup": False, "time_limit": 120.0}, debug=True)

CLI = (sys.executable, "-m", "handeye_bench.bench.cli")


def _start(tmp_path, store):
    cfg = tmp_path / "sleepy.toml"
    cfg.write_text(SLEEPY)
    proc = subprocess.Popen([*CLI, "run", str(cfg), "--store", str(store), "--workers", "1", "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return cfg, proc


def _worker(proc: subprocess.Popen, timeout: float = 90.0) -> psutil.Process:
    """The worker process of the run ``proc``: a grandchild (the forkserver's child)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        kids = psutil.Process(proc.pid).children(recursive=True)
        workers = [k for k in kids if k.ppid() != proc.pid]
        if workers:
            time.sleep(1.0)  # let it announce its task
            return workers[0]
        time.sleep(0.2)
    raise AssertionError("no worker process appeared")


@pytest.mark.slow
def test_a_second_run_on_the_same_store_is_refused_with_one_line(tmp_path) -> None:
    store = tmp_path / "s.sqlite"
    cfg = tmp_path / "sleepy.toml"
    cfg.write_text(SLEEPY)
    with writer_lock(store):
        with pytest.raises(HandEyeError, match="another run is writing this store"):
            run_matrix(load_config(cfg), store, workers=1, progress=False)
        r = subprocess.run([*CLI, "run", str(cfg), "--store", str(store), "--no-progress"], capture_output=True,
                           text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and f"pid {os.getpid()}" in r.stderr
    assert "another run is writing this store" in r.stderr
    with writer_lock(store):  # released with its holder
        pass


@pytest.mark.slow
def test_a_worker_killed_from_outside_is_not_stored_and_runs_again_on_resume(tmp_path) -> None:
    store = tmp_path / "s.sqlite"
    cfg, proc = _start(tmp_path, store)
    try:
        _worker(proc).send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert "1 task(s) interrupted" in err and "0 run (0 failed)" in out
    task = expand(load_config(cfg))[0]
    s = Store(store)
    try:
        assert task.task_id not in s.stored()  # a resume runs it again
    finally:
        s.close()


@pytest.mark.slow
def test_a_terminated_run_stores_nothing_for_its_running_task_and_frees_the_store(tmp_path) -> None:
    store = tmp_path / "s.sqlite"
    _, proc = _start(tmp_path, store)
    try:
        _worker(proc)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130 and "interrupted" in err
    s = Store(store)
    try:
        assert s.stored() == {}
    finally:
        s.close()
    with writer_lock(store):
        pass


TINY = tiny_config({"name": "fig2", "kind": "fig2", "methods": ["park"]},
                   run={"name": "quick", "seed": 1, "warmup": False}, trials=2)


@pytest.mark.slow
def test_a_report_without_the_expected_test_set_store_names_it_in_skipped(tmp_path) -> None:
    cfg = tmp_path / "quick.toml"
    cfg.write_text(TINY)
    store = tmp_path / "quick.sqlite"
    run_matrix(load_config(cfg), store, workers=1, progress=False,
               command="handeye-bench reproduce --quick --out somewhere")
    skipped = render(store, tmp_path / "r").read_text().split("## 7. Skipped")[1].split("\n## ")[0]
    assert "Nothing:" not in skipped
    assert "`testsets-quick.sqlite`" in skipped and "--testsets STORE" in skipped
    other = tmp_path / "other.sqlite"  # a plain `run` writes no test-set store: nothing is missing
    run_matrix(load_config(cfg), other, workers=1, progress=False, command="handeye-bench run quick.toml")
    assert "testsets-" not in render(other, tmp_path / "r2").read_text().split("## 7. Skipped")[1]
