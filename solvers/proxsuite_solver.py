"""ProxSuite's ProxQP (proximal augmented Lagrangian, C++) on the canonical QP data; QP only.

ProxQP solves ``min ½xᵀHx + gᵀx  s.t.  A_eq x = b_eq,  l ≤ C x ≤ u``. From the canonical data
``A z + s = b``: zero-cone rows give ``A_eq = A_zero, b_eq = b_zero``; nonnegative rows
(``s = b − A z ≥ 0``) give ``C = A_nonneg, l = −∞, u = b_nonneg``; ``H = P`` (full symmetric), ``g = c``.
ProxQP's duals satisfy ``H x + g + A_eqᵀ y + Cᵀ z = 0`` with z ≥ 0 on active upper bounds — the canonical
convention, so ``y = [y; z]`` in canonical row order. SOC rows cannot be expressed: SOCPs are refused.

The sparse backend is used for every size: ProxQP 0.8's dense backend returned answers that differ in
the last bits from one process to the next for the same input (two distinct results over repeated runs,
ASLR off and one thread included; measured), which breaks the suite's bit-for-bit reproducibility; the
sparse backend is deterministic and ~30 % slower on these n = 8 or 12 QPs (about 280 vs 200 µs).
``DENSE_MAX_N`` re-enables the dense one up to that n. ProxQP has no time limit. Times are reported by
ProxQP in microseconds and converted to seconds.
"""

from __future__ import annotations

import time

import numpy as np
from handeye_bench.formulations.conic import ConicProblem

from .base import Settings, Solution, dist_version
from .declaration import Backend, OptionNames
from .profiles import native_options
from .qp_layout import qp_parts

NAME = "proxsuite"
OPTIONS = OptionNames(("eps_abs",), ("eps_rel",), None, ("max_iter",))
DENSE_MAX_N = 0

_STATUS = {"PROXQP_SOLVED": "optimal", "PROXQP_MAX_ITER_REACHED": "max_iter",
           "PROXQP_PRIMAL_INFEASIBLE": "infeasible", "PROXQP_DUAL_INFEASIBLE": "infeasible",
           "PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE": "inaccurate", "PROXQP_NOT_RUN": "error"}


def version() -> str | None:
    return dist_version("proxsuite")


def solve(data: ConicProblem, settings: Settings) -> Solution:
    from proxsuite import proxqp

    t0 = time.perf_counter()
    # the shared split (writable copies: ProxQP's binding takes only writable CSC arrays)
    parts = qp_parts(data)
    n, k0, k1 = parts.n, parts.k_eq, parts.k_eq + parts.k_ineq
    dense = n <= DENSE_MAX_N
    if dense:
        H, Aeq, C = parts.P.toarray(), parts.A_eq.toarray(), parts.G.toarray()
        qp = proxqp.dense.QP(n, k0, k1 - k0)
    else:
        H, Aeq, C = parts.P, parts.A_eq, parts.G
        qp = proxqp.sparse.QP(n, k0, k1 - k0)
    opts, notes = native_options(NAME, OPTIONS, settings)
    qp.settings.verbose = settings.verbose
    qp.settings.compute_timings = True
    if settings.tolerance is not None:
        # Also bound the duality gap (ProxQP checks it only on request) so every profile limits r_p, r_d, gap.
        qp.settings.check_duality_gap = True
        qp.settings.eps_duality_gap_abs = settings.tolerance.abs
        qp.settings.eps_duality_gap_rel = settings.tolerance.rel
    for key, value in opts.items():
        if not hasattr(qp.settings, key):
            raise ValueError(f"unknown ProxQP setting {key!r}")
        setattr(qp.settings, key, value)
    qp.init(H, parts.c, Aeq if k0 else None, parts.b_eq if k0 else None,
            C if k1 > k0 else None, np.full(k1 - k0, -np.inf) if k1 > k0 else None,
            parts.h if k1 > k0 else None)
    qp.solve()
    wall = time.perf_counter() - t0
    info, res = qp.results.info, qp.results
    raw = str(info.status).split(".")[-1]
    x = np.array(res.x, dtype=float)
    y = np.concatenate([np.array(res.y, dtype=float).reshape(-1)[:k0],
                        np.array(res.z, dtype=float).reshape(-1)[: k1 - k0]])
    return Solution(NAME, _STATUS.get(raw, "error"), raw, x, parts.objective(x) + data.offset, int(info.iter),
                    float(info.setup_time) * 1e-6, float(info.solve_time) * 1e-6, wall, y=y,
                    s=data.b - data.A @ x, message="; ".join(notes))


BACKEND = Backend(
    name=NAME, problem_classes=frozenset({"QP"}), version=version, solve=solve, options=OPTIONS,
    distribution="proxsuite", description="ProxSuite ProxQP (proximal augmented Lagrangian, C++), QP")
