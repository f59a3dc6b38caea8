"""The process-pool executor (``executor="process"``, the default): isolated worker processes on this machine.

``workers`` long-lived worker processes (:mod:`.isolated`: forkserver on Linux, spawn elsewhere, each
single-threaded). The parent sends each worker a *batch* of tasks (batches shrink as the queue drains, so
per-task overhead stays small without losing balance) and enforces every task's deadline: a hang becomes a
``time_limit`` record, a crash an ``error`` record, and the rest of that batch goes back to the queue.
:func:`drive` is the loop over the workers; the Dask executor runs the same loop inside each Dask worker.
"""

from __future__ import annotations

import multiprocessing.connection as mpc
import time
from collections import deque
from collections.abc import Callable

from handeye_bench.bench.executors.isolated import Slot, pin_threads, process_starter

MAX_BATCH = 50
REFRESH_S = 0.25

#: Receives every group of records that arrived together (an empty list: nothing new, time to refresh).
Sink = Callable[[list[dict]], None]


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


def drive(slots: list[Slot], queue: deque, sink: Sink,
          take: Callable[[deque, int], list] = next_batch) -> None:
    """Run every task of ``queue`` on ``slots`` (batches from ``take``), enforcing the deadlines, until the
    queue is empty and every slot idle. Tasks behind a killed or dead worker's task go back to the queue."""
    while queue or any(s.busy for s in slots):
        for s in slots:
            if not s.busy and queue:
                s.assign(take(queue, len(slots)))
        busy = [s for s in slots if s.busy]
        now = time.monotonic()
        deadlines = [s.deadline for s in busy if s.deadline is not None]
        timeout = max(0.0, min([REFRESH_S] + [d - now for d in deadlines]))
        waitables = {w: s for s in busy for w in s.waitables}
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
        sink(out)  # an empty list lets the progress display refresh


def run_process_pool(tasks: list, sink: Sink, workers: int = 2) -> None:
    """Run tasks on ``workers`` isolated processes; every record goes to ``sink`` as it arrives."""
    if not tasks:
        return
    pin_threads()
    start = process_starter()
    slots = [Slot(start, k) for k in range(max(1, min(workers, len(tasks))))]
    try:
        drive(slots, deque(tasks), sink)
    except BaseException:
        for s in slots:
            s.kill()
        raise
    for s in slots:
        s.stop()
