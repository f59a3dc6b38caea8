"""One verdict per calibration answer: the independent check, the certificate and the ``trusted`` flag.

**The check** (:class:`CheckVerdict`) is the independent re-check of a conic answer
(:mod:`solvers.verify`: residuals recomputed from the data and the backend's primal z and dual y):

- ``passed``: every residual, the dual ones and the duality gap included, is within the profile's
  tolerance;
- ``failed``: one is not; ``reason`` names it with its value and bound (e.g. ``duality gap 3.1e-04 >
  2.0e-06``);
- ``unverified``: nothing proves optimality: the backend returned no dual (only primal feasibility could be
  checked), or the check was switched off (``check=False``);
- ``n/a``: the method solves no conic problem (closed forms, local nonlinear methods; the certificate
  is what verifies a local method).

**The certificate** (:class:`~formulations.result.Certificate`, for the L2 costs of hd, zs, nlp-* and
sdp-*): ``global`` when the cost of the answer is within tolerance of a proven lower bound on the
method's own global minimum, ``not global`` otherwise (a gap above tolerance shows that the bound did not
reach the cost: the answer is not proven global, and with a tight relaxation it is not global; it does not
show that it is a local minimum).

**The rule for ``trusted``** (one flag; :func:`judge` applies it, in this order):

1. no finite answer → not trusted;
2. the answer has a certificate → trusted exactly when it is ``global`` (it bounds the method's own
   global minimum, whichever backend or local solver produced the answer);
3. conic methods (``linf-*``, ``l2-*``, any strategy) → trusted exactly when the check ``passed``; a
   check that is ``unverified`` because the backend returned no dual is trusted only when a second
   backend that returns duals (the default one of the problem class) solved the same problem, passed the
   check and agrees with the objective within the check's tolerance; an active-set solve that did not
   close its gap is not trusted;
4. local methods without a certificate (hd, zs, nlp-* with ``certify=False``, or any local method that
   has none) → not trusted: a local solver may stop at a non-global point, and nothing rules that out;
5. closed forms (``closed-form`` and ``opencv-*`` families) → trusted: the answer is computed in closed
   form, with nothing iterative that could stop early (bad data is the data doctor's and the κ_t
   refusal's job).

``reason`` is one line saying why (not) trusted, for the CLI and ``--json``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from handeye_bench.formulations.result import Certificate, Estimate
from handeye_bench.solvers.verify import SLACK

CheckState = Literal["passed", "failed", "unverified", "n/a"]

#: Method families (``handeye_bench.methods.Method.family``) by how their answers are verified.
CONIC_FAMILIES = ("linf", "l2")
LOCAL_FAMILIES = ("nlp", "nonlinear")
CLOSED_FAMILIES = ("closed-form", "opencv")


@dataclass(frozen=True)
class CheckVerdict:
    """The independent check of one answer: ``state`` (module docstring) and ``reason`` (the residual
    that failed with its value and bound, or why it is unverified; "" when passed); ``confirmed_by``:
    the second backend whose answer agreed, for a backend without duals (else None)."""

    state: CheckState
    reason: str = ""
    confirmed_by: str | None = None

    def as_dict(self) -> dict[str, object]:
        return {"state": self.state, "reason": self.reason, "confirmed_by": self.confirmed_by}


@dataclass(frozen=True)
class Verdict:
    """``check`` (:class:`CheckVerdict`), ``certificate`` ("global" | "not global" | "off" (a certifiable
    method run with certify=False) | "n/a"), ``trusted`` by the rule of the module docstring, and
    ``reason``: one line why."""

    check: CheckVerdict
    certificate: str
    trusted: bool
    reason: str

    def as_dict(self) -> dict[str, object]:
        return {"trusted": self.trusted, "reason": self.reason, "check": self.check.as_dict(),
                "certificate": self.certificate}


def check_state(check: object | None, ran: bool = True) -> CheckVerdict:
    """The :class:`CheckVerdict` of a :class:`solvers.verify.Check` (None: the check did not run;
    ``ran`` False: the method has no conic solve)."""
    if not ran:
        return CheckVerdict("n/a")
    if check is None:
        return CheckVerdict("unverified", "the independent check was switched off (check=False)")
    if not check.success:
        return CheckVerdict("failed", check.reason or "the independent check failed")
    if not check.certified:
        return CheckVerdict("unverified", "the backend returned no dual: only primal feasibility was checked")
    return CheckVerdict("passed")


def judge(est: Estimate, family: str, certificate: Certificate | None, certify_off: bool = False,
          confirmed_by: str | None = None) -> Verdict:
    """The :class:`Verdict` of ``est`` (the answer of a method of ``family``) by the module's rule.

    ``certificate``: the answer's certificate, or None; ``certify_off``: a certifiable local method was
    run with certify=False; ``confirmed_by``: a second backend (with duals) whose check passed and whose
    objective agrees, for a conic answer whose backend returned no dual (see :func:`agrees`)."""
    conic = family in CONIC_FAMILIES
    check = check_state(est.check, ran=conic)
    if check.state == "unverified" and confirmed_by is not None and est.check is not None:
        check = CheckVerdict("unverified", check.reason, confirmed_by)
    cert = "n/a" if certificate is None else ("global" if certificate.is_global else "not global")
    if certificate is None and certify_off:
        cert = "off"
    if not est.ok:  # (ok: a usable status with R and t present and finite)
        return Verdict(check, cert, False, f"no answer: {est.status}{': ' + est.message if est.message else ''}")
    if certificate is not None:
        if certificate.is_global:
            how = "fast KKT test" if certificate.via == "kkt" else f"SDP relaxation on {certificate.solver}"
            among = "" if not np.isfinite(certificate.t_max) else (
                f" among every X with |t| <= {certificate.t_max:.3g} (length unit of the data; the bound is not "
                f"proven for larger translations: docs/mathematics.md §11.4)")
            return Verdict(check, cert, True, f"certified global optimum of {est.method}'s cost ({how}){among}")
        why = ("the relaxation failed its independent check" if not certificate.verified else
               f"cost {certificate.cost:.6g} is {certificate.gap:.3g} above the proven lower bound "
               f"{certificate.lower_bound:.6g} (tolerance {certificate.tolerance:.3g})")
        return Verdict(check, cert, False, f"NOT certified global: {why}")
    if conic:
        if est.active_set is not None and not est.active_set.converged:
            return Verdict(check, cert, False, f"active set did not close its gap (relative gap "
                                               f"{est.active_set.gap_rel:.3g})")
        if check.state == "passed":
            return Verdict(check, cert, True, "independent check passed")
        if check.state == "failed":
            return Verdict(check, cert, False, f"independent check failed: {check.reason}")
        if check.confirmed_by is not None:
            return Verdict(check, cert, True, f"{est.solver} returned no dual; {check.confirmed_by} solved the "
                                              "same problem, passed the check and agrees")
        return Verdict(check, cert, False, f"unverified: {check.reason}")
    if family in LOCAL_FAMILIES:
        if certify_off:
            return Verdict(check, cert, False, "local method, certificate switched off (--no-certify): a local "
                                               "solver may stop at a non-global point")
        return Verdict(check, cert, False, f"local method {est.method} has no certificate: it may stop at a "
                                           "non-global point")
    if family in CLOSED_FAMILIES:
        return Verdict(check, cert, True, "closed form (nothing iterative to verify)")
    return Verdict(check, cert, False, f"no rule vouches for answers of method family {family!r}")


def agrees(objective: float, other: float, check: object) -> bool:
    """Two objectives of the same conic problem agree within the check's gap bound: ``|p − p'| ≤
    10 · (tol.abs + tol.rel · max(|p|, |p'|))`` (:data:`solvers.verify.SLACK` times the tolerance)."""
    tol = check.tolerance
    scale = max(abs(objective), abs(other))
    return bool(np.isfinite(objective) and np.isfinite(other)
                and abs(objective - other) <= SLACK * (tol.abs + tol.rel * scale))
