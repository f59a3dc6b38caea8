"""The one bounded cache of :mod:`solvers`, its sizes, and the borrow-style solver reuse built on it.

Every cache in this package is a :class:`BoundedCache` (or :func:`memo`, the same LRU behind a decorator)
with a size from :data:`SIZES`, so eviction is one policy (least recently used) and every bound is named
and justified here:

- per *cone structure* (``dims``, ``cones``, ``soc_runs``): a run uses a handful of N (one structure per N
  and formulation; the active set adds a working-set size per round); 64 keeps them all for a paper run;
- per *sparsity structure* (``row_split``, ``models``): the same count, but an entry holds index arrays
  (O(nnz)) or a compiled CVXPY problem (~MBs), so 32;
- per *Settings* (``options``): a run uses ≤ 3 profiles × a few option sets, per backend; 256;
- kept *solvers* (``solvers``, per thread): a kept solver holds the factorisation workspace of its problem;
  the matrix interleaves at most a few structures per worker (formulations × N), so 8;
- per *name* (``backends``, ``versions``): one entry per registered backend; 128 ≥ every native backend
  plus every CVXPY route.

:func:`borrow` is the one get/drop/keep sequence of solver reuse: it hands out the kept solver for a key (or
None), and on leaving keeps the solver only when the solve ended ``optimal``; an exception or any other
status drops it, so a solver whose update raised is never handed out again.
"""

from __future__ import annotations

import contextlib
import functools
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable, Iterator
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

K = TypeVar("K", bound=Hashable)
V = TypeVar("V")

#: Every cache size of :mod:`solvers` (see the module docstring for why each is what it is).
SIZES: dict[str, int] = {
    "dims": 64,               # ECOS / SCS / SeDuMi cone dictionaries, per Cones
    "cones": 64,              # Clarabel cone lists, per Cones
    "soc_runs": 64,           # runs of equal SOC sizes (independent check, CVXPY model), per Cones
    "check_columns": 32,      # the column of each stored entry of A (independent check), per sparsity structure
    "empty_p": 16,            # Clarabel's empty P, per n
    "row_split": 32,          # zero-cone / cone-row split plans (ECOS, QOCO), per sparsity structure
    "models": 32,             # parametrised CVXPY problems, per shape and CVXPY solver
    "options": 256,           # native option tables, per (backend, Settings)
    "solvers": 8,             # kept solver objects for Settings.reuse, per thread and backend
    "backends": 128,          # backend look-ups, installed versions, CVXPY problem classes, per name
}


class BoundedCache(Generic[K, V]):
    """An LRU of at most ``size`` entries, shared by all threads (locked) or one per thread
    (``per_thread``: for objects that must not be used by two threads at once, such as a solver)."""

    def __init__(self, name: str, per_thread: bool = False) -> None:
        self.name = name
        self.size = SIZES[name]
        self._per_thread = per_thread
        self._local = threading.local()
        self._shared: OrderedDict[K, V] = OrderedDict()
        # a per-thread cache is never touched by two threads: no lock to take on every solve
        self._lock = contextlib.nullcontext() if per_thread else threading.Lock()

    def _entries(self) -> OrderedDict[K, V]:
        if not self._per_thread:
            return self._shared
        entries = getattr(self._local, "entries", None)
        if entries is None:
            entries = self._local.entries = OrderedDict()
        return entries

    def get(self, key: K) -> V | None:
        """The entry for ``key`` (made the most recent), or None. Lock-free: a dict look-up and
        ``move_to_end`` are each atomic, and an entry evicted in between is simply not moved."""
        entries = self._entries()
        value = entries.get(key)
        if value is not None:
            try:
                entries.move_to_end(key)
            except KeyError:
                pass
        return value

    def put(self, key: K, value: V) -> None:
        """Store ``value`` as the most recent entry, evicting the least recent beyond ``size``."""
        with self._lock:
            entries = self._entries()
            entries[key] = value
            entries.move_to_end(key)
            while len(entries) > self.size:
                entries.popitem(last=False)

    def pop(self, key: K) -> V | None:
        with self._lock:
            return self._entries().pop(key, None)

    def get_or_build(self, key: K, build: Callable[[], V]) -> V:
        """The entry for ``key``, built by ``build()`` (outside the lock) and stored on a miss."""
        value = self.get(key)
        if value is None:
            value = build()
            self.put(key, value)
        return value

    def clear(self) -> None:
        with self._lock:
            self._entries().clear()

    def __len__(self) -> int:
        return len(self._entries())


def memo(name: str) -> Callable[[Callable[..., V]], Callable[..., V]]:
    """``functools.lru_cache`` with the size :data:`SIZES` gives ``name`` (hashable arguments only)."""
    return functools.lru_cache(maxsize=SIZES[name])


@dataclass
class Loan:
    """What :func:`borrow` hands out: the kept ``solver`` (None = build one and assign it here), whether it
    was ``reused``, and ``status``, which the caller sets to the solve's normalised status."""

    solver: Any = None
    reused: bool = False
    status: str = "error"


@contextlib.contextmanager
def borrow(cache: BoundedCache, key: Hashable | None) -> Iterator[Loan]:
    """Borrow the solver kept under ``key`` (``key`` None: reuse not allowed, nothing is kept).

    The entry is taken out of the cache for the duration, so a failure cannot leave it behind: on a
    normal exit with ``loan.status == "optimal"`` the solver (the reused one, or the new one the caller
    assigned to ``loan.solver``) is kept again as the most recent entry; on an exception or any other
    status it is dropped (as it is when the caller sets ``loan.solver = None``).
    """
    solver = cache.pop(key) if key is not None else None
    loan = Loan(solver, solver is not None)
    yield loan  # an exception propagates from here: the entry stays out of the cache
    if key is not None and loan.status == "optimal" and loan.solver is not None:
        cache.put(key, loan.solver)
