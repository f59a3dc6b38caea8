"""The runner with real processes: kill -9 and resume, hangs and crashes, worker counts, Dask.

No mocks: the hang and crash cases use the runner's own test-hook methods (``[debug] enabled = true``,
see bench/config.py), which really sleep forever or SIGSEGV their worker process.
"""

from __future__ import annotations

import json
import logging
import multiprocessing
import os
import re
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from handeye_bench.bench.config import load_config
from handeye_bench.bench.executors import isolated, process_pool
from handeye_bench.bench.runner import run
from handeye_bench.bench.store import ACCURACY_COLUMNS, load_runs, load_tasks
from handeye_bench.bench.tasks import execute, expand

from tests.conftest import REPO, tiny_config

MATRIX = """
[run]
seed = 11
[[scenario]]
name = "s"
sigma = [0.0, 0.03, 0.1]
trials = 120
[[study]]
name = "a"
scenarios = ["s"]
methods = ["linf-kron", "linf-dq", "l2-dq", "daniilidis"]
solvers = ["clarabel", "qoco"]
"""
# The resumed two-worker run sees the trials in another order and split than the one-worker reference, and
# must still match it bit for bit (no backend's solver reuse may make a result depend on the order).
N_MATRIX = 3 * 120 * (3 * 2 + 1)

HOOKS = """
[run]
seed = 5
time_limit = 0.5
kill_grace = 0.3
[debug]
enabled = true
[[scenario]]
name = "s"
sigma = [0.01]
trials = 2
[[study]]
name = "hooks"
methods = ["debug-hang", "debug-crash", "debug-raise", "linf-dq", "tsai"]
"""


def write(tmp_path: Path, text: str, name: str = "c.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def accuracy(path: Path):
    return load_tasks(path)[list(ACCURACY_COLUMNS)]


def count(path: Path) -> int:
    try:
        with sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=1) as db:
            return db.execute("SELECT count(*) FROM tasks").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


def cli_run(config: Path, store: Path, *extra: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.Popen([sys.executable, "-m", "handeye_bench.bench.cli", "run", str(config), "--store", str(store),
                             "--no-progress", *extra], cwd=REPO, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted run of MATRIX on one worker."""
    d = tmp_path_factory.mktemp("ref")
    cfg = write(d, MATRIX)
    s = run(load_config(cfg), d / "ref.sqlite", workers=1, progress=False)
    assert s.n_done == N_MATRIX and s.n_failed == 0
    return d / "ref.sqlite"


@pytest.mark.slow  # ~10 s: two full runs of a 2520-task matrix (the reference and the killed + resumed one)
def test_sigkill_then_resume_equals_uninterrupted(tmp_path, reference):
    cfg = write(tmp_path, MATRIX)
    store = tmp_path / "killed.sqlite"
    proc = cli_run(cfg, store, "--workers", "2")
    t0 = time.monotonic()
    while count(store) < 100 and proc.poll() is None and time.monotonic() - t0 < 60:
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL
    before = load_tasks(store)
    assert 100 <= len(before) < N_MATRIX, "the kill must land mid-run"
    assert load_runs(store).finished_at.isna().all()  # the killed run never finished

    proc = cli_run(cfg, store, "--workers", "2")
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert f"{len(before)} already stored" in out
    after = load_tasks(store)
    assert len(after) == N_MATRIX and after.task_id.is_unique
    # nothing stored before the kill was lost, redone or changed
    kept = after.set_index("task_id").loc[before.task_id]
    assert (kept.run_id.values == before.run_id.values).all() and (kept.attempt == 1).all()
    # bit for bit the same accuracy as the uninterrupted one-worker run
    assert accuracy(store).equals(accuracy(reference))
    runs = load_runs(store)
    assert len(runs) == 2 and runs.finished_at.iloc[-1] and runs.n_skipped.iloc[-1] == len(before)


@pytest.fixture(scope="module")
def hooks_pool(tmp_path_factory):
    """HOOKS on the process pool (2 workers): (summary, store, wall seconds)."""
    d = tmp_path_factory.mktemp("hooks")
    store = d / "hooks.sqlite"
    t0 = time.monotonic()
    s = run(load_config(write(d, HOOKS)), store, workers=2, progress=False)
    return s, store, time.monotonic() - t0


def check_hooks(df) -> None:
    """The records of HOOKS: each hang killed at its limit, each crash and raise one error, the run went on."""
    for trial in (0, 1):
        hang = df.loc[("debug-hang", trial)]
        assert hang.status == "time_limit" and "killed after" in hang.message
        assert 0.8 <= hang.wall_s < 5.0  # 0.5 s x 1 repeat + 0.3 s grace (+ warm-up allowance)
        crash = df.loc[("debug-crash", trial)]
        assert crash.status == "error" and "worker process died" in crash.message
        assert "SIGSEGV" in crash.message
        raised = df.loc[("debug-raise", trial)]
        assert raised.status == "error" and "RuntimeError: debug-raise" in raised.message
        for m in ("linf-dq", "tsai"):
            assert df.loc[(m, trial)].status == "optimal"  # the run went on


@pytest.mark.slow
def test_hang_and_crash_cost_one_record_each(hooks_pool):
    s, store, wall = hooks_pool
    df = load_tasks(store).set_index(["method", "trial"])
    assert s.n_tasks == 10 and s.n_done == 10 and len(df) == 10
    check_hooks(df)
    assert wall < 30


@pytest.mark.slow  # a Dask cluster of worker processes (~4 s): CI runs it with -m slow
def test_dask_external_cluster_kills_a_hang(tmp_path, hooks_pool):
    """On a cluster of separate, daemonic worker processes (Dask's defaults, as an external cluster runs; such
    a worker may not start multiprocessing children), reached through its scheduler address: a hung task is
    killed at its time limit and gives the same record as on the process pool."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                  silence_logs=logging.ERROR) as cluster, distributed.Client(cluster) as client:
        daemonic = client.run(lambda: multiprocessing.current_process().daemon)
        assert len(daemonic) == 2 and all(daemonic.values())
        dask_pids = set(client.run(os.getpid).values())
        s = run(load_config(write(tmp_path, HOOKS)), tmp_path / "d.sqlite", workers=1, executor="dask",
                scheduler=cluster.scheduler_address, progress=False)
    assert s.n_tasks == 10 and s.n_done == 10
    d = load_tasks(tmp_path / "d.sqlite").set_index(["method", "trial"]).sort_index()
    check_hooks(d)
    # each task ran in a child of a Dask worker, not in the Dask worker itself
    assert not {int(w.rsplit(":", 1)[1]) for w in d.worker} & dask_pids
    p = load_tasks(hooks_pool[1]).set_index(["method", "trial"]).sort_index()
    # the same record as the process pool's: the same fields set, the same status and message (numbers aside)
    assert d.notna().equals(p.notna())
    assert (d.status == p.status).all()
    numbers = re.compile(r"\d+(\.\d+)?")
    assert [numbers.sub("#", m) for m in d.message.dropna()] == [numbers.sub("#", m) for m in p.message.dropna()]
    assert load_runs(tmp_path / "d.sqlite").scheduler.iloc[-1] == cluster.scheduler_address


def test_rerun_failed(tmp_path, monkeypatch):
    # workers forked from this process (they inherit its imports): what is tested is the runner's
    # skip/rerun bookkeeping, and starting the forkserver (~3-5 s) is exercised by the slow tests above
    monkeypatch.setattr(process_pool, "process_starter", lambda: isolated.process_starter("fork"))
    text = HOOKS.replace('"debug-hang", "debug-crash", "debug-raise", "linf-dq", "tsai"',
                         '"debug-raise", "tsai"')
    cfg = load_config(write(tmp_path, text))
    store = tmp_path / "r.sqlite"
    assert run(cfg, store, workers=1, progress=False).n_failed == 2
    s = run(cfg, store, workers=1, progress=False)
    assert (s.n_skipped, s.n_done) == (4, 0)
    s = run(cfg, store, workers=1, progress=False, rerun_failed=True)
    assert (s.n_skipped, s.n_done, s.n_failed) == (2, 2, 2)
    df = load_tasks(store)
    assert sorted(df.attempt) == [1, 1, 2, 2] and len(df) == 4


@pytest.mark.slow  # a Dask cluster of worker processes (~4 s): CI runs it with -m slow
def test_dask_local_cluster_matches_process_pool(tmp_path):
    pytest.importorskip("distributed")
    small = MATRIX.replace("trials = 120", "trials = 8")
    cfg = load_config(write(tmp_path, small))
    run(cfg, tmp_path / "p.sqlite", workers=2, progress=False)
    # the same matrix plus test-hook tasks (their own scenario and time limit: study "a" keeps its task ids)
    head = "[run]\nseed = 11\nkill_grace = 0.3\n[debug]\nenabled = true"
    hooks = small.replace("[run]\nseed = 11", head) + (
        '[[scenario]]\nname = "h"\nsigma = [0.01]\n'
        '[[study]]\nname = "hooks"\nscenarios = ["h"]\nmethods = ["debug-hang", "debug-crash", "tsai"]\n'
        'time_limit = 0.5\n')
    s = run(load_config(write(tmp_path, hooks, "h.toml")), tmp_path / "d.sqlite", workers=2, executor="dask",
            progress=False)
    assert s.n_done == 3 * 8 * (N_MATRIX // (3 * 120)) + 3
    d = load_tasks(tmp_path / "d.sqlite")
    real = d[d.study == "a"].reset_index(drop=True)[list(ACCURACY_COLUMNS)]
    assert real.equals(accuracy(tmp_path / "p.sqlite"))
    # same semantics inside Dask workers: hangs are killed, crashes recorded, the run goes on
    h = d[d.study == "hooks"]
    assert set(h[h.method == "debug-hang"].status) == {"time_limit"}
    assert set(h[h.method == "debug-crash"].status) == {"error"}
    assert set(h[h.method == "tsai"].status) == {"optimal"}
    assert load_runs(tmp_path / "d.sqlite").executor.iloc[-1] == "dask"



def cpu_hooks(method: str, options: dict) -> str:
    """One trial of ``method`` (a debug hook or a real method) timed twice, no warm-up."""
    return tiny_config({"name": "cpu", "methods": [method], "options": options},
                       run={"seed": 5, "repeats": 2, "warmup": False}, debug=True,
                       scenario={"name": "s", "sigma": [0.01], "trials": 1})


def test_a_task_records_cpu_time_beside_wall_time_and_the_load(tmp_path):
    """cpu_s is the process CPU time of the timed calls, not their wall time: a call that sleeps 0.08 s has
    ~0.08 s of wall time (call_s) and next to no CPU time; a real fit has both; load_1m is the machine's."""
    cfg = load_config(write(tmp_path, cpu_hooks("debug-sleep", {"seconds": 0.08})))
    rec = execute(expand(cfg)[0])
    assert rec["ok"] == 1 and rec["call_s"] >= 0.08 and rec["cpu_s"] < 0.04, (rec["call_s"], rec["cpu_s"])
    assert rec["load_1m"] == pytest.approx(os.getloadavg()[0], abs=5.0)
    assert len(json.loads(rec["times"])["cpu_s"]) == 2
    cfg = load_config(write(tmp_path, cpu_hooks("linf-dq", {}), "d.toml"))
    fit = execute(expand(cfg)[0])
    assert fit["ok"] == 1 and 0 < fit["cpu_s"] and fit["total_s"] <= fit["call_s"]
