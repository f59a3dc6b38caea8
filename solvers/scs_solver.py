"""SCS (splitting conic solver, first order, C) on the canonical cone data, which is SCS's own form.

SCS 3 solves ``min ½xᵀPx + cᵀx  s.t.  A x + s = b,  s ∈ K`` with the rows ordered zero (``z``),
nonnegative (``l``), SOC (``q``), PSD (``s``, scaled lower triangle column-major) — the canonical order
— and returns ``y ∈ K*`` with ``P x + Aᵀy + c = 0``, so data and duals pass through unchanged. P is sent
as its upper triangle (SCS's convention), so SCS takes QPs too. SCS reports setup/solve times in
milliseconds; they are converted to seconds here.

Accuracy: SCS is a first-order (ADMM) method. Its ``eps_abs``/``eps_rel`` bound the residuals of the
unscaled problem, so the ``high`` profile (1e-9, 0) is a real target, but reaching it may take many
iterations.

Reuse: SCS can update only b and c of a solved workspace (``SCS.update``); every problem here carries its
data in A, so ``Settings.reuse`` does not apply and each solve sets SCS up afresh.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from handeye_bench.formulations.conic import Cones, ConicProblem

from .base import Settings, Solution, dist_version
from .cache import memo
from .declaration import Accuracy, Backend, OptionNames
from .profiles import native_options

NAME = "scs"
#: SCS: eps_abs/eps_rel bound primal, dual residuals and gap (on the unscaled data); its default iteration
#: cap (1e5) is kept. The infeasibility tolerance is tightened with the others at ``high``.
OPTIONS = OptionNames(("eps_abs",), ("eps_rel",), "time_limit_secs", ("max_iters",),
                      extra_high=(("eps_infeas", 1e-12),))

# SCS status_val (glbopts.h): 1 solved, 2 solved/inaccurate, -1 unbounded, -2 infeasible, -6/-7 their
# inaccurate forms, -3 indeterminate, -4 failure, -5 interrupted, 0 unfinished.
_STATUS = {1: "optimal", 2: "inaccurate", -1: "infeasible", -2: "infeasible", -6: "infeasible",
           -7: "infeasible", -3: "error", -4: "error", -5: "error", 0: "max_iter"}


def version() -> str | None:
    return dist_version("scs")


@memo("dims")
def cone_of(cones: Cones) -> dict[str, object]:
    """SCS's cone dictionary (cached per cone structure)."""
    out: dict[str, object] = {"z": int(cones.zero), "l": int(cones.nonneg), "q": [int(k) for k in cones.soc]}
    if cones.psd:  # SCS's own vectorisation (scaled lower triangle, column-major) is the canonical one
        out["s"] = [int(n) for n in cones.psd]
    return out


def solve(data: ConicProblem, settings: Settings) -> Solution:
    import scs

    t0 = time.perf_counter()
    opts, notes = native_options(NAME, OPTIONS, settings)
    opts.setdefault("verbose", settings.verbose)
    problem = {"A": data.A, "b": data.b, "c": data.c}
    cones = data.cones
    pad = data.m == 0
    if pad:  # SCS needs m ≥ 1: an unconstrained QP (l2-kron) gets one trivial zero-cone row 0ᵀz = 0
        problem["A"], problem["b"] = sp.csc_matrix((1, data.n)), np.zeros(1)
        cones = Cones(zero=1)
    if data.P is not None:
        problem["P"] = sp.triu(data.P, format="csc")
    solver = scs.SCS(problem, cone_of(cones), **opts)
    sol = solver.solve()
    wall = time.perf_counter() - t0
    info = sol["info"]
    code = int(info["status_val"])
    status = _STATUS.get(code, "error")
    raw = str(info["status"])
    max_iters = opts.get("max_iters")
    # SCS reports "solved (inaccurate - reached max_iters)" / "... time_limit_secs" as inaccurate;
    # normalise those to the limit that was hit, so they are not mistaken for a finished solve.
    if code in (0, 2):
        if "time_limit" in raw or "time limit" in raw:
            status = "time_limit"
        elif "max_iters" in raw or (max_iters is not None and int(info["iter"]) >= int(max_iters)):
            status = "max_iter"
    return Solution(NAME, status, raw, np.asarray(sol["x"], dtype=float), float(info["pobj"]) + data.offset,
                    int(info["iter"]), float(info["setup_time"]) * 1e-3, float(info["solve_time"]) * 1e-3,
                    wall, y=np.asarray(sol["y"], dtype=float)[int(pad):],
                    s=np.asarray(sol["s"], dtype=float)[int(pad):],
                    message="; ".join(notes))


BACKEND = Backend(
    name=NAME, problem_classes=frozenset({"LP", "SOCP", "QP", "SDP"}), version=version, solve=solve,
    options=OPTIONS, setup_reported=True,  # setup_s is SCS info["setup_time"]
    max_monolithic=1000,  # first order, slowest monolithic growth in N: the scaling rows stay ≤ ~5 s
    distribution="scs", description="SCS splitting conic solver (first order, C), LP/SOCP/QP/SDP",
    accuracy=Accuracy(tight_options={"eps_abs": 1e-12}))
