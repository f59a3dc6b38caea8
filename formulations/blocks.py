"""The one definition of a formulation: per-motion blocks, linear normalisation rows, manifold, recovery.

A formulation (M, Q or S) turns motions into ``Blocks``; every problem form is derived from it: the L∞
SOCP and the L2 QP in :mod:`formulations.cone`, and the exact-constraint L2 NLP in :mod:`baselines`. A
formulation knows nothing of any solver.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np

Manifold = Literal["orthonormal", "unit-dual-quaternion"]


@dataclass(frozen=True, eq=False)
class LinearRows:
    """Rows ``D x (= or ≥) f``; D is (k, n)."""

    D: np.ndarray
    f: np.ndarray

    @classmethod
    def empty(cls, n: int) -> LinearRows:
        """No rows over n variables (one shared object per n: its arrays are empty and read-only)."""
        return _empty_rows(n)

    @property
    def k(self) -> int:
        return len(self.f)


@dataclass(frozen=True, eq=False)
class Blocks:
    """Formulation data on N motions: residual of motion i is ``‖C_i x − d_i‖₂``.

    Attributes:
        name: the registry name of the formulation that built them (``Formulation.name``: ``"kron"``,
            ``"dq"``, ``"screw"``, or a formulation's own); the SDP relaxation
            (:func:`formulations.sdp.formulation_qcqp`) names its problem ``sdp-<name>`` by it, so a formulation
            whose ``build`` reuses another's blocks renames them (``dataclasses.replace(blocks, name=NAME)``).
        C: (N, r, n) blocks. d: (N, r) right-hand sides (zeros for the homogeneous Q and S).
        eq: rows ``D x = f`` (zero cone); ineq: rows ``D x ≥ f`` (nonnegative cone).
        pattern: (r, n) structural non-zeros of every C_i (explicit zeros are not sent to solvers).
        manifold: the exact constraint set the NLP form imposes (RᵀR = I, or |q| = 1 and q·q' = 0).
        kept: indices into the input motions that these blocks use (S drops near-zero rotations).
        recover_fn: x ↦ (R_X, t_X); scale_fn: x ↦ the positive factor residuals are divided by (‖q‖ for
            Q and S so that residuals and thresholds have a fixed meaning, docs/mathematics.md §6; 1 for M).
        prior: the unit quaternion q̂ used by the normalisation, if any.
    """

    name: str
    C: np.ndarray
    d: np.ndarray
    eq: LinearRows
    ineq: LinearRows
    pattern: np.ndarray
    manifold: Manifold
    kept: np.ndarray
    recover_fn: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
    scale_fn: Callable[[np.ndarray], float]
    prior: np.ndarray | None = None

    @property
    def n_motions(self) -> int:
        return self.C.shape[0]

    @property
    def n_vars(self) -> int:
        return self.C.shape[2]

    @property
    def rows(self) -> int:
        return self.C.shape[1]

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """Per-motion residuals ``‖C_i x − d_i‖ / scale(x)`` (vectorised)."""
        x = np.asarray(x, dtype=float)[: self.n_vars]
        r = np.einsum("nij,j->ni", self.C, x) - self.d
        # np.linalg.norm(r, axis=1) is exactly this for real r; its wrapper costs more than the sums here
        return np.sqrt((r * r).sum(axis=1)) / self.scale_fn(x)

    def recover(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(R_X, t_X) from a solution vector (extra trailing entries such as δ are ignored)."""
        return self.recover_fn(np.asarray(x, dtype=float)[: self.n_vars])


@lru_cache(maxsize=32)
def _empty_rows(n: int) -> LinearRows:
    D, f = np.zeros((0, n)), np.zeros(0)
    D.flags.writeable = f.flags.writeable = False
    return LinearRows(D, f)


def zero_rhs(n: int, r: int) -> np.ndarray:
    """The (n, r) zeros of a homogeneous formulation's d (read-only: the blocks keep it as it is)."""
    d = np.zeros((n, r))
    d.flags.writeable = False
    return d


def unit_scale(x: np.ndarray) -> float:
    return 1.0


def quaternion_scale(x: np.ndarray) -> float:
    q = x[:4]
    n = math.sqrt(q.dot(q))  # np.linalg.norm of a real vector, without its wrapper
    return n if n > 0 else 1.0
