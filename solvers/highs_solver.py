"""HiGHS (its QP solver: a primal active-set method, C++) on the canonical QP data through ``highspy``.

HiGHS takes ``min ½xᵀQx + cᵀx  s.t.  r_l ≤ A x ≤ r_u,  x_l ≤ x ≤ x_u`` as a column-wise LP plus the lower
triangle of Q. The canonical equalities are rows with ``r_l = r_u = b_eq``, the nonnegative rows
``−∞ ≤ G x ≤ h`` (:mod:`solvers.qp_layout`); the variables are free. HiGHS's row duals follow its own
sign convention (``Q x + c − Aᵀ y_row = reduced costs``, ≤ 0 on an active upper side when minimising), so
the canonical dual is ``y = −y_row`` in canonical row order.

Options (:mod:`solvers.profiles`; the names are HiGHS's own, set with ``setOptionValue``):
``primal_feasibility_tolerance`` and ``dual_feasibility_tolerance`` take the profile's absolute tolerance,
``time_limit`` (s), the iteration limits (``qp_iteration_limit`` among them), ``qp_regularization_value``
(0 at ``high``), ``output_flag`` (off unless verbose). An unknown option raises. Times: HiGHS's own run
time (``getRunTime``) as the solve time; it reports no separate setup time. No warm start is used.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from handeye_bench.formulations.conic import ConicProblem

from .base import Settings, Solution, dist_version
from .cvxpy_solver import _silence_banner  # the one place that silences HiGHS's banner (no CVXPY import)
from .declaration import Backend, OptionNames
from .profiles import native_options
from .qp_layout import qp_parts

NAME = "highs"
# HiGHS: its QP solver regularises the Hessian by 1e-7 by default, which alone left dual residuals of
# 1e-7 on the L2 problems (measured); ``high`` turns the regularisation off.
OPTIONS = OptionNames(("primal_feasibility_tolerance", "dual_feasibility_tolerance"), (), "time_limit",
                      ("simplex_iteration_limit", "ipm_iteration_limit", "qp_iteration_limit"),
                      extra_high=(("qp_regularization_value", 0.0),), quiet=(("output_flag", False),))

_STATUS = {"kOptimal": "optimal", "kInfeasible": "infeasible", "kUnboundedOrInfeasible": "infeasible",
           "kUnbounded": "infeasible", "kIterationLimit": "max_iter", "kTimeLimit": "time_limit",
           "kSolveError": "error", "kModelError": "error", "kNotset": "error", "kUnknown": "inaccurate"}


def version() -> str | None:
    return dist_version("highspy")


def _model(qp, highspy):
    A, lower, upper = qp.stacked()
    A = sp.csc_matrix(A)
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = qp.n, A.shape[0]
    lp.col_cost_ = qp.c
    lp.col_lower_ = np.full(qp.n, -highspy.kHighsInf)
    lp.col_upper_ = np.full(qp.n, highspy.kHighsInf)
    lp.row_lower_ = np.where(np.isinf(lower), -highspy.kHighsInf, lower)
    lp.row_upper_ = upper
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_, lp.a_matrix_.index_, lp.a_matrix_.value_ = A.indptr, A.indices, A.data
    tri = sp.csc_matrix(sp.tril(qp.P))
    hess = highspy.HighsHessian()
    hess.dim_ = qp.n
    hess.format_ = highspy.HessianFormat.kTriangular
    hess.start_, hess.index_, hess.value_ = tri.indptr, tri.indices, tri.data
    model = highspy.HighsModel()
    model.lp_, model.hessian_ = lp, hess
    return model


def solve(data: ConicProblem, settings: Settings) -> Solution:
    import highspy

    t0 = time.perf_counter()
    qp = qp_parts(data)
    if not settings.verbose:
        _silence_banner("HIGHS")  # its banner comes from the first constructor, before any option
    h = highspy.Highs()
    opts, notes = native_options(NAME, OPTIONS, settings)
    opts.setdefault("output_flag", settings.verbose)
    for key, value in opts.items():
        if h.setOptionValue(key, value) != highspy.HighsStatus.kOk:
            raise ValueError(f"HiGHS rejected option {key}={value!r}")
    h.passModel(_model(qp, highspy))
    t1 = time.perf_counter()
    h.run()
    wall = time.perf_counter() - t0
    raw = str(h.getModelStatus()).split(".")[-1]
    status = _STATUS.get(raw, "error")
    sol = h.getSolution()
    x = np.array(sol.col_value, dtype=float)
    ok = len(x) == qp.n and np.all(np.isfinite(x)) and sol.value_valid
    y = -np.array(sol.row_dual, dtype=float) if sol.dual_valid else None
    info = h.getInfo()
    return Solution(NAME, status, raw, x if ok else None, (qp.objective(x) if ok else float("nan")) + data.offset,
                    int(info.qp_iteration_count), t1 - t0, float(h.getRunTime()), wall,
                    y=y if y is not None and np.all(np.isfinite(y)) else None,
                    s=data.b - data.A @ x if ok else None, message="; ".join(notes))


BACKEND = Backend(
    name=NAME, problem_classes=frozenset({"QP"}), version=version, solve=solve, options=OPTIONS,
    setup_reported=False,  # setup_s is the measured wall of building and passing the model
    certifies_infeasibility=True, distribution="highspy",
    description="HiGHS (active set QP solver, C++), QP")
