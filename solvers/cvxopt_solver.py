"""CVXOPT (primal-dual interior point, Python/C) on the canonical cone data: ``solvers.conelp`` for LPs,
SOCPs and SDPs, ``solvers.coneqp`` for QPs.

CVXOPT's form is ``min cᵀx (+ ½xᵀPx)  s.t.  G x + s = h,  A x = b,  s ∈ K`` with K = nonneg (``l``) ×
SOCs (``q``) × PSD (``s``), and the Lagrangian convention ``c + P x + Gᵀz + Aᵀy = 0`` — the canonical one.
The mapping: the canonical zero-cone rows become ``A x = b`` (their dual y passes through unchanged), the
other rows ``G, h``. A PSD block of size n is n² rows in CVXOPT (the full matrix, column-major); each
canonical row (i, j) of the scaled lower triangle (formulations.psd) is written, divided by √2 off the
diagonal, into both (i, j) and (j, i), so ``G x`` is the symmetric matrix of the canonical slack. CVXOPT's
PSD dual is the matrix Z, mapped back as svec(Z) (so ``yᵀs = tr(Z S)``, as in the canonical form).

CVXOPT reports no setup or solve time of its own: ``solve_s`` is the measured wall time of the
``conelp``/``coneqp`` call, ``setup_s`` the conversion to CVXOPT matrices. It needs ``rank(A) = p`` and
``rank([G; A]) = n``; data that violate that (a free variable) gives an ``error`` record, not a crash.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from handeye_bench.formulations.conic import ConicProblem
from handeye_bench.formulations.psd import full_form

from .base import Settings, Solution, dist_version
from .declaration import Accuracy, Backend, OptionNames
from .profiles import native_options

NAME = "cvxopt"
#: CVXOPT: abstol/reltol bound the gap, feastol the residuals (its defaults 1e-7, 1e-6, 1e-7); no time limit.
OPTIONS = OptionNames(("abstol", "feastol"), ("reltol",), None, ("maxiters",))

_STATUS = {"optimal": "optimal", "primal infeasible": "infeasible", "dual infeasible": "infeasible",
           "unknown": "inaccurate"}


def version() -> str | None:
    return dist_version("cvxopt")


def _cvx(M: sp.spmatrix):
    import cvxopt

    M = sp.coo_matrix(M)
    return cvxopt.spmatrix(M.data.astype(float), M.row.astype(int).tolist(), M.col.astype(int).tolist(), M.shape)


def _dense(v: np.ndarray):
    import cvxopt

    return cvxopt.matrix(np.asarray(v, dtype=float).reshape(-1, 1))


#: CVXOPT's documented solver options (cvxopt.solvers.options). CVXOPT ignores any other key, so an
#: unknown option is refused here instead of being dropped silently.
KNOWN_OPTIONS = frozenset({"show_progress", "maxiters", "abstol", "reltol", "feastol", "refinement", "kktreg"})


def refuse_unknown(opts: dict, solver: str = "CVXOPT", extra: frozenset = frozenset()) -> None:
    unknown = sorted(set(opts) - KNOWN_OPTIONS - extra)
    if unknown:
        raise ValueError(f"unknown {solver} option(s) {', '.join(map(repr, unknown))} "
                         f"(known: {', '.join(sorted(KNOWN_OPTIONS | extra))})")


def solve(data: ConicProblem, settings: Settings) -> Solution:
    from cvxopt import solvers as cs

    t0 = time.perf_counter()
    cones = data.cones
    opts, notes = native_options(NAME, OPTIONS, settings)
    opts.setdefault("show_progress", settings.verbose)
    refuse_unknown(opts)
    A = data.A.tocsr()
    # canonical non-zero rows → G rows (PSD blocks as full matrices)
    src, dst, fac, n_g = full_form(cones.zero, cones.psd_start, cones.psd)
    G = sp.csr_matrix((n_g, data.n))
    h = np.zeros(n_g)
    if len(src):
        G = sp.diags(fac) @ A[src]
        G = sp.csr_matrix((G.data, G.indices, G.indptr), shape=G.shape)
        perm = sp.csr_matrix((np.ones(len(dst)), (dst, np.arange(len(dst)))), shape=(n_g, len(dst)))
        G = perm @ G
        h = perm @ (fac * data.b[src])
    dims = {"l": int(cones.nonneg), "q": [int(k) for k in cones.soc], "s": [int(n) for n in cones.psd]}
    args = {"G": _cvx(G), "h": _dense(h), "dims": dims}
    if cones.zero:
        args["A"], args["b"] = _cvx(A[:cones.zero]), _dense(data.b[:cones.zero])
    c = _dense(data.c)
    t1 = time.perf_counter()
    if data.P is not None:
        res = cs.coneqp(_cvx(data.P), c, options=opts, **args)
    else:
        res = cs.conelp(c, options=opts, **args)
    t2 = time.perf_counter()
    raw = str(res["status"])
    status = _STATUS.get(raw, "error")
    iters = res.get("iterations")
    if status == "inaccurate" and opts.get("maxiters") is not None and iters is not None \
            and int(iters) >= int(opts["maxiters"]):
        status = "max_iter"
    x = None if res["x"] is None else np.array(res["x"]).reshape(-1)
    y = s = None
    if res["z"] is not None and x is not None:
        zg, sg = np.array(res["z"]).reshape(-1), np.array(res["s"]).reshape(-1)
        y, s = np.zeros(data.m), np.zeros(data.m)
        if cones.zero:
            y[:cones.zero] = np.array(res["y"]).reshape(-1)
        # the first occurrence of each canonical row is its lower-triangle (or linear) row; undo the 1/√2
        first = np.unique(src, return_index=True)[1]
        y[src[first]] = zg[dst[first]] / fac[first]
        s[src[first]] = sg[dst[first]] / fac[first]
    obj = float(data.c @ x) + (0.5 * float(x @ (data.P @ x)) if data.P is not None else 0.0) if x is not None \
        else float("nan")
    return Solution(NAME, status, raw, x, obj + data.offset, None if iters is None else int(iters), t1 - t0,
                    t2 - t1, time.perf_counter() - t0, y=y, s=s, message="; ".join(notes))


BACKEND = Backend(
    name=NAME, problem_classes=frozenset({"LP", "SOCP", "QP", "SDP"}), version=version, solve=solve,
    options=OPTIONS, setup_reported=False,  # setup_s is the measured conversion to CVXOPT matrices
    # monolithic linf-dq (measured, wall per solve): 0.56 s at N = 10³, 16 s at N = 10⁴, so the scaling
    # study's monolithic rows stop at 10³ (its active-set rows run on the whole grid)
    max_monolithic=1000,
    distribution="cvxopt", description="CVXOPT primal-dual interior point (Python/C), LP/SOCP/QP/SDP",
    # tightest = ``high`` (no tight_options): conelp ends in "ValueError: math domain error" below
    # abstol = feastol = 1e-9 on 6 of the battery's 9 SOCPs at 1e-11, and ``high`` leaves t 2.9e-5 (relative)
    # from the reference (dq, seed 0; SeDuMi, comparable, is within 1e-5 only with eps = 1e-12); measured
    accuracy=Accuracy(tight_t_rel=5e-5))
