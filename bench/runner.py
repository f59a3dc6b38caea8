"""Run a benchmark matrix into a results store: a process pool with kill-based time limits, or Dask.

Process pool (``executor="process"``, default): ``workers`` long-lived worker processes (forkserver on
Linux, spawn elsewhere), each single-threaded (OMP/OpenBLAS/MKL/... thread variables set to 1 before the
workers start, and ``threadpoolctl`` limits in the worker). The parent sends each worker a *batch* of
tasks (batches shrink as the queue drains, so per-task overhead stays small without losing balance);
the worker announces each task as it starts it and returns each record as it finishes it. The parent
enforces every task's deadline (``time_limit × repeats + kill_grace``, plus ``time_limit`` more when the
task also runs the warm-up): past it the worker is killed (SIGKILL), the task is recorded as
``time_limit``, a new worker is started and the rest of the batch goes back to the queue. A worker that
dies (segfault, abort, os._exit) costs its current task an ``error`` record naming the signal or exit
code. Workers die with the parent (PR_SET_PDEATHSIG on Linux, and a parent watchdog thread).

Dask (``executor="dask"``): the same tasks, batched, on a ``dask.distributed`` LocalCluster (``workers``
worker processes, 1 thread each) or on an existing cluster (``scheduler`` address). Inside each Dask worker a
batch runs in the same kind of isolated child process (:class:`Slot`) with the same deadlines, so hangs and
crashes give the same records; where the Dask worker is daemonic (external clusters with default settings)
it runs the batch in its own thread instead, and time limits are then only the solvers' own.

Either way the parent writes every record through :meth:`bench.store.Store.put`, one transaction per
group of results that arrived together. Results do not depend on the executor, the worker count or the
order: each task's seeds come from the config seed and its inputs (see :mod:`bench.tasks`).
"""

from __future__ import annotations

import multiprocessing as mp
import multiprocessing.connection as mpc
import os
import signal
import sys
import threading
import time
import uuid
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from handeye_bench.bench.config import Config
from handeye_bench.bench.env_info import THREAD_VARS
from handeye_bench.formulations.errors import HandEyeError

MAX_BATCH = 50
#: Seconds a fresh worker may take to import everything and announce its first task.
STARTUP_ALLOWANCE = 120.0
REFRESH_S = 0.25


def pin_threads() -> None:
    """Set the BLAS/OpenMP thread variables to 1 for every process started from now on."""
    for k in THREAD_VARS:
        os.environ[k] = "1"


def _context():
    if sys.platform.startswith("linux"):
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload([f"handeye_bench.bench.{m}" for m in ("tasks", "methods", "metrics", "store")])
        _start_forkserver()
        return ctx
    return mp.get_context("spawn")


def _start_forkserver() -> None:
    """Start the forkserver with PYTHONSAFEPATH set. Python 3.11's forkserver imports its preload modules
    with the working directory first on sys.path (it runs ``python -c`` and ignores the parent's path), so
    in a checkout after a plain ``pip install .`` the source folder ``./handeye_bench`` (without its
    mapped subpackages) would shadow the installed package and every worker would fail to import."""
    from multiprocessing import forkserver

    old = os.environ.get("PYTHONSAFEPATH")
    os.environ["PYTHONSAFEPATH"] = "1"
    try:
        forkserver.ensure_running()
    finally:
        if old is None:
            del os.environ["PYTHONSAFEPATH"]
        else:
            os.environ["PYTHONSAFEPATH"] = old


def _die_with_parent() -> None:
    """Exit when the process that started this one exits (the runner, or the forkserver, which exits
    with the runner)."""
    parent_pid = os.getppid()
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except Exception:  # noqa: BLE001 — the watchdog below still works
            pass

    def watch() -> None:
        while True:
            time.sleep(1.0)
            if os.getppid() != parent_pid:
                os._exit(3)

    threading.Thread(target=watch, daemon=True).start()


def _worker_main(conn) -> None:
    """Worker process: run batches of tasks, announcing each start and returning each record."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and kills its workers
    _die_with_parent()
    pin_threads()
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except Exception:  # noqa: BLE001
        pass
    from handeye_bench.bench import tasks as T

    name = T.worker_name()
    while True:
        try:
            batch = conn.recv()
        except (EOFError, OSError):
            os._exit(0)
        if batch is None:
            return
        try:
            for i, task in enumerate(batch):
                conn.send(("start", i, T.needs_warmup(task)))
                conn.send(("done", i, T.execute(task, name)))
        except (BrokenPipeError, EOFError, OSError):
            os._exit(0)


def _signal_name(code: int | None) -> str:
    if code is None:
        return "unknown exit"
    if code < 0:
        try:
            return f"killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


class Slot:
    """One isolated worker process and the batch it is running.

    ``cur`` is the index in the batch of the first unfinished task; a ``start`` message sets its deadline,
    a ``done`` message moves ``cur`` on. A kill or a death is charged to ``batch[cur]`` and the tasks after
    it go back to the caller's queue.
    """

    def __init__(self, ctx, index: int):
        self.ctx = ctx
        self.index = index
        self.proc = None
        self.conn = None
        self.spawn()

    def spawn(self) -> None:
        parent, child = self.ctx.Pipe()
        self.proc = self.ctx.Process(target=_worker_main, args=(child,), daemon=True,
                                     name=f"handeye-worker-{self.index}")
        self.proc.start()
        child.close()
        self.conn = parent
        self.batch: list | None = None
        self.cur = 0
        self.deadline: float | None = None
        self.t_start = 0.0
        self.limit = 0.0
        self.started = False
        self.started_at: str | None = None

    @property
    def busy(self) -> bool:
        return self.batch is not None

    @property
    def worker(self) -> str:
        import socket

        return f"{socket.gethostname()}:{self.proc.pid}"

    def assign(self, batch: list) -> None:
        self.batch = batch
        self.cur = 0
        self.started = False
        self.deadline = time.monotonic() + STARTUP_ALLOWANCE
        try:
            if not self.proc.is_alive():
                raise BrokenPipeError("idle worker gone")
            self.conn.send(batch)
        except OSError:  # the idle worker died (OOM killer, ...): start a fresh one
            self.conn.close()
            self.spawn()
            self.batch = batch
            self.deadline = time.monotonic() + STARTUP_ALLOWANCE
            self.conn.send(batch)

    def _read(self, records: list[dict]) -> bool:
        """Handle every available message; False when the pipe broke (worker gone)."""
        from handeye_bench.bench.tasks import utcnow

        while self.busy:
            try:
                if not self.conn.poll():
                    return True
                kind, i, payload = self.conn.recv()
            except (EOFError, OSError):
                return False
            if kind == "start":
                task = self.batch[i]
                self.started = True
                self.t_start = time.monotonic()
                self.started_at = utcnow()
                self.limit = task.kill_after + ((task.time_limit + task.kill_grace) if payload else 0.0)
                self.deadline = self.t_start + self.limit
            else:
                records.append(payload)
                self.cur = i + 1
                self.started = False
                self.deadline = None
                if self.cur >= len(self.batch):
                    self.batch = None
        return True

    def poll(self) -> tuple[list[dict], list]:
        """Read every available message; returns (records, tasks to requeue) and handles a dead worker."""
        records: list[dict] = []
        alive = self._read(records)
        if self.busy and (not alive or not self.proc.is_alive()):
            if alive:  # the process is gone but its last messages may still be in the pipe
                self._read(records)
            if self.busy:
                records.append(self._died())
                return records, self._rest()
        return records, []

    def _rest(self) -> list:
        rest = self.batch[self.cur + 1:] if self.batch else []
        self.proc.join(timeout=5)
        self.conn.close()
        self.spawn()
        return rest

    def _died(self) -> dict:
        from handeye_bench.bench.tasks import failure_record

        self.proc.join(timeout=5)
        why = _signal_name(self.proc.exitcode)
        wall = time.monotonic() - self.t_start if self.started else None
        return failure_record(self.batch[self.cur], "error",
                              f"worker process died ({why}) while running this task",
                              self.worker, self.started_at if self.started else None, wall)

    def expired(self, now: float) -> bool:
        return self.busy and self.deadline is not None and now > self.deadline

    def kill_expired(self) -> tuple[list[dict], list]:
        """Kill the worker past its deadline; the current task becomes a ``time_limit`` record."""
        from handeye_bench.bench.tasks import failure_record

        records: list[dict] = []
        alive = self._read(records)  # it may have finished just in time
        if not self.busy:
            return records, []
        if alive and self.proc.is_alive() and not self.expired(time.monotonic()):
            return records, []
        if not alive or not self.proc.is_alive():
            records.append(self._died())
            return records, self._rest()
        task = self.batch[self.cur]
        worker = self.worker
        self.proc.kill()
        self.proc.join(timeout=5)
        if not self.started:
            wall = STARTUP_ALLOWANCE
            msg = f"worker did not start the task within {STARTUP_ALLOWANCE:.0f} s; killed"
        else:
            wall = time.monotonic() - self.t_start
            msg = (f"killed after {wall:.2f} s: time limit {self.limit:.2f} s "
                   f"(time_limit {task.time_limit:g} s "
                   f"x {task.repeats} repeat(s) + kill_grace {task.kill_grace:g} s"
                   f"{' + warm-up' if self.limit > task.kill_after else ''})")
        records.append(failure_record(task, "time_limit", msg, worker, self.started_at, wall))
        return records, self._rest()

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except OSError:
            pass
        self.proc.join(timeout=2)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join(timeout=2)
        self.conn.close()

    def kill(self) -> None:
        if self.proc is not None and self.proc.is_alive():
            self.proc.kill()
            self.proc.join(timeout=2)


def next_batch(queue: deque, workers: int) -> list:
    """Take the next batch from the queue: about 1/(4·workers) of the remaining cost, ≤ MAX_BATCH tasks."""
    remaining = sum(t.cost for t in queue) if len(queue) < 4000 else len(queue) * queue[0].cost
    budget = max(1.0, min(float(MAX_BATCH), remaining / (4.0 * workers)))
    batch, cost = [], 0.0
    while queue and len(batch) < MAX_BATCH and (not batch or cost + queue[0].cost <= budget):
        t = queue.popleft()
        batch.append(t)
        cost += t.cost
    return batch


Sink = Callable[[list[dict]], None]


def run_process_pool(tasks: list, sink: Sink, workers: int = 2) -> None:
    """Run tasks on ``workers`` isolated processes; every record goes to ``sink`` as it arrives."""
    if not tasks:
        return
    pin_threads()
    ctx = _context()
    queue = deque(tasks)
    slots = [Slot(ctx, k) for k in range(max(1, min(workers, len(tasks))))]
    try:
        while queue or any(s.busy for s in slots):
            for s in slots:
                if not s.busy and queue:
                    s.assign(next_batch(queue, len(slots)))
            busy = [s for s in slots if s.busy]
            now = time.monotonic()
            deadlines = [s.deadline for s in busy if s.deadline is not None]
            timeout = max(0.0, min([REFRESH_S] + [d - now for d in deadlines]))
            waitables = {}
            for s in busy:
                waitables[s.conn] = s
                waitables[s.proc.sentinel] = s
            ready = mpc.wait(list(waitables), timeout=timeout)
            out: list[dict] = []
            for s in {id(waitables[r]): waitables[r] for r in ready}.values():
                recs, rest = s.poll()
                out.extend(recs)
                queue.extendleft(reversed(rest))
            now = time.monotonic()
            for s in slots:
                if s.busy and s.expired(now):
                    recs, rest = s.kill_expired()
                    out.extend(recs)
                    queue.extendleft(reversed(rest))
            if out:
                sink(out)
            else:
                sink([])  # lets the progress display refresh
    except BaseException:
        for s in slots:
            s.kill()
        raise
    for s in slots:
        s.stop()


# --- Dask ----------------------------------------------------------------------------------------------

_ISOLATED: Slot | None = None


def run_batch_isolated(batch: list) -> list[dict]:
    """Dask task: run a batch in this Dask worker's isolated child process, with the same deadlines as the
    process pool (falls back to running in this thread where the worker may not start children)."""
    global _ISOLATED
    if mp.current_process().daemon:
        from handeye_bench.bench.tasks import execute_batch

        return execute_batch(batch)
    if _ISOLATED is None:
        pin_threads()
        _ISOLATED = Slot(_context(), 0)
    slot = _ISOLATED
    queue = deque(batch)
    records: list[dict] = []
    while queue:
        slot.assign(list(queue))
        queue.clear()
        while slot.busy:
            left = REFRESH_S if slot.deadline is None else slot.deadline - time.monotonic()
            timeout = max(0.0, min(REFRESH_S, left))
            mpc.wait([slot.conn, slot.proc.sentinel], timeout=timeout)
            recs, rest = slot.poll()
            records.extend(recs)
            queue.extend(rest)
            if slot.busy and slot.expired(time.monotonic()):
                recs, rest = slot.kill_expired()
                records.extend(recs)
                queue.extend(rest)
    return records


def _dask_batches(tasks: list, workers: int) -> list[list]:
    queue = deque(tasks)
    batches = []
    while queue:
        batches.append(next_batch(queue, max(1, workers) * 2))
    return batches


def run_dask(tasks: list, sink: Sink, workers: int = 2, scheduler: str | None = None) -> dict:
    """Run tasks on Dask; returns {"workers": n, "scheduler": address}."""
    try:
        import dask
        from distributed import Client, LocalCluster, as_completed
    except ImportError as exc:
        raise HandEyeError("--executor dask needs dask.distributed: "
                           "pip install 'handeye-bench[dask]'") from exc
    import logging

    pin_threads()
    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except OSError as exc:
            raise HandEyeError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from exc
    else:
        with dask.config.set({"distributed.worker.daemon": False,
                              "distributed.scheduler.allowed-failures": 0}):
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", silence_logs=logging.ERROR)
        client = Client(cluster)
    try:
        n_workers = len(client.scheduler_info().get("workers", {})) or workers
        if not tasks:
            return {"workers": n_workers, "scheduler": scheduler}
        batches = _dask_batches(tasks, n_workers)
        futures = {client.submit(run_batch_isolated, b, pure=False): b for b in batches}
        for fut in as_completed(list(futures)):
            try:
                sink(fut.result())
            except Exception as exc:  # noqa: BLE001 — a lost Dask worker fails its batch, not the run
                from handeye_bench.bench.tasks import failure_record

                sink([failure_record(t, "error", f"dask batch failed: {type(exc).__name__}: {exc}", "dask")
                      for t in futures[fut]])
        return {"workers": n_workers, "scheduler": scheduler}
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# --- the run --------------------------------------------------------------------------------------------

@dataclass
class RunSummary:
    run_id: str
    n_tasks: int
    n_skipped: int
    n_done: int
    n_failed: int
    wall_s: float
    store: str


class _Progress:
    """rich progress bar with done / failed / ETA; silent when stderr is not a TTY or under CI."""

    def __init__(self, total: int, enabled: bool | None):
        if enabled is None:
            enabled = sys.stderr.isatty() and not os.environ.get("CI")
        self.enabled = enabled and total > 0
        self.done = self.failed = 0
        self.bar = None
        if self.enabled:
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self.bar = Progress(TextColumn("[bold]tasks"), BarColumn(), MofNCompleteColumn(),
                                TextColumn("failed: {task.fields[failed]}"), TimeElapsedColumn(),
                                TextColumn("ETA"), TimeRemainingColumn(),
                                console=Console(stderr=True), transient=False)
            self.bar.start()
            self.task = self.bar.add_task("tasks", total=total, failed=0)

    def update(self, records: list[dict]) -> None:
        self.done += len(records)
        self.failed += sum(1 for r in records if not r.get("ok"))
        if self.bar is not None and records:
            self.bar.update(self.task, advance=len(records), failed=self.failed)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def new_run_id() -> str:
    return time.strftime("%Y%m%dT%H%M%SZ", time.gmtime()) + "-" + uuid.uuid4().hex[:8]


def run(cfg: Config, store_path: str | os.PathLike, workers: int = 2, executor: str = "process",
        scheduler: str | None = None, rerun_failed: bool = False, progress: bool | None = None,
        command: str | None = None, tasks: list | None = None) -> RunSummary:
    """Expand ``cfg`` (every check before any task runs), skip stored tasks, run the rest into the store.
    ``tasks`` replaces the expansion of ``cfg`` (a test set of :mod:`bench.backend_bench`)."""
    import json

    from handeye_bench.bench import env_info
    from handeye_bench.bench.store import Store
    from handeye_bench.bench.tasks import expand, utcnow

    if workers < 1:
        raise HandEyeError(f"--workers must be >= 1, got {workers}")
    if executor not in ("process", "dask"):
        raise HandEyeError(f"unknown executor {executor!r}: use 'process' or 'dask'")
    if scheduler and executor != "dask":
        raise HandEyeError("--scheduler needs --executor dask")
    tasks = expand(cfg) if tasks is None else tasks
    t0 = time.monotonic()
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
        bar = _Progress(len(todo), progress)
        counts = {"done": 0, "failed": 0}

        def sink(records: list[dict]) -> None:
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
        return RunSummary(run_id, len(tasks), len(tasks) - len(todo), counts["done"], counts["failed"],
                          time.monotonic() - t0, str(store_path))
    finally:
        store.close()
