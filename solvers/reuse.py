"""Per-thread caches of solver objects for ``Settings.reuse`` (one LRU per backend).

A backend that can take new values on a fixed sparsity structure keeps its solver object here, keyed by
what makes two solves interchangeable (structure, dimensions, options), and updates it for the next solve
of that key instead of building a new one. It does so only where the updated solve is bit-identical to a
fresh one (each backend says when); a failed solve is not kept. Caches are thread-local, since a solver
object must not be shared by threads that solve at the same time.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Hashable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import scipy.sparse as sp
    from handeye_bench.formulations.cone import ConeData

#: Largest problem (non-zeros of A) whose solver is kept: reuse pays where setup is a real share of a
#: small solve, and a kept solver of a large problem would hold tens of MB per entry for little gain.
MAX_NNZ = 200_000


def structure_key(data: ConeData, A: sp.csc_matrix, P: sp.csc_matrix | None) -> tuple:
    """What makes two problems interchangeable for one kept solver, apart from settings: A's sparsity
    (``ConeData.structure`` where the data carry it, else A's shape and index arrays), the cone sizes, and
    the sparsity of P as the backend passes it (None for LP/SOCP)."""
    cones = data.cones
    if data.structure is not None:  # it fixes A's shape and the SOC sizes; not how its k rows split
        shape: object = (data.structure, cones.zero, cones.nonneg)
    else:
        shape = (A.shape, A.indices.tobytes(), A.indptr.tobytes(), cones)
    return shape, None if P is None else (P.indices.tobytes(), P.indptr.tobytes())


class SolverCache:
    """A thread-local LRU of at most ``size`` entries."""

    def __init__(self, size: int = 8) -> None:
        self.size = size
        self._local = threading.local()

    def _entries(self) -> OrderedDict:
        entries = getattr(self._local, "entries", None)
        if entries is None:
            entries = self._local.entries = OrderedDict()
        return entries

    def get(self, key: Hashable):
        """The entry for ``key`` (None if there is none), made the most recent; it stays cached, so the
        caller must :meth:`drop` it if the solve fails. Only for single-threaded use of the entry (the
        cache is per thread)."""
        entries = self._entries()
        entry = entries.get(key)
        if entry is not None:
            entries.move_to_end(key)
        return entry

    def drop(self, key: Hashable) -> None:
        self._entries().pop(key, None)

    def keep(self, key: Hashable, entry: object) -> None:
        """Store ``entry`` as the most recent, evicting the least recent beyond ``size``."""
        entries = self._entries()
        entries[key] = entry
        while len(entries) > self.size:
            entries.popitem(last=False)

    def clear(self) -> None:
        self._entries().clear()

    def __len__(self) -> int:
        return len(self._entries())
