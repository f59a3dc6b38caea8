"""The CVXPY path: the same canonical cone data, modelled in CVXPY with parameters (DPP), any installed
CVXPY solver behind it (registry names ``cvxpy-<solver>``, e.g. ``cvxpy-clarabel``, ``cvxpy-osqp``).

Model (one per *shape*): ``z`` variable (n); parameters ``A`` (sparse, with the data's sparsity pattern),
``b`` (m), ``c`` (n) and, for QPs, ``F`` (n×n) with ``FᵀF = P``; ``ŝ = b − A z``;
``min cᵀz (+ ½‖F z‖²)`` s.t. ``ŝ[zero] = 0``, ``ŝ[nonneg] ≥ 0``, one vectorised ``SOC`` constraint per
run of equal-sized cones, and one ``S ⪰ 0`` per PSD block, S the symmetric matrix of the block's scaled
lower triangle (formulations.psd; its dual, a matrix Z, is returned as svec(Z)). The objective is
written with the factor F because ``quad_form(z, P)`` with a parameter P is not DPP; F comes from an
eigendecomposition of the (n×n, here 8×8 or 12×12) P.

Shapes are keyed on (CVXPY solver, n, m, cone structure, sparsity pattern of A, QP or not): the first
solve of a shape builds the model and lets CVXPY canonicalise it once; later solves of the same shape only
assign parameter values, and CVXPY reuses its compiled problem data (no recompilation). ``compile_s`` is
the model build plus CVXPY's compilation time on the first call, and CVXPY's parameter-substitution time
on later calls; ``setup_s``/``solve_s`` are what the solver reports through CVXPY's ``solver_stats``.

Duals are returned in the canonical order and convention (y ∈ K*, ``c + P z + Aᵀy = 0``): CVXPY's dual of
``ŝ ≥ 0`` and of an ``SOC`` constraint already is that y; the dual of ``ŝ = 0`` has the opposite sign
(CVXPY's Lagrangian adds ``ν·(lhs − rhs)``) and is negated.
"""

from __future__ import annotations

import os
import sys
import threading
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from handeye_bench.formulations.conic import Cones, ConicProblem
from handeye_bench.formulations.psd import full_rows, svec, tri_size

from . import mosek_solver
from .base import Settings, Solution, dist_version
from .cache import BoundedCache, memo
from .cvxopt_solver import refuse_unknown
from .declaration import Accuracy, Backend, OptionNames
from .profiles import native_options

PREFIX = "cvxpy-"
#: Distribution that provides each CVXPY solver (for versions); others show CVXPY's version only.
_DIST = {"CLARABEL": "clarabel", "ECOS": "ecos", "ECOS_BB": "ecos", "SCS": "scs", "OSQP": "osqp",
         "PROXQP": "proxsuite", "HIGHS": "highspy", "SCIPY": "scipy", "MOSEK": "mosek", "GUROBI": "gurobipy",
         "CVXOPT": "cvxopt", "PIQP": "piqp", "DAQP": "daqp", "QOCO": "qoco", "COPT": "coptpy",
         "MOREAU": "moreau"}
#: Routes whose CVXPY interface takes some options as nested tables, not as keyword options:
#: solver → ({table: option names that go into it}, fixed keyword options). CVXPY's MOREAU interface
#: reads tolerances only from ``ipm_settings`` / ``active_set_settings``, and Moreau's algorithm cannot
#: be chosen through it (``solver`` is CVXPY's own keyword), so its ``auto`` may pick the active-set
#: method for a small QP: the absolute tolerance goes to that method's ``primal_tol`` too.
NESTED: dict[str, tuple[dict[str, frozenset[str]], tuple[tuple[str, object], ...]]] = {
    "MOREAU": ({"ipm_settings": frozenset({"tol_feas", "tol_gap_abs", "tol_gap_rel", "tol_ktratio"}),
                "active_set_settings": frozenset({"primal_tol"})}, (("device", "cpu"),)),
}
#: Routes whose answers differ in the last bits from one process to the next for the same input.
#: CVXPY runs ProxQP's dense backend (the one the native proxsuite backend avoids for this reason, see
#: solvers/proxsuite_solver.py), and its sparse one fails to construct with ProxSuite 0.8 through CVXPY:
#: six l2-kron QPs solved in one order gave seven different result hashes over ten processes (measured).
NONDETERMINISTIC = {"PROXQP": "not bit-reproducible: CVXPY runs ProxQP's dense backend, whose answers "
                              "differ in the last bits from one process to the next (the native proxsuite "
                              "backend runs the sparse one)"}
#: CVXPY solvers whose native backend (whose option names the route takes) is not the backend of the same
#: name, lower-cased: ProxQP is the native ``proxsuite``, ECOS_BB the branch-and-bound mode of ``ecos``;
#: SDPA's route takes no native option names (None: not validated with those of ``sdpa``).
NATIVE_BACKEND_OF: dict[str, str | None] = {"PROXQP": "proxsuite", "ECOS_BB": "ecos", "SDPA": None}
#: CVXPY routes that drop an unknown option (Backend.ignores_unknown_options): CVXPY's QOCO, PROXQP, DAQP and
#: SDPA interfaces drop unknown keyword arguments, and so does CVXOPT's GLPK interface behind the GLPK routes.
IGNORES_UNKNOWN: dict[str, str] = {
    s: f"CVXPY's {s} interface drops unknown keyword arguments" for s in ("QOCO", "PROXQP", "DAQP", "SDPA")} | {
    s: "CVXOPT's GLPK interface behind CVXPY drops unknown options" for s in ("GLPK", "GLPK_MI")}
#: What the error record of an unknown option names where it is not the option (Backend.unknown_option_error):
#: CVXPY's SCIPY interface refuses any keyword outside its ``scipy_options`` table and names the table.
UNKNOWN_OPTION_ERROR: dict[str, str] = {"SCIPY": "scipy_options"}
#: What the shared backend battery holds a route to beyond its native backend's tightest options and
#: tight-solve tolerance (which a route inherits: same solver, same names): ``Accuracy`` fields per solver,
#: each measured.
ROUTE_ACCURACY: dict[str, dict[str, object]] = {
    # CVXPY lifts ½‖Fz‖² to w = Fz with P = I; SCS then stalls at its 1e5-iteration cap with z within
    # 1e-9 of Clarabel but ‖Pz + c‖∞ ≈ 3e-8 > 1e-8 (measured on l2-kron, seed 0).
    "SCS": {"qp_check_shortfall": "SCS on CVXPY's lifted QP stops at max_iters with dual residual ~3e-8 > 1e-8"},
    # Moreau 0.4.1 through CVXPY: its `auto` algorithm (CVXPY gives no way to choose IPM) solves the lifted
    # QP in 1 iteration with z within 1e-6 of the KKT point but dual residual ~9e-7 > 1e-8, and t 1.2e-6
    # (relative) from the KKT point (measured on l2-kron, seed 0); the native moreau backend (IPM) passes.
    "MOREAU": {"qp_check_shortfall": "Moreau's auto algorithm on CVXPY's lifted QP leaves dual residual ~9e-7 > 1e-8",
               "qp_tol": 1e-5},
    # HiGHS 1.16's QP solver: "claims optimality, but with ... primal infeasibilities" ~6e-8 > 1e-9 →
    # "Solve error" on l2-dq / l2-screw, noise-free (measured, seed 0).
    "HIGHS": {"qp_noise_free_shortfall": "HiGHS QP reports a solve error at primal feasibility 1e-9"},
    # OSQP (first order) cannot bring the degenerate element-wise LP to 1e-9; it stops at its iteration cap
    # (1e4 by default: primal residual 1.4e-4; with 1e5 iterations still 6.6e-5, objective off by 3e-6).
    "OSQP": {"lp_shortfall": "OSQP (first order) stops at its iteration cap on the degenerate LP at high"},
}
#: Option names of a CVXPY route where they differ from its native backend's (the other routes use the
#: native backend's declared names: CVXPY forwards options to the solver under the same names).
OPTIONS: dict[str, OptionNames] = {
    # DAQP checks its time limit only between iterations, so a solve can overrun it and still say optimal;
    # the native backend records such an overrun as time_limit, which a route cannot: through CVXPY the
    # limit is not sent, and the solve says so ("time_limit ignored").
    "DAQP": OptionNames(("primal_tol", "dual_tol"), (), None, ("iter_limit",)),
    # CVXPY's CVXOPT interface takes an iteration cap (max_iters), but turns CVXOPT's "reached it" into a
    # SolverError it cannot tell from a failure (measured: max_iter=1 gave "error"), so the route declares
    # none: max_iter is ignored and the solve says so. Its own KKT solver ("chol") failed on 2 of 9 SOCPs
    # at ``high`` where its "robust" (LDL) one and native CVXOPT solve them (measured): the tolerance
    # profiles use "robust".
    "CVXOPT": OptionNames(("abstol", "feastol"), ("reltol",), None, (),
                          extra_high=(("kktsolver", "robust"),), extra_low=(("kktsolver", "robust"),)),
    # Moreau's native names (solvers/moreau_solver.py) plus the active-set method's primal_tol (NESTED)
    "MOREAU": OptionNames(("tol_feas", "tol_gap_abs", "primal_tol"), ("tol_gap_rel",), "time_limit", ("max_iter",),
                          extra_high=(("tol_ktratio", 1e-9),), min_rel=1e-16),
}

_dist = dist_version


@memo("backends")
def installed() -> tuple[str, ...]:
    """CVXPY's installed solvers (imports CVXPY; empty when CVXPY is missing)."""
    try:
        import cvxpy
    except ImportError:
        return ()
    names = tuple(cvxpy.installed_solvers())
    if "MOSEK" in names and mosek_solver.unavailable_reason():  # CVXPY lists an unlicensed MOSEK too
        names = tuple(n for n in names if n != "MOSEK")
    return names


@memo("backends")
def classes_for(solver: str) -> frozenset[str]:
    """Problem classes CVXPY sends to ``solver``: zero + nonneg cones ⇒ LP; SOC ⇒ SOCP; PSD ⇒ SDP; a quadratic
    objective (conic interface that takes P, or a QP interface) ⇒ QP. A QP is *not* offered to an SOC
    solver without quadratic objective (ECOS): CVXPY would rewrite it as an SOCP, and ECOS's tolerances
    on that epigraph form left dual residuals of 1e-5 at the ``high`` profile (measured), so such a
    backend refuses QPs like native ECOS does."""
    try:
        from cvxpy.constraints import PSD, SOC, NonNeg, Zero
        from cvxpy.reductions.solvers.defines import SOLVER_MAP_CONIC, SOLVER_MAP_QP
    except ImportError:
        return frozenset()
    try:  # CVXPY ≥ 1.8 (older releases take PSD itself)
        from cvxpy.constraints.psd import SvecPSD
    except ImportError:
        SvecPSD = PSD
    classes: set[str] = set()
    conic = SOLVER_MAP_CONIC.get(solver)
    if conic is not None:
        supported = set(conic.SUPPORTED_CONSTRAINTS)
        if {Zero, NonNeg} <= supported:
            classes.add("LP")
        if SOC in supported:
            classes.add("SOCP")
        if PSD in supported or SvecPSD in supported:
            classes.add("SDP")
        if conic.supports_quad_obj():
            classes.add("QP")
    if solver in SOLVER_MAP_QP:
        classes |= {"LP", "QP"}
    return frozenset(classes)


@dataclass(eq=False)
class _Model:
    """One parametrised CVXPY problem and where its pieces sit in the canonical rows."""

    problem: object
    z: object
    A: object | None
    b: object | None
    c: object
    F: object | None
    zero: object | None
    nonneg: object | None
    socs: list[tuple[object, np.ndarray, np.ndarray]]  # (constraint, head rows, tail rows (k−1, count))
    build_s: float
    psds: list[tuple[object, int, int]] = field(default_factory=list)  # (constraint, first row, side n)
    solves: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock)


_MODELS: BoundedCache[tuple, _Model] = BoundedCache("models")


def _pattern_key(data: ConicProblem, solver: str) -> tuple:
    """Shape key: solver, sizes, cones, A's structure token (derived from A) and whether P is present."""
    return (solver, data.n, data.m, data.cones, data.P is not None, data.structure)


def _soc_runs(cones: Cones) -> list[tuple[int, int, int]]:
    """Runs of consecutive equal-sized SOCs as (first row, size k, count), rows relative to the SOC part."""
    runs: list[tuple[int, int, int]] = []
    row = 0
    for k in cones.soc:
        if runs and runs[-1][1] == k and runs[-1][0] + runs[-1][1] * runs[-1][2] == row:
            runs[-1] = (runs[-1][0], k, runs[-1][2] + 1)
        else:
            runs.append((row, k, 1))
        row += k
    return runs


def _build(data: ConicProblem) -> _Model:
    import cvxpy as cp

    t0 = time.perf_counter()
    n, m = data.n, data.m
    cones = data.cones
    z = cp.Variable(n, name="z")
    c = cp.Parameter(n, name="c")
    objective = c @ z
    F = None
    if data.P is not None:
        F = cp.Parameter((n, n), name="F")
        objective = objective + 0.5 * cp.sum_squares(F @ z)
    A = b = zero = nonneg = None
    socs: list[tuple[object, np.ndarray, np.ndarray]] = []
    psds: list[tuple[object, int, int]] = []
    constraints = []
    if m:
        cols = np.repeat(np.arange(n), np.diff(data.A.indptr))
        A = cp.Parameter((m, n), name="A", sparsity=(data.A.indices.copy(), cols))
        b = cp.Parameter(m, name="b")
        s_hat = b - A @ z
        k0, k1 = cones.zero, cones.zero + cones.nonneg
        if k0:
            zero = s_hat[:k0] == 0
            constraints.append(zero)
        if k1 > k0:
            nonneg = s_hat[k0:k1] >= 0
            constraints.append(nonneg)
        for first, k, count in _soc_runs(cones):
            starts = k1 + first + k * np.arange(count)
            tails = (starts[None, :] + np.arange(1, k)[:, None])  # (k−1, count): column j = cone j
            if k == 1:  # SOC(1) = {t ≥ 0}
                con = s_hat[starts] >= 0
            else:
                con = cp.SOC(s_hat[starts], cp.reshape(s_hat[tails.ravel(order="F")], (k - 1, count),
                                                       order="F"), axis=0)
            constraints.append(con)
            socs.append((con, starts, tails))
        lo = cones.psd_start
        for side in cones.psd:
            S = cp.reshape(_smat_operator(side) @ s_hat[lo:lo + tri_size(side)], (side, side), order="F")
            con = 0.5 * (S + S.T) >> 0  # S is symmetric by construction; CVXPY cannot see that
            constraints.append(con)
            psds.append((con, lo, side))
            lo += tri_size(side)
    problem = cp.Problem(cp.Minimize(objective), constraints)
    return _Model(problem, z, A, b, c, F, zero, nonneg, socs, time.perf_counter() - t0, psds)


@memo("models")
def _smat_operator(n: int) -> sp.csr_matrix:
    """(n², n(n+1)/2) matrix taking a scaled lower triangle to the column-major full symmetric matrix."""
    src, dst, fac = full_rows(n)
    return sp.csr_matrix((fac, (dst, src)), shape=(n * n, tri_size(n)))


def _model(data: ConicProblem, solver: str) -> tuple[_Model, bool]:
    """The cached model of this shape (built on a miss); True when it was just built."""
    key = _pattern_key(data, solver)
    model = _MODELS.get(key)
    if model is not None:
        return model, False
    model = _build(data)
    _MODELS.put(key, model)
    return model, True


def cache_info() -> dict[str, int]:
    """Number of cached models (for tests and diagnostics)."""
    return {"models": len(_MODELS)}


def clear_cache() -> None:
    _MODELS.clear()


def _factor(P: sp.spmatrix) -> np.ndarray:
    """F with FᵀF = P (P symmetric PSD, small n): F = diag(√λ⁺) Vᵀ."""
    lam, V = np.linalg.eigh(P.toarray())
    return np.sqrt(np.clip(lam, 0.0, None))[:, None] * V.T


def _assign(model: _Model, data: ConicProblem) -> None:
    model.c.value = np.asarray(data.c, dtype=float)
    if model.F is not None:
        model.F.value = _factor(data.P)
    if model.A is not None:
        A = data.A
        cols = np.repeat(np.arange(data.n), np.diff(A.indptr))
        model.A.value_sparse = sp.coo_array((A.data, (A.indices, cols)), shape=A.shape)
        model.b.value = np.asarray(data.b, dtype=float)


def _duals(model: _Model, data: ConicProblem) -> np.ndarray | None:
    y = np.zeros(data.m)
    k0, k1 = data.cones.zero, data.cones.zero + data.cones.nonneg
    try:
        if model.zero is not None:
            y[:k0] = -np.asarray(model.zero.dual_value, dtype=float).reshape(-1)
        if model.nonneg is not None:
            y[k0:k1] = np.asarray(model.nonneg.dual_value, dtype=float).reshape(-1)
        for con, heads, tails in model.socs:
            dv = con.dual_value
            if isinstance(dv, (list, tuple)):
                y[heads] = np.asarray(dv[0], dtype=float).reshape(-1)
                y[tails.ravel(order="F")] = np.asarray(dv[1], dtype=float).ravel(order="F")
            else:
                y[heads] = np.asarray(dv, dtype=float).reshape(-1)
        for con, lo, side in model.psds:
            y[lo:lo + tri_size(side)] = svec(np.asarray(con.dual_value, dtype=float))
    except (TypeError, ValueError):  # a solver that returns no duals
        return None
    return y


def _status(raw: str, settings: Settings, wall: float, iters: int | None, cap: int | None) -> str:
    import cvxpy.settings as s

    if raw == s.OPTIMAL:
        return "optimal"
    if raw == s.OPTIMAL_INACCURATE:
        # e.g. SCS stopping at max_iters or time_limit_secs reports "solved (inaccurate)": that is the limit.
        if cap is not None and iters is not None and iters >= cap:
            return "max_iter"
        if settings.time_limit is not None and wall >= settings.time_limit:
            return "time_limit"
        return "inaccurate"
    if raw in (s.INFEASIBLE, s.UNBOUNDED, s.INFEASIBLE_INACCURATE, s.UNBOUNDED_INACCURATE,
               getattr(s, "INFEASIBLE_OR_UNBOUNDED", "infeasible_or_unbounded")):
        return "infeasible"
    if raw == s.USER_LIMIT:
        # CVXPY folds "iteration limit" and "time limit" into one status; tell them apart by what was set.
        if settings.time_limit is not None and (settings.max_iter is None or wall >= settings.time_limit):
            return "time_limit"
        return "max_iter"
    return "error"


@dataclass(frozen=True)
class _Route:
    """The solve of one CVXPY solver (``solver``: CVXPY's name, e.g. "CLARABEL") as a backend."""

    solver: str
    name: str
    options: OptionNames

    def version(self) -> str | None:
        cvx = _dist("cvxpy") or _dist("cvxpy-base")
        if cvx is None or self.solver not in installed():
            return None
        inner = _dist(_DIST[self.solver]) if self.solver in _DIST else None
        return f"cvxpy {cvx}, {self.solver.lower()} {inner}" if inner else f"cvxpy {cvx}"

    def solve(self, data: ConicProblem, settings: Settings) -> Solution:
        t0 = time.perf_counter()
        model, fresh = _model(data, self.solver)
        opts, notes = native_options(self.solver, self.options, settings)
        if self.solver == "CVXOPT":  # CVXPY hands CVXOPT its options, which CVXOPT drops when unknown

            refuse_unknown(opts, "cvxpy-cvxopt", frozenset({"kktsolver"}))
        if self.solver in NESTED:
            tables, fixed = NESTED[self.solver]
            nested = {t: {k: opts.pop(k) for k in list(opts) if k in keys} for t, keys in tables.items()}
            opts = {**dict(fixed), **opts, **{t: v for t, v in nested.items() if v}}
        if not settings.verbose:
            _silence_banner(self.solver)
        with model.lock, warnings.catch_warnings():
            # CVXPY reads the sparse parameter through ``.value`` internally and warns about it.
            warnings.filterwarnings("ignore", message=".*sparse CVXPY expression.*")
            # The status (normalised below) already says "inaccurate"; CVXPY's warning would repeat it.
            warnings.filterwarnings("ignore", message=".*Solution may be inaccurate.*")
            _assign(model, data)
            problem = model.problem
            problem.solve(solver=self.solver, verbose=settings.verbose, warm_start=False, **opts)
            model.solves += 1
            wall = time.perf_counter() - t0
            raw = str(problem.status)
            z = None if model.z.value is None else np.asarray(model.z.value, dtype=float).copy()
            y = _duals(model, data) if z is not None else None
            stats = problem.solver_stats
            compile_s = float(problem.compilation_time or 0.0) + (model.build_s if fresh else 0.0)
            value = problem.value
        objective = float(value) + data.offset if value is not None and np.isfinite(value) else float("nan")
        notes.append("compiled" if fresh else "cached")
        iters = None if stats.num_iters is None else int(stats.num_iters)
        caps = [opts[k] for k in self.options.max_iter if k in opts]
        cap = int(caps[0]) if caps else None
        return Solution(self.name, _status(raw, settings, wall, iters, cap), raw, z, objective, iters,
                        stats.setup_time,
                        stats.solve_time, wall, y=y, s=None if z is None else data.b - data.A @ z,
                        message="; ".join(notes), compile_s=compile_s)




@memo("backends")
def _silence_banner(solver: str) -> None:
    """HiGHS prints a banner to the C-level stdout on the first ``Highs()`` of a process, whatever its
    options, which would corrupt ``--json`` output. Construct that first instance once with fd 1 sent to
    /dev/null; later instances (CVXPY's) print nothing unless asked to."""
    if solver != "HIGHS":
        return
    import highspy

    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def distribution_of(solver: str) -> str | None:
    """The package that provides CVXPY solver ``solver`` (None when not listed)."""
    return _DIST.get(solver.upper())


def route(solver: str, options: OptionNames | None = None, native: Accuracy | None = None) -> Backend:
    """The declaration of CVXPY solver ``solver`` as backend ``cvxpy-<solver>``: the problem classes CVXPY
    sends it (finding them imports CVXPY), ``options`` (the native backend's names; default: :data:`OPTIONS`
    or none), and its accuracy: the tightest options and tight-solve tolerance of ``native`` (its native
    backend's, where it has one) with :data:`ROUTE_ACCURACY` over them."""
    solver = solver.upper()
    r = _Route(solver, PREFIX + solver.lower(), options or OPTIONS.get(solver, OptionNames()))
    inherited = {} if native is None else {"tight_options": native.tight_options, "tight_t_rel": native.tight_t_rel}
    return Backend(name=r.name, problem_classes=classes_for(solver), version=r.version, solve=r.solve,
                   options=r.options, native=False, certifies_infeasibility=False,
                   description=f"{solver} through CVXPY (DPP, compiled once per shape)",
                   nondeterministic=NONDETERMINISTIC.get(solver, ""),
                   ignores_unknown_options=IGNORES_UNKNOWN.get(solver, ""),
                   unknown_option_error=UNKNOWN_OPTION_ERROR.get(solver, ""),
                   accuracy=Accuracy(**(inherited | ROUTE_ACCURACY.get(solver, {}))))
