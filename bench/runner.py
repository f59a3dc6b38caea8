"""Run a benchmark matrix into a results store: expand the config, skip what is stored, run the rest.

:func:`run` checks everything before any task runs, skips the tasks already in the store (or only the
successful ones with ``rerun_failed``), orders the rest longest first and hands them to an executor:
:mod:`bench.executors.process_pool` (``executor="process"``, default; isolated worker processes with
kill-based time limits) or :mod:`bench.executors.dask_cluster` (``executor="dask"``; the same isolation
and time limits inside each Dask worker). The parent writes every record through
:meth:`bench.store.Store.put`, one transaction per group of results that arrived together, so a killed run
resumes where it stopped. Results do not depend on the executor, the worker count or the order: each
task's seeds come from the config seed and its inputs (see :mod:`bench.tasks`).
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from handeye_bench.bench import env_info
from handeye_bench.bench.config import Config
from handeye_bench.bench.executors.dask_cluster import run_dask
from handeye_bench.bench.executors.isolated import INTERRUPTED, pin_threads
from handeye_bench.bench.executors.process_pool import run_process_pool
from handeye_bench.bench.progress import TaskProgress
from handeye_bench.bench.store import Store
from handeye_bench.bench.store_lock import writer_lock
from handeye_bench.bench.task_record import utcnow
from handeye_bench.bench.tasks import expand
from handeye_bench.bench.trust import confirm_store
from handeye_bench.formulations.errors import HandEyeError


@dataclass
class RunSummary:
    run_id: str
    n_tasks: int
    n_skipped: int
    n_done: int
    n_failed: int
    wall_s: float
    store: str
    #: tasks whose worker was killed from outside (not stored: a resume runs them again)
    n_interrupted: int = 0


def new_run_id() -> str:
    return time.strftime("%Y%m%dT%H%M%SZ", time.gmtime()) + "-" + uuid.uuid4().hex[:8]


def run(cfg: Config, store_path: str | os.PathLike, workers: int = 2, executor: str = "process",
        scheduler: str | None = None, rerun_failed: bool = False, progress: bool | None = None,
        command: str | None = None, tasks: list | None = None) -> RunSummary:
    """Expand ``cfg`` (every check before any task runs), skip stored tasks, run the rest into the store.
    ``tasks`` replaces the expansion of ``cfg`` (a test set of :mod:`bench.backend_bench`).

    One writer per store (:mod:`bench.store_lock`): HandEyeError at once if another run holds the store.
    A task whose worker was killed from outside (SIGTERM, SIGKILL, ...) is not stored
    (``RunSummary.n_interrupted``) and runs again on the next run of the same store."""
    if workers < 1:
        raise HandEyeError(f"--workers must be >= 1, got {workers}")
    if executor not in ("process", "dask"):
        raise HandEyeError(f"unknown executor {executor!r}: use 'process' or 'dask'")
    if scheduler and executor != "dask":
        raise HandEyeError("--scheduler needs --executor dask")
    tasks = expand(cfg) if tasks is None else tasks
    t0 = time.monotonic()
    with writer_lock(store_path), _sigterm_as_interrupt():
        return _run(cfg, tasks, store_path, workers, executor, scheduler, rerun_failed, progress, command, t0)


@contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt in the main thread, so that a terminated run kills its workers and
    closes its store and its run row like Ctrl-C does (the tasks still running are simply not stored)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _run(cfg, tasks, store_path, workers, executor, scheduler, rerun_failed, progress, command, t0) -> RunSummary:
    store = Store(store_path)
    try:
        stored = store.stored()
        todo = [t for t in tasks if t.task_id not in stored or (rerun_failed and not stored[t.task_id])]
        todo.sort(key=lambda t: -t.cost)  # stable: long tasks first, for balance at the end
        run_id = new_run_id()
        pin_threads()
        store.begin_run({
            "run_id": run_id, "started_at": utcnow(), "config_name": cfg.name, "config_path": cfg.path,
            "config_hash": cfg.hash, "config_text": cfg.text, "seed": cfg.seed, "executor": executor,
            "workers": workers, "scheduler": scheduler, "command": command, "n_tasks": len(tasks),
            "n_skipped": len(tasks) - len(todo), "env": json.dumps(env_info.environment(cfg.hash, cfg.seed)),
            "notes": json.dumps(list(cfg.skipped))})
        bar = TaskProgress(len(todo), progress)
        counts = {"done": 0, "failed": 0, "interrupted": 0}

        def sink(records: list[dict]) -> None:
            cut = [r for r in records if r.get("status") == INTERRUPTED]
            if cut:  # killed from outside: not a result; left unstored so that a resume runs them again
                counts["interrupted"] += len(cut)
                records = [r for r in records if r.get("status") != INTERRUPTED]
            if records:
                store.put(records, run_id)
                counts["done"] += len(records)
                counts["failed"] += sum(1 for r in records if not r.get("ok"))
            bar.update(records)

        try:
            if executor == "process":
                run_process_pool(todo, sink, workers)
            else:
                info = run_dask(todo, sink, workers, scheduler)
                store.update_run(run_id, workers=info["workers"])
        finally:
            bar.close()
            store.update_run(run_id, n_done=counts["done"], n_failed=counts["failed"],
                             wall_s=time.monotonic() - t0)
        store.update_run(run_id, finished_at=utcnow())
        confirm_store(store_path)  # trusted with the second-backend confirmation (bench/trust.py)
        return RunSummary(run_id, len(tasks), len(tasks) - len(todo), counts["done"], counts["failed"],
                          time.monotonic() - t0, str(store_path), counts["interrupted"])
    finally:
        store.close()
