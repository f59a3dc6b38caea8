"""The canonical QP data in the layout of QP solvers: equalities, one-sided inequalities, a Hessian.

The canonical form (:mod:`formulations.cone`) is ``min ½zᵀPz + cᵀz  s.t.  A z + s = b,  s ∈ K`` with K =
zero rows, then nonnegative rows (then SOC rows, which a QP solver cannot take). So the zero rows are the
equalities ``A_eq z = b_eq`` and the nonnegative rows (``s = b − A z ≥ 0``) the inequalities
``G z ≤ h``. Every QP backend (ProxSuite, OSQP, PIQP, DAQP, HiGHS) solves this split; each then arranges it its own
way (two-sided bounds, a dense matrix, a row-wise model), in its own file.

The duals of all of them are mapped back to the canonical convention ``P z + Aᵀ y + c = 0`` with
``y ≥ 0`` on the nonnegative rows (what :mod:`solvers.verify` checks), in canonical row order
``y = [y_eq; y_ineq]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from handeye_bench.formulations.conic import ConicProblem


@dataclass(frozen=True, eq=False)
class QPParts:
    """``min ½zᵀPz + cᵀz  s.t.  A_eq z = b_eq,  G z ≤ h`` (P full symmetric CSC; A_eq, G CSC)."""

    P: sp.csc_matrix
    c: np.ndarray
    A_eq: sp.csc_matrix
    b_eq: np.ndarray
    G: sp.csc_matrix
    h: np.ndarray

    @property
    def n(self) -> int:
        return len(self.c)

    @property
    def k_eq(self) -> int:
        return len(self.b_eq)

    @property
    def k_ineq(self) -> int:
        return len(self.h)

    def stacked(self) -> tuple[sp.csc_matrix, np.ndarray, np.ndarray]:
        """``(A, l, u)`` of the two-sided form ``l ≤ A z ≤ u`` (equalities first: l = u = b_eq; then
        the inequalities with l = −∞), rows in canonical order."""
        A = sp.vstack([self.A_eq, self.G], format="csc")
        lower = np.concatenate([self.b_eq, np.full(self.k_ineq, -np.inf)])
        upper = np.concatenate([self.b_eq, self.h])
        return A, lower, upper

    def objective(self, z: np.ndarray) -> float:
        return 0.5 * float(z @ (self.P @ z)) + float(self.c @ z)


def qp_parts(data: ConicProblem) -> QPParts:
    """Split canonical QP (or LP) data; raises ValueError on second-order cones (no QP solver takes them)."""
    if data.cones.soc:
        raise ValueError("a QP solver takes no second-order cones")
    n, k0, k1 = data.n, data.cones.zero, data.cones.zero + data.cones.nonneg
    # Every array is a writable copy: the problem's arrays are read-only, and some bindings (DAQP's,
    # PIQP's) refuse read-only buffers.
    A = data.A.tocsr()  # row blocks; CSR slicing costs the rows' nnz only
    b = np.array(data.b, dtype=float)
    P = data.P.copy() if data.P is not None else sp.csc_matrix((n, n))
    return QPParts(P, np.array(data.c, dtype=float), sp.csc_matrix(A[:k0]), b[:k0].copy(),
                   sp.csc_matrix(A[k0:k1]), b[k0:k1].copy())
