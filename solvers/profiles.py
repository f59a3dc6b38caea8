"""Settings profiles mapped to each backend's own option names (like qpbenchmark's per-solver tables).

A profile (:data:`solvers.base.PROFILES`) is an absolute and a relative tolerance. Each solver spells and
scales its stopping rules differently, so ``OPTIONS`` says, per solver, which native options receive the
absolute tolerance, the relative one, the time limit (s) and the iteration cap. ``native_options`` turns
``Settings`` into that solver's keyword options; ``Settings.options`` are applied last, unchanged, so a
caller can override anything. The ``default`` profile sets no tolerance at all (the solver's defaults).

The same table serves the native backends (keys ``clarabel``, ``ecos``, ...) and the CVXPY path (keys
``CLARABEL``, ``ECOS``, ... — CVXPY forwards these options to the solver under the same names).
"""

from __future__ import annotations

from dataclasses import dataclass

from .base import Settings


@dataclass(frozen=True)
class OptionNames:
    """Native option names of one solver; empty tuple / None = the solver has no such option.

    ``extra_high`` / ``extra_low`` are fixed extra options of the ``high`` / ``low`` profiles (e.g. the
    ratio test of Clarabel); ``quiet`` options are set unless ``Settings.verbose`` (solvers that print
    even when CVXPY's ``verbose`` is off, which would corrupt ``--json`` output).
    """

    abs: tuple[str, ...] = ()
    rel: tuple[str, ...] = ()
    time_limit: str | None = None
    max_iter: tuple[str, ...] = ()
    extra_high: tuple[tuple[str, object], ...] = ()
    extra_low: tuple[tuple[str, object], ...] = ()
    quiet: tuple[tuple[str, object], ...] = ()


_CLARABEL = OptionNames(("tol_feas", "tol_gap_abs"), ("tol_gap_rel",), "time_limit", ("max_iter",),
                        extra_high=(("tol_ktratio", 1e-9),))
# ECOS: feastol is a (scaled) residual bound, abstol/reltol the gap bounds; no time limit.
_ECOS = OptionNames(("feastol", "abstol"), ("reltol",), None, ("max_iters",))
# SCS: eps_abs/eps_rel bound primal, dual residuals and gap (on the unscaled data); its default iteration
# cap (1e5) is kept. The infeasibility tolerance is tightened with the others at ``high``.
_SCS = OptionNames(("eps_abs",), ("eps_rel",), "time_limit_secs", ("max_iters",),
                   extra_high=(("eps_infeas", 1e-12),))
# SeDuMi: ``eps`` is its one accuracy target (relative, on its own scaled measure); no time limit.
_SEDUMI = OptionNames(("eps",), (), None, ("maxiter",))
# QOCO: abstol/reltol bound the residuals and the gap (its defaults 1e-7); no time limit.
_QOCO = OptionNames(("abstol",), ("reltol",), None, ("max_iters",))
_PROXQP = OptionNames(("eps_abs",), ("eps_rel",), None, ("max_iter",))
# PIQP: eps_abs/eps_rel bound primal and dual residuals (the gap too, set by the backend); no time limit.
_PIQP = OptionNames(("eps_abs",), ("eps_rel",), None, ("max_iter",))
# DAQP (active set): primal_tol / dual_tol are absolute; it has no relative tolerance.
_DAQP = OptionNames(("primal_tol", "dual_tol"), (), "time_limit", ("iter_limit",))
_OSQP = OptionNames(("eps_abs",), ("eps_rel",), "time_limit", ("max_iter",),
                    extra_high=(("polishing", True),))
# HiGHS: its QP solver regularises the Hessian by 1e-7 by default, which alone left dual residuals of
# 1e-7 on the L2 problems (measured); ``high`` turns the regularisation off.
_HIGHS = OptionNames(("primal_feasibility_tolerance", "dual_feasibility_tolerance"), (), "time_limit",
                     ("simplex_iteration_limit", "ipm_iteration_limit", "qp_iteration_limit"),
                     extra_high=(("qp_regularization_value", 0.0),), quiet=(("output_flag", False),))

OPTIONS: dict[str, OptionNames] = {
    "clarabel": _CLARABEL,
    "ecos": _ECOS,
    "scs": _SCS,
    "sedumi": _SEDUMI,
    "proxsuite": _PROXQP,
    "qoco": _QOCO,
    "osqp": _OSQP,
    "piqp": _PIQP,
    "daqp": _DAQP,
    "highs": _HIGHS,
    # CVXPY solver names (options go through cvxpy's ``solve(**kwargs)`` to the solver unchanged)
    "CLARABEL": _CLARABEL,
    "ECOS": _ECOS,
    "ECOS_BB": _ECOS,
    "SCS": _SCS,
    "OSQP": _OSQP,
    "PROXQP": _PROXQP,
    "QOCO": _QOCO,
    "HIGHS": _HIGHS,
}

#: Relative tolerances cannot be exactly 0 for some solvers (they divide by it or treat 0 as "unset");
#: the ``high`` profile's rel = 0 is sent as this value there, which is negligible against abs = 1e-9.
_MIN_REL = {"ecos": 1e-14, "ECOS": 1e-14, "ECOS_BB": 1e-14}


def names_for(backend: str) -> OptionNames:
    """The option names of a registered backend (``cvxpy-<x>`` uses CVXPY solver ``X``'s names)."""
    key = backend[len("cvxpy-"):].upper() if backend.startswith("cvxpy-") else backend
    return OPTIONS.get(key, OptionNames())


def native_options(solver: str, settings: Settings) -> tuple[dict[str, object], list[str]]:
    """(options, notes) for ``solver`` under ``settings``; notes list what the solver could not take.

    Memoised per (solver, profile, limits, verbosity, options), since every solve asks; the caller gets
    its own copies to change."""
    skey = settings.cache_key
    if skey is None:  # unhashable option values
        return _native_options(solver, settings)
    key = (solver, skey)
    hit = _MEMO.get(key)
    if hit is None:
        if len(_MEMO) >= 256:
            _MEMO.clear()
        hit = _MEMO[key] = _native_options(solver, settings)
    return dict(hit[0]), list(hit[1])


_MEMO: dict[tuple, tuple[dict[str, object], list[str]]] = {}


def _native_options(solver: str, settings: Settings) -> tuple[dict[str, object], list[str]]:
    names = OPTIONS.get(solver, OptionNames())
    opts: dict[str, object] = {}
    notes: list[str] = []
    tol = settings.tolerance
    if tol is not None:
        for key in names.abs:
            opts[key] = tol.abs
        for key in names.rel:
            opts[key] = max(tol.rel, _MIN_REL.get(solver, 0.0))
        extra = names.extra_high if settings.profile == "high" else names.extra_low
        opts.update(dict(extra))
        if not names.abs and not names.rel:
            notes.append(f"{solver} has no tolerance options; profile {settings.profile!r} not applied")
    if not settings.verbose:
        opts.update(dict(names.quiet))
    if settings.time_limit is not None:
        if names.time_limit:
            opts[names.time_limit] = float(settings.time_limit)
        else:
            notes.append(f"{solver} has no time limit; time_limit ignored")
    if settings.max_iter is not None:
        if names.max_iter:
            opts.update({key: int(settings.max_iter) for key in names.max_iter})
        else:
            notes.append(f"{solver} has no iteration cap; max_iter ignored")
    opts.update(dict(settings.options))
    return opts, notes
