"""One registry of every hand-eye method, used by ``calibrate``, the benchmark matrix and ``time``.

Conic methods (``linf-*`` SOCPs and ``l2-*`` QPs) are built here from a formulation's blocks and a backend
of :mod:`solvers`; baselines (closed forms, CasADi/Ipopt, OpenCV) come from :func:`baselines.registry`.
Every method maps ``Motions`` to an :class:`formulations.result.Estimate` of X = C_T_E.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from handeye_bench.baselines import registry as baseline_registry
from handeye_bench.formulations import FORMULATIONS, l2_qp, linf_socp
from handeye_bench.formulations.errors import HandEyeError
from handeye_bench.formulations.motions import DEFAULT_MIN_KAPPA, Motions
from handeye_bench.formulations.result import Estimate, failed
from handeye_bench.solvers.base import Settings

from handeye_bench import solvers

FORMULATION_OF = {"kron": "kron", "dq": "dq", "screw": "screw"}


@dataclass(frozen=True)
class MethodOptions:
    """What a caller may set for one method call.

    ``solver`` (backend name; None = the method's default), ``settings`` (profile, time limit, solver
    options), ``formulation`` (options of the formulation's ``build``, e.g. ``refit_t`` for kron),
    ``extra`` (method-specific: ``start``, ``seed``, ``select``, ``threshold``, ``strategy``, ...).
    """

    solver: str | None = None
    settings: Settings = field(default_factory=Settings)
    formulation: Mapping[str, Any] = field(default_factory=dict)
    extra: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Method:
    name: str
    family: str  # "linf" | "l2" | "nlp" | "nonlinear" | "closed-form" | "opencv"
    default_solver: str
    run: Callable[[Motions, MethodOptions], Estimate]
    available: Callable[[], bool]
    formulation: str | None = None
    problem_class: str | None = None  # "SOCP" | "QP" for conic methods
    description: str = ""


def solve_conic(motions: Motions, formulation: str, form: str, opts: MethodOptions,
                method: str) -> Estimate:
    """Formulation blocks → cone data (``form`` = "linf" or "l2") → backend → recovered X.

    ``opts.extra["select"]`` (``batch``/``support``, with ``threshold``) runs Algorithm 1 around the L∞
    solve; ``opts.extra["strategy"] == "active-set"`` solves the L∞ problem by constraint generation.
    """
    if form == "linf" and opts.extra.get("select"):
        from handeye_bench.bench.selection import run_selected

        return run_selected(motions, formulation, opts, method)
    if form == "linf" and opts.extra.get("strategy", "monolithic") == "active-set":
        from handeye_bench.bench.strategies import run_active_set

        return run_active_set(motions, formulation, opts, method)
    if opts.extra.get("strategy", "monolithic") not in ("monolithic", "active-set"):
        raise HandEyeError(f"unknown strategy {opts.extra['strategy']!r}: use 'monolithic' or 'active-set'")
    solver = opts.solver or solvers.default_solver("SOCP" if form == "linf" else "QP")
    t0 = time.perf_counter()
    blocks = FORMULATIONS[formulation](motions, **dict(opts.formulation))
    data = linf_socp(blocks) if form == "linf" else l2_qp(blocks)
    t1 = time.perf_counter()
    sol = solvers.solve(data.conic, solver, opts.settings, check=False)
    if not sol.ok:
        return failed(method, solver, sol.status, sol.message or sol.raw_status, build_s=t1 - t0,
                      solve_s=sol.solver_time_s, total_s=time.perf_counter() - t0)
    R, t = data.recover(sol.z)
    total = time.perf_counter() - t0
    # The independent check verifies the answer; it is not part of data → X, so it runs after the timer.
    sol = solvers.attach_check(data.conic, sol, opts.settings)
    if not sol.ok:
        return failed(method, solver, sol.status, sol.message, build_s=t1 - t0, solve_s=sol.solve_s or 0.0,
                      total_s=total)
    info = {"kept": blocks.kept.tolist(), "raw_status": sol.raw_status, "wall_solver_s": sol.wall_s,
            "setup_s": sol.setup_s, "compile_s": sol.compile_s, "check": sol.check}
    return Estimate(R, t, method, solver, sol.status, objective=sol.objective, iterations=sol.iterations,
                    build_s=t1 - t0, solve_s=sol.solver_time_s,
                    total_s=total, residuals=blocks.residuals(sol.z), info=info)


def _conic(name: str, formulation: str, form: str) -> Method:
    def run(motions: Motions, opts: MethodOptions) -> Estimate:
        return solve_conic(motions, formulation, form, opts, name)

    kind = "SOCP" if form == "linf" else "QP"
    return Method(name, form, solvers.default_solver(kind), run, lambda: True, formulation, kind,
                  f"{'L-infinity' if form == 'linf' else 'least squares'} over the {formulation} blocks ({kind})")


def _from_baseline(b) -> Method:
    def run(motions: Motions, opts: MethodOptions) -> Estimate:
        return b.run(motions, {**dict(opts.extra), "settings": opts.settings, "solver": opts.solver,
                               "formulation": dict(opts.formulation)})

    return Method(b.name, b.family, b.solver, run, b.available, b.formulation, None, b.description)


def _build_registry() -> dict[str, Method]:
    methods: dict[str, Method] = {}
    for form in ("linf", "l2"):
        for short, formulation in (("kron", "kron"), ("dq", "dq"), ("screw", "screw")):
            m = _conic(f"{form}-{short}", formulation, form)
            methods[m.name] = m
    for name, b in baseline_registry().items():
        methods[name] = _from_baseline(b)
    return methods


METHODS: dict[str, Method] = _build_registry()


def get_method(name: str) -> Method:
    if name not in METHODS:
        raise HandEyeError(f"unknown method {name!r}: known methods are {', '.join(METHODS)}")
    return METHODS[name]


def estimate(motions: Motions, method: str, opts: MethodOptions | None = None,
             min_kappa: float = DEFAULT_MIN_KAPPA) -> Estimate:
    """Run one method after refusing degenerate data (spec §9). Raises HandEyeError on bad input."""
    opts = opts or MethodOptions()
    m = get_method(method)
    if not m.available():
        raise HandEyeError(f"method {method!r} is not available here (missing optional dependency)")
    motions.check(min_kappa=min_kappa)
    return m.run(motions, opts)

