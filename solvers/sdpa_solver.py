"""SDPA (primal-dual interior point for SDPs, C++) through ``sdpa-python`` (``sdpap``; optional extra ``[sdpa]``).

SDPAP solves ``min cᵀx  s.t.  A x − b ∈ J,  x ∈ K`` (SeDuMi-style cones). The canonical data maps with x = z
free (``K.f = n``), ``A' = −A``, ``b' = −b`` (so ``A'x − b' = b − A z`` is the canonical slack) and J = the
canonical cones: zero rows as ``J.f``, then ``J.l``, ``J.q`` and ``J.s``. A PSD block of size n is n² rows
for SDPAP (the full matrix, column-major), written from the canonical scaled lower triangle by
:func:`formulations.psd.full_rows`. SDPAP's dual ``max b'ᵀy  s.t.  c − A'ᵀy = 0,  y ∈ J*`` is the canonical
dual ``c + Aᵀy = 0`` with the same y (PSD blocks read back as svec of the dual matrix).

Tolerances: ``epsilonStar`` (relative gap and feasibility of the iterates) gets the profile's absolute
tolerance (SDPA has no absolute target; its default is 1e-7), ``epsilonDash`` the same; no iteration cap
(SDPAP reports no iteration count, and a stop at ``maxIteration`` ends "noINFO" or "pdFEAS" as a failure does,
so the cap could not be reported as such: ``max_iter`` is ignored and the solve says so); no time limit.
SDPA reports its own solve time (``timeinfo``); ``setup_s`` is the conversion. SDPA prints warnings
("Strange behavior ...") from C++ to the standard output; they are sent to /dev/null around the call so that
``--json`` output stays parseable.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np
import scipy.sparse as sp
from handeye_bench.formulations.conic import ConicProblem
from handeye_bench.formulations.psd import full_form

from .base import Settings, Solution, dist_version
from .declaration import Backend, OptionNames
from .profiles import native_options

NAME = "sdpa"
#: SDPA: epsilonStar (relative gap and iterate feasibility) and epsilonDash (feasibility), both relative;
#: it has no absolute target, so both receive the profile's absolute tolerance; no time limit; no iteration cap
#: that could be reported (module doc: sdpa-python 0.2-0.2.3 give max_iter=1 "noINFO" and no iteration count).
OPTIONS = OptionNames(("epsilonStar", "epsilonDash"), (), None, ())

# SDPAP phase values (sdpainfo["phasevalue"])
_STATUS = {"pdOPT": "optimal", "pdFEAS": "inaccurate", "pFEAS": "inaccurate", "dFEAS": "inaccurate",
           "pINF_dFEAS": "infeasible", "pFEAS_dINF": "infeasible", "pdINF": "infeasible",
           "noINFO": "error", "pUNBD": "infeasible", "dUNBD": "infeasible"}


def version() -> str | None:
    return dist_version("sdpa-python")


def _quiet(call):
    """Run ``call()`` with the C-level standard output sent to /dev/null."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            return call()
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def solve(data: ConicProblem, settings: Settings) -> Solution:
    import sdpap

    t0 = time.perf_counter()
    # SDPA's C++ core ends the whole process on NaN/inf data (measured); a ConicProblem never holds any
    # (it refuses non-finite values when built), so SDPA never sees them
    cones = data.cones
    opts, notes = native_options(NAME, OPTIONS, settings)
    unknown = sorted(set(opts) - set(sdpap.param()))  # SDPAP drops names it does not know: refuse them
    if unknown:
        raise ValueError(f"SDPA has no option {unknown[0]!r}")
    opts.setdefault("print", "display" if settings.verbose else "no")
    src, dst, fac, m_full = full_form(0, cones.psd_start, cones.psd)
    perm = sp.csr_matrix((fac, (dst, src)), shape=(m_full, data.m))
    A = -(perm @ data.A.tocsr()).tocsc()
    b = -(perm @ data.b)
    K = sdpap.SymCone(f=data.n)
    J = sdpap.SymCone(f=int(cones.zero), l=int(cones.nonneg), q=tuple(int(k) for k in cones.soc),
                      s=tuple(int(n) for n in cones.psd))
    c = sp.csc_matrix(np.asarray(data.c, dtype=float).reshape(-1, 1))
    t1 = time.perf_counter()

    def call():
        return sdpap.solve(A, sp.csc_matrix(b.reshape(-1, 1)), c, K, J, opts)

    x, y, info, timeinfo, _ = call() if settings.verbose else _quiet(call)
    wall = time.perf_counter() - t0
    raw = str(info.get("phasevalue", "noINFO"))
    status = _STATUS.get(raw, "error")
    iters = info.get("iteration")
    z = np.asarray(x.toarray() if sp.issparse(x) else x, dtype=float).reshape(-1)
    yf = np.asarray(y.toarray() if sp.issparse(y) else y, dtype=float).reshape(-1)
    yc = np.zeros(data.m)
    first = np.unique(src, return_index=True)[1]  # each canonical row's lower-triangle (or only) entry
    yc[src[first]] = yf[dst[first]] / fac[first]
    solve_s = timeinfo.get("sdpa") if isinstance(timeinfo, dict) else None
    return Solution(NAME, status, raw, z, float(data.c @ z) + data.offset,
                    None if iters is None else int(iters), t1 - t0,
                    float(solve_s) if solve_s is not None else None, wall, y=yc, s=data.b - data.A @ z,
                    message="; ".join(notes))


BACKEND = Backend(
    # SDPAP takes LP and SOC cones too, but double-precision SDPA stops near 1e-7 (relative), short of what
    # the LP/SOCP comparison asks at the ``high`` profile (measured: duality gap 3.6e-7 at high on a 4×4
    # SDP); it is registered for the SDPs (the certificates) only.
    name=NAME, problem_classes=frozenset({"SDP"}), version=version, solve=solve, options=OPTIONS,
    setup_reported=False,  # setup_s is the measured conversion to SDPAP's form
    distribution="sdpa-python", description="SDPA primal-dual interior point (C++, sdpa-python; extra [sdpa]), SDP")
