"""Certified global optimum of the L2 costs (docs/mathematics.md §11): lower bounds from SDP relaxations, certificates
for the local L2 methods (``hd``, ``zs``, ``nlp-*``), and the ``sdp-*`` methods.

Each local L2 method minimises a QCQP (:mod:`formulations.sdp` for ``nlp-*``, :mod:`baselines.sdp_costs`
for HD and ZS). Its Shor relaxation (:func:`formulations.qcqp.shor`), solved by any backend that takes
SDPs, gives a **lower bound** ℓ on the global minimum. A solver's answer is only approximately feasible,
and a primal value ``p = cᵀz`` whose constraints are off by ε can sit above the true optimum by ε times
the dual (measured: SCS at its default accuracy passed the check with p 4.8e-6 above a feasible cost), so
ℓ comes from the dual: with ``y_z`` the dual of the zero rows ``tr(E_k Z) = b_k`` and
``S = M + Σ_k y_k E_k`` (= smat(c + A_zᵀ y_z)), every feasible Z has ``tr(M Z) ≥ −bᵀy_z + λ_min(S) tr Z``,
so ``ℓ = min(p, −bᵀy_z + min(λ_min(S), 0) · tr Z)``. For the [h; R; t] costs (hd, zs, nlp-kron) t is
eliminated from S by its Schur complement and tr Z_cc = 4 is fixed by the constraints, so ℓ holds for
every feasible Z (rigorous); for the dual-quaternion costs tr Z is taken at the solver's Z, rigorous only
where λ_min(S) ≥ 0 (docs/mathematics.md §11.4; :func:`_dual_bound`). For a point with cost f:

    gap = f − ℓ,   relative_gap = gap / max(|f|, 1e-12),
    global  ⇔  the relaxation's answer passed the independent check (solvers.verify) and
               gap ≤ τ(f) = 10 · (tol.abs + tol.rel · |f|)

with ``tol`` the settings profile's check tolerance (``Settings.check_tolerance``: 1e-7/1e-7 at
``default``, 1e-9/0 at ``high``, 1e-3/1e-3 at ``low``) and 10 the same slack the check allows a solver
(:data:`solvers.verify.SLACK`): the bound is known to that accuracy and no better. The certificate judges
the gap, never the rank of Z (on noise-free dual-quaternion data Z is not rank one although the bound is
exact, docs/mathematics.md §11.1); ``eig_ratio`` = λ₂/λ₁ of Z is reported as a diagnostic only.

``sdp-<m>`` solves the relaxation, reads X from its leading eigenvector, refines it with the matching
local method (``LOCAL_OF``: ``sdp-<f>`` → ``nlp-<f>`` for every formulation of
:data:`formulations.REGISTRY`, ``sdp-hd`` → ``hd``, ``sdp-zs`` → ``zs``) started there, and certifies the
refined point. The relaxations are solved on the default SDP backend
(``solvers.default_solver("SDP")``) unless a backend is named.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from handeye_bench import solvers
from handeye_bench.baselines import registry as baseline_registry
from handeye_bench.baselines.casadi_nlp import DEFAULT_LAMBDA
from handeye_bench.baselines.sdp_costs import hd_qcqp, zs_qcqp
from handeye_bench.formulations import REGISTRY, formulation
from handeye_bench.formulations.cone import HandEyeProblem
from handeye_bench.formulations.errors import HandEyeError
from handeye_bench.formulations.motions import Motions
from handeye_bench.formulations.psd import smat
from handeye_bench.formulations.qcqp import QCQP, shor
from handeye_bench.formulations.result import Certificate, Estimate, failed
from handeye_bench.formulations.sdp import formulation_qcqp
from handeye_bench.kkt import constrained, fixed_trace, kkt_bound, schur
from handeye_bench.options import MethodOptions
from handeye_bench.solvers.base import Settings, Solution
from handeye_bench.solvers.verify import SLACK

# (LOCAL_OF and CERTIFIABLE, computed on access by the module __getattr__, are importable by name too)
__all__ = ["Bound", "Certificate", "certifiable", "certificate_of", "certify", "fast_certificate", "gap_tolerance",
           "judge", "local_of", "lower_bound", "proven_up_to", "relaxation", "run_sdp"]

#: Local methods with a QCQP of their own cost besides the nlp-* of every formulation.
_NONLINEAR = ("hd", "zs")


def local_of() -> dict[str, str]:
    """sdp-* method → the local method that minimises the same cost (and refines the relaxation's X):
    ``sdp-<f>`` → ``nlp-<f>`` for every formulation of :data:`formulations.REGISTRY`, then hd and zs."""
    out = {f"sdp-{f.name}": f"nlp-{f.name}" for f in REGISTRY}
    out.update({f"sdp-{m}": m for m in _NONLINEAR})
    return out


def certifiable() -> tuple[str, ...]:
    """The local L2 methods that can be certified (the values of :func:`local_of`)."""
    return tuple(local_of().values())


def __getattr__(attr: str):
    # LOCAL_OF and CERTIFIABLE follow formulations.REGISTRY (a formulation registered at run time has its
    # sdp-* method and certificate at once), so they are computed on access (PEP 562)
    if attr == "LOCAL_OF":
        return local_of()
    if attr == "CERTIFIABLE":
        return certifiable()
    raise AttributeError(f"module {__name__!r} has no attribute {attr!r}")


def relaxation(local: str, motions: Motions, formulation_options: Mapping[str, Any] | None = None,
               lam: float | None = None) -> QCQP:
    """The QCQP that the local method ``local`` minimises on ``motions`` (``formulation_options``: the
    build options of nlp-*'s formulation; ``lam``: HD's/ZS's λ, 1/length²)."""
    lam = DEFAULT_LAMBDA if lam is None else float(lam)
    if local == "hd":
        return hd_qcqp(motions, lam)
    if local == "zs":
        return zs_qcqp(motions, lam)
    if local.startswith("nlp-") and local in certifiable():
        decl = formulation(local.removeprefix("nlp-"))
        return formulation_qcqp(decl.build(motions, **dict(formulation_options or {})), decl.encode)
    raise HandEyeError(f"method {local!r} has no certificate: certifiable are {', '.join(certifiable())}")


@dataclass(frozen=True, eq=False)
class Bound:
    """A solved relaxation: the lower bound (NaN when the solve failed), the answer and its check."""

    value: float
    solution: Solution
    data: HandEyeProblem
    problem: QCQP
    #: Whether the dual bound holds for every feasible point (:func:`_dual_bound`); when not (the
    #: dual-quaternion costs with λ_min(S̃) < 0) the bound is ``dual_base + λ_min · tr Z`` for the Z of a given
    #: trace, and :func:`proven_up_to` gives the translations a certificate then covers.
    rigorous: bool = True
    dual_base: float = float("nan")
    dual_lambda_min: float = 0.0

    @property
    def verified(self) -> bool:
        return self.solution.verified

    @property
    def Z(self) -> np.ndarray:  # noqa: N802 — the matrix of the relaxation, as in docs/mathematics.md
        return smat(self.solution.z[: self.data.n_x])


def lower_bound(problem: QCQP, solver: str | None = None, settings: Settings | None = None) -> Bound:
    """Solve the Shor relaxation of ``problem`` on ``solver`` (default: :func:`solvers.default_solver` of SDPs; checked
    independently) → :class:`Bound`."""
    settings = settings or Settings()
    data = shor(problem)
    sol = solvers.solve(data.conic, solver or solvers.default_solver("SDP"), settings)
    value, extra = float("nan"), {}
    if sol.ok:
        value = float(data.conic.c @ sol.z)
        if sol.y is not None and np.all(np.isfinite(sol.y)):
            dual, base, lam_min, rigorous = _dual_bound(data.conic, sol.y, smat(sol.z[: data.n_x]), problem)
            value = min(value, dual)
            extra = {"rigorous": rigorous, "dual_base": base, "dual_lambda_min": lam_min}
    return Bound(value, sol, data, problem, **extra)


def _dual_bound(data, y: np.ndarray, Z: np.ndarray, problem: QCQP) -> tuple[float, float, float, bool]:
    """The Lagrangian bound of the zero-row dual y_z (module docstring): for every feasible Z,
    ``tr(M Z) = tr(S Z) − b_zᵀ y_z`` with ``S = smat(c + A_zᵀ y_z)``. The variables no constraint touches
    (t of the [h; R; t] costs) are eliminated from S by its Schur complement S̃ (``tr(SZ) ≥ tr(S̃ Z_cc)``,
    :func:`handeye_bench.kkt.schur`), and where the constraints fix ``tr Z_cc`` (:func:`~handeye_bench.kkt.fixed_trace`:
    4 for h² = 1 and RᵀR = I) the bound ``−b_zᵀ y_z + min(λ_min(S̃), 0) · tr Z_cc`` holds for every feasible
    Z, however large its t block (docs/mathematics.md §11.4). Otherwise (the dual-quaternion costs) tr Z is
    taken at the solver's Z: the bound then holds over the Z with that trace or less (|t| ≤ |t| of the
    solver's point, up to the relaxation), which is rigorous only where λ_min(S) ≥ 0. Returns the bound,
    ``−b_zᵀ y_z``, λ_min(S̃) and whether the bound is rigorous."""
    k = data.cones.zero
    yz = y[:k]
    S = smat(data.c + data.A[:k].T @ yz)
    c = constrained(problem.E)
    lam_min = float(np.linalg.eigvalsh(schur(S, c))[0])
    fixed = fixed_trace(problem.E, problem.b, c)
    trace = float(np.trace(Z)) if fixed is None else fixed
    base = -float(data.b[:k] @ yz)
    return base + min(lam_min, 0.0) * trace, base, lam_min, fixed is not None or lam_min >= 0.0


def proven_up_to(base: float, lambda_min: float, cost: float, tau: float) -> float:
    """For a bound ``base + min(λ_min, 0)·|w|²`` of a dual-quaternion cost (|w|² = 1 + |t|²/4, t in the data's
    length unit): the largest |t| for which the gap ``cost − bound`` stays within the tolerance ``tau``, so a
    certificate proves the answer global among every X with |t| up to it (inf where λ_min ≥ 0; 0 where not
    even t = 0 is covered). λ_min of a global answer is round-off (~1e-15), so this is usually kilometres."""
    if lambda_min >= 0.0:
        return float("inf")
    W = (tau - (cost - base)) / -lambda_min
    return 2.0 * float(np.sqrt(max(W - 1.0, 0.0)))


def gap_tolerance(settings: Settings, cost: float) -> float:
    """τ(f) = 10 · (tol.abs + tol.rel · |f|) of the settings' check tolerance."""
    tol = settings.check_tolerance
    return SLACK * (tol.abs + tol.rel * abs(cost))


def judge(bound: Bound, R: np.ndarray, t: np.ndarray, settings: Settings | None = None) -> Certificate:
    """The certificate of the point X = (R, t) against a solved relaxation."""
    settings = settings or Settings()
    cost = bound.problem.cost_at(R, t)
    gap = cost - bound.value
    tau = gap_tolerance(settings, cost)
    ratio = float("nan")
    if bound.solution.ok:
        lam = np.linalg.eigvalsh(bound.Z)
        ratio = float(lam[-2] / lam[-1]) if lam[-1] > 0 else float("nan")
    ok = bool(bound.verified and np.isfinite(gap) and gap <= tau)
    return Certificate(bound.value, cost, gap, gap / max(abs(cost), 1e-12), ok, bound.solution.solver, tau,
                       bound.verified, ratio, bound.solution.solver_time_s,
                       t_max=float("inf") if bound.rigorous else
                       proven_up_to(bound.dual_base, bound.dual_lambda_min, cost, tau))


def fast_certificate(problem: QCQP, R: np.ndarray, t: np.ndarray, settings: Settings | None = None
                     ) -> Certificate:
    """The certificate of X = (R, t) from its Lagrange multipliers and one smallest-eigenvalue test
    (:func:`handeye_bench.kkt.kkt_bound`; no SDP solved): the same gap rule as :func:`judge`, with the
    multiplier bound as ℓ; ``via`` "kkt", ``verified`` True (the bound holds by weak duality, nothing
    was solved that could fail a check), ``solve_s`` the test's wall time."""
    settings = settings or Settings()
    t0 = time.perf_counter()
    kkt = kkt_bound(problem, problem.lift(R, t))
    cost = problem.cost_at(R, t)
    gap = cost - kkt.value
    tau = gap_tolerance(settings, cost)
    ok = bool(np.isfinite(gap) and gap <= tau)
    return Certificate(kkt.value, cost, gap, gap / max(abs(cost), 1e-12), ok, "kkt", tau, True, float("nan"),
                       time.perf_counter() - t0, via="kkt", kkt_lambda_min=kkt.lambda_min,
                       t_max=float("inf") if kkt.rigorous else proven_up_to(kkt.base, kkt.lambda_min, cost, tau))


def certify(est: Estimate, motions: Motions, method: str, formulation_options: Mapping[str, Any] | None = None,
            lam: float | None = None, solver: str | None = None, settings: Settings | None = None,
            fast: bool = True) -> Certificate:
    """Certificate of a local L2 method's answer ``est`` (``method`` in :data:`CERTIFIABLE`).

    ``fast`` (default): the multiplier test first (:func:`fast_certificate`); the SDP relaxation is solved
    only when that test does not certify the answer (its ``via`` is then "sdp" and ``kkt_lambda_min``
    records the inconclusive test). ``fast=False``: the SDP relaxation always."""
    problem = relaxation(method, motions, formulation_options, lam)
    kkt_lambda_min = None
    if fast:
        quick = fast_certificate(problem, est.R, est.t, settings)
        if quick.is_global:
            return quick
        kkt_lambda_min = quick.kkt_lambda_min
    cert = judge(lower_bound(problem, solver, settings), est.R, est.t, settings)
    return replace(cert, kkt_lambda_min=kkt_lambda_min) if kkt_lambda_min is not None else cert


def certificate_of(est: Estimate, motions: Motions, method: str, opts: MethodOptions) -> Certificate | None:
    """The certificate an answer carries (``sdp-*``), else, when ``opts.certify`` and the answer is
    finite, the certificate of a local L2 method's answer (computed here: verification, not part of data
    → X, so callers run it after their timers); None otherwise."""
    if est.certificate is not None:
        return est.certificate
    if not opts.certify or not est.ok:
        return None
    return certify(est, motions, method, opts.formulation, opts.params.get("lam"), settings=opts.settings)


def run_sdp(name: str, motions: Motions, opts: MethodOptions) -> Estimate:
    """``sdp-<m>``: relaxation → X from Z → refined by the local method from there → certificate.

    ``opts``: validated by :func:`handeye_bench.methods.validate` (no start and no strategy: the relaxation needs
    no start, and the local method is refined from the relaxation's X); ``opts.params`` (the local
    method's Ipopt options, and λ for hd/zs) go to the refinement, ``opts.settings`` to both solves."""
    local = local_of()[name]
    solver = opts.solver or solvers.default_solver("SDP")
    settings = opts.settings
    params = {k: v for k, v in opts.params.items() if v is not None}
    t0 = time.perf_counter()
    problem = relaxation(local, motions, opts.formulation, params.get("lam"))
    t1 = time.perf_counter()
    bound = lower_bound(problem, solver, settings)
    sol = bound.solution
    if not sol.ok:
        return failed(name, solver, sol.status, sol.message or sol.raw_status, build_s=t1 - t0,
                      solve_s=sol.solver_time_s, total_s=time.perf_counter() - t0)
    R0, t_0 = bound.data.recover(sol.z)
    refined = baseline_registry()[local].run(motions, {**params, "start_pose": (R0, t_0), "settings": settings,
                                                      "formulation": dict(opts.formulation)})
    R, t = (refined.R, refined.t) if refined.ok else (R0, t_0)
    cert = judge(bound, R, t, settings)
    total = time.perf_counter() - t0
    message = "" if refined.ok else (f"refinement by {local} failed ({refined.status}): X read from the "
                                     f"relaxation")
    return Estimate(R, t, name, solver, sol.status if refined.ok else "inaccurate",
                    objective=cert.cost, iterations=sol.iterations, build_s=t1 - t0,
                    solve_s=sol.solver_time_s + (refined.solve_s if refined.ok else 0.0), total_s=total,
                    residuals=refined.residuals if refined.ok else None, message=message,
                    raw_status=sol.raw_status, kept=refined.kept if refined.ok else None, check=sol.check,
                    start=f"relaxation ({local})", certificate=cert, relaxation_X=(R0, t_0))
