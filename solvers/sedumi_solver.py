"""SeDuMi — the solver the paper used — through ``sedumipy`` (an unofficial Python/C port; GPL-2.0, so it
is the optional extra ``[sedumi]`` and never imported unless asked for).

SeDuMi solves the pair (P) ``min c̃ᵀx s.t. Ã x = b̃, x ∈ K`` / (D) ``max b̃ᵀy s.t. c̃ − Ãᵀy ∈ K``. Our
problem ``min cᵀz s.t. b − A z ∈ K`` *is* (D) with ``y := z``, ``Ãᵀ := A``, ``c̃ := b``, ``b̃ := −c``, and
K = {f: zero rows, l: nonnegative rows, q: SOC sizes} in the same order. ``sedumi()`` takes its matrix in
the "At" orientation (length(c̃) × length(b̃)), which is our A itself, so nothing is transposed or copied.
SeDuMi's primal x then satisfies ``Aᵀx = −c``, ``x ∈ K`` — exactly the canonical dual y (``c + Aᵀy = 0``).
Because our problem is SeDuMi's dual, its infeasibility flags swap: ``dinf`` means our problem is
infeasible, ``pinf`` that it is unbounded.

Limits: LP/SOCP only (no quadratic objective); no time limit; SeDuMi's one accuracy parameter ``eps`` gets
the profile's absolute tolerance. ``sedumi()`` returns no timing, so ``solve_s`` is the wall time of the
``sedumi()`` call (which includes its pre/post-processing) and ``setup_s`` is None.
"""

from __future__ import annotations

import time

import numpy as np
from handeye_bench.formulations.conic import Cones, ConicProblem

from .base import Settings, Solution, dist_version
from .cache import memo
from .declaration import Accuracy, Backend, OptionNames
from .profiles import native_options

NAME = "sedumi"
#: SeDuMi: ``eps`` is its one accuracy target (relative, on its own scaled measure); no time limit.
OPTIONS = OptionNames(("eps",), (), None, ("maxiter",))


def version() -> str | None:
    v = dist_version("sedumipy")
    if v is None:
        return None
    try:  # the wheel ships a compiled kernel; a broken one must read as "not importable", not crash later
        import sedumipy  # noqa: F401
    except Exception:  # noqa: BLE001
        return None
    return v


@memo("dims")
def k_of(cones: Cones) -> dict[str, object]:
    """SeDuMi's K structure (cached per cone structure)."""
    return {"f": int(cones.zero), "l": int(cones.nonneg), "q": [int(k) for k in cones.soc]}


def _status(info: dict, max_iter: int) -> str:
    numerr = int(info.get("numerr", 0))
    if int(info.get("iter", 0)) >= max_iter and numerr > 0:  # stopped by maxiter before reaching eps
        return "max_iter"
    if numerr == 2 or (info.get("pinf") and info.get("dinf")):
        return "error"
    if info.get("pinf") or info.get("dinf"):
        return "infeasible"
    return "inaccurate" if int(info.get("numerr", 0)) == 1 else "optimal"


def solve(data: ConicProblem, settings: Settings) -> Solution:
    from sedumipy import sedumi

    t0 = time.perf_counter()
    pars, notes = native_options(NAME, OPTIONS, settings)
    pars.setdefault("fid", 1 if settings.verbose else 0)
    max_iter = int(pars.get("maxiter", 150))  # 150 = SeDuMi's default (checkpars)
    c = np.asarray(data.c, dtype=float)
    t1 = time.perf_counter()
    x, y, info = sedumi(data.A, -c, np.asarray(data.b, dtype=float), dict(k_of(data.cones)), pars)
    t2 = time.perf_counter()
    status = _status(info, max_iter)
    raw = f"numerr={info.get('numerr')} pinf={info.get('pinf')} dinf={info.get('dinf')}"
    if np.iscomplexobj(x) or np.iscomplexobj(y):  # seen on NaN input: the port's linear algebra goes complex
        notes.append("sedumi returned complex values")
        status = "error"
    z = np.real(np.asarray(y)).astype(float).ravel()
    dual = np.real(np.asarray(x)).astype(float).ravel()
    return Solution(NAME, status, raw, z, float(c @ z) + data.offset, int(info.get("iter", 0)), None,
                    t2 - t1, t2 - t0, y=dual, s=np.asarray(data.b, dtype=float) - data.A @ z,
                    message="; ".join(notes))


BACKEND = Backend(
    name=NAME, problem_classes=frozenset({"LP", "SOCP"}), version=version, solve=solve, options=OPTIONS,
    cost="heavy",  # the Python port: ~100× a native interior point per solve
    distribution="sedumipy", description="SeDuMi (the paper's solver) through sedumipy, LP/SOCP",
    ignores_unknown_options="SeDuMi ignores unknown fields of pars (MATLAB-struct semantics)",
    accuracy=Accuracy(tight_options={"eps": 1e-12}))  # within 1e-5 of the reference in t only with 1e-12
