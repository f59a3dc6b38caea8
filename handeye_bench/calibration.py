"""Poses → X: the one calibration call behind ``handeye_bench.calibrate`` and ``handeye-bench calibrate``.

:func:`calibrate` takes absolute poses in OpenCV's meaning (``hand`` = gripper2base, ``eye`` =
target2cam; (N, 4, 4), metres), validates the options (:func:`handeye_bench.methods.parse`) and the poses,
forms the motions, refuses degenerate data (κ_t) and runs one method. It returns a :class:`Calibration`
whose ``X`` is the user-facing pose: eye-in-hand, the camera in the end-effector frame (cam2gripper);
eye-to-hand, the camera in the robot base frame (and ``target_in_hand``, the target in the end-effector
frame). Every bad input raises one :class:`~formulations.errors.HandEyeError` line; a solver that fails
gives a Calibration with ``ok`` False and the reason in ``message``.

Every answer carries one verdict (:mod:`handeye_bench.verdict`: the independent check, the certificate
and ``trusted`` by its written rule), the per-motion residuals in degrees and millimetres
(``motion_errors``) and, unless ``bootstrap=0``, the 95 % intervals of X (:mod:`handeye_bench.uncertainty`).
The local L2 methods (hd, zs, nlp-*) certify their answer by default (``certify=False`` turns it off).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from handeye_bench import solvers
from handeye_bench.certify import certifiable, certificate_of
from handeye_bench.doctor import refuse_mistakes
from handeye_bench.doctor_fixes import PoseFixes
from handeye_bench.formulations import REGISTRY as FORMULATIONS
from handeye_bench.formulations import formulation as formulation_of
from handeye_bench.formulations.errors import HandEyeError, warn_user
from handeye_bench.formulations.geometry import invert_transform, make_transform
from handeye_bench.formulations.motions import DEFAULT_MIN_KAPPA, motions_from_poses
from handeye_bench.formulations.result import Certificate, Estimate
from handeye_bench.formulations.status import usable
from handeye_bench.methods import estimate, get_method, parse, user_residuals
from handeye_bench.options import MethodOptions, ValidOptions
from handeye_bench.options import min_kappa as check_min_kappa
from handeye_bench.pose_files import MIN_POSES, UNIT_TOL, _check_transforms
from handeye_bench.pose_files import load_poses as load_pose_file
from handeye_bench.uncertainty import (
    DEFAULT_BOOTSTRAP,
    DEFAULT_BOOTSTRAP_SEED,
    Uncertainty,
    bootstrap,
    enlarged,
    l2_companion,
)
from handeye_bench.verdict import CONIC_FAMILIES, Verdict, agrees, judge

SETUPS = ("eye-in-hand", "eye-to-hand")
PAIRS = ("consecutive", "all")


@dataclass(frozen=True)
class Timings:
    """Seconds: ``build_s`` problem construction, ``solve_s`` the solver's own time, ``total_s`` data → X
    (as the method measures it), ``check_s`` the independent re-check, ``certify_s`` the certificate,
    ``bootstrap_s`` the bootstrap of the uncertainty (each None when it did not run; none of them is part
    of ``total_s``)."""

    build_s: float
    solve_s: float
    total_s: float
    check_s: float | None = None
    certify_s: float | None = None
    bootstrap_s: float | None = None

    def as_dict(self) -> dict[str, float]:
        d = {"build_s": self.build_s, "solve_s": self.solve_s, "total_s": self.total_s}
        for k in ("check_s", "certify_s", "bootstrap_s"):
            if getattr(self, k) is not None:
                d[k] = getattr(self, k)
        return d


@dataclass(frozen=True, eq=False)
class MotionErrors:
    """Per-motion residuals of an answer in user units: the measured eye motion A_i against the one X
    predicts, ``Â_i = X B_i X⁻¹``. ``rotation_deg`` (N,): geodesic angle between R_Ai and R̂_Ai (degrees);
    ``translation_mm`` (N,): ‖t_Ai − t̂_Ai‖ (millimetres for poses in metres; in the camera frame of the
    motion's first pose); ``poses`` (N, 2): the pose indices (i, j) each motion was formed from."""

    rotation_deg: np.ndarray
    translation_mm: np.ndarray
    poses: np.ndarray | None

    def as_dict(self) -> dict[str, object]:
        """The ``--json`` form (``motion_residuals``)."""
        return {"rotation_deg": [float(v) for v in self.rotation_deg],
                "translation_mm": [float(v) for v in self.translation_mm],
                "poses": None if self.poses is None else [[int(i), int(j)] for i, j in self.poses]}


@dataclass(frozen=True, eq=False)
class Calibration:
    """The answer of one calibration (see the module docstring for the meaning of ``X``).

    ``objective`` is the method's own objective (None for closed forms); ``residuals`` the per-motion
    residuals of the method's formulation (formulation Q at X for methods without one); ``kappa`` κ_t
    of the motions (axis spread, 0 = all rotation axes parallel). Optional fields are None where they do
    not apply: ``target_in_hand`` (eye-to-hand), ``kept`` / ``removed`` (motion indices; selection),
    ``lower_bound`` / ``upper_bound`` (active set), ``certificate`` (the global-optimality
    :class:`~formulations.result.Certificate`: always for ``sdp-*``, with ``certify=True`` for hd, zs and
    nlp-*). ``estimate`` is the method's raw :class:`~formulations.result.Estimate` of
    X⁻¹ = C_T_E (the frame convention of the formulations).

    ``verdict`` (:class:`~handeye_bench.verdict.Verdict`): the independent check, the certificate state and
    ``trusted`` by the rule of :mod:`handeye_bench.verdict` (also as the properties ``trusted`` and
    ``check``); ``motion_errors`` (:class:`MotionErrors`): per-motion residuals in degrees and mm;
    ``uncertainty`` (:class:`~handeye_bench.uncertainty.Uncertainty`): the 95 % intervals of X from the
    bootstrap (None with ``bootstrap=0`` or without an answer).
    """

    X: np.ndarray
    method: str
    solver: str
    status: str
    objective: float | None
    residuals: np.ndarray
    kappa: float
    timings: Timings
    setup: str
    n_motions: int
    iterations: int | None = None
    message: str = ""
    target_in_hand: np.ndarray | None = None
    kept: np.ndarray | None = None
    removed: np.ndarray | None = None
    lower_bound: float | None = None
    upper_bound: float | None = None
    certificate: Certificate | None = None
    estimate: Estimate | None = None
    verdict: Verdict | None = None
    motion_errors: MotionErrors | None = None
    uncertainty: Uncertainty | None = None

    @property
    def ok(self) -> bool:
        """A usable answer (the one meaning of ``ok``: :func:`formulations.status.usable`); whether it
        can be trusted is :attr:`trusted`."""
        return usable(self.status, self.X)

    @property
    def trusted(self) -> bool:
        """The answer can be vouched for (:mod:`handeye_bench.verdict` states the rule)."""
        return self.verdict is not None and self.verdict.trusted

    @property
    def check(self):
        """The independent check's :class:`~handeye_bench.verdict.CheckVerdict` (None without a verdict)."""
        return None if self.verdict is None else self.verdict.check


def check_poses(hand: Any, eye: Any) -> tuple[np.ndarray, np.ndarray]:
    """``hand`` and ``eye`` as float (N, 4, 4) arrays of rigid transforms, N ≥ 3; raises HandEyeError
    naming the array and the pose index of the first bad pose (the checks of the pose-file loaders, to
    the same tolerance; one vectorised pass over both arrays when all is well)."""
    hand, eye, _ = _checked_poses(hand, eye)
    return hand, eye


def _checked_poses(hand: Any, eye: Any) -> tuple[np.ndarray, np.ndarray, float]:
    """:func:`check_poses`, and an upper bound it measured of max |RᵀR − I| over the rotations of both
    arrays (the largest deviation of any checked entry)."""
    out = []
    for what, T in (("hand", hand), ("eye", eye)):
        try:
            if type(T) is not np.ndarray or T.dtype != np.float64:  # (np.asarray costs ~1 µs even then)
                T = np.asarray(T, dtype=float)
        except (TypeError, ValueError):
            raise HandEyeError(f"{what} poses must be an (N, 4, 4) array of numbers") from None
        if T.ndim != 3 or T.shape[1:] != (4, 4):
            raise HandEyeError(f"{what} poses must be an (N, 4, 4) array, got shape {T.shape}")
        out.append(T)
    hand, eye = out
    if len(hand) != len(eye):
        raise HandEyeError(f"hand and eye must hold the same number of poses, got {len(hand)} and {len(eye)}")
    if len(hand) < MIN_POSES:
        raise HandEyeError(f"only {len(hand)} pose(s); at least {MIN_POSES} are needed (2 motions)")
    T = np.concatenate([hand, eye])
    R = T[:, :3, :3]
    with np.errstate(invalid="ignore"):
        # One array of every deviation that must stay within UNIT_TOL: RᵀR − I, the last row − (0, 0, 0, 1),
        # and t·0 (0 for a finite translation, NaN for inf or NaN), so one max decides all three checks (a NaN
        # anywhere fails the comparison).
        dev = np.concatenate([np.matmul(R.transpose(0, 2, 1), R).reshape(-1, 9), T[:, 3, :], T[:, :3, 3] * 0.0],
                             axis=1)
        err = float(np.abs(dev - _REFERENCE).max())
        ok = err <= UNIT_TOL and np.linalg.det(R).min() > 0
    if not ok:  # find and name the first bad pose, with the loaders' messages
        _check_transforms("hand poses", hand, "hand", range(len(hand)))
        _check_transforms("eye poses", eye, "eye", range(len(eye)))
    return hand, eye, err


_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])
#: What each row of the deviation array of _checked_poses should be: vec(I), (0, 0, 0, 1), (0, 0, 0).
_REFERENCE = np.concatenate([np.eye(3).reshape(9), _LAST_ROW, np.zeros(3)])


def options_for(method: str, solver: str | None = None, profile: str = "default", check: bool = True,
                **options: Any) -> MethodOptions:
    """MethodOptions of ``method`` from the API's keyword options: ``time_limit``, ``strategy``,
    ``select``, ``threshold``, ``start``, ``seed``, ``certify`` (hd, zs, nlp-*), the formulation's build
    options (by name, e.g. ``refit_t`` for kron) and the method's own options (e.g. ``max_iter``)."""
    m = get_method(method)
    names = [s.name for s in formulation_of(m.formulation).options] if m.formulation else []
    form = {k: options.pop(k) for k in list(options) if k in names}
    own = [s.name for s in m.params]
    for k in options:
        if k not in own and k not in GENERAL_OPTIONS:
            takes = ", ".join(names + own) or "none"
            raise HandEyeError(f"option {k!r} does not apply to method {method!r} (its options: {takes})")
    return parse(method, solver=solver, profile=profile, verify=check, formulation=form, **options)


#: Keyword options of :func:`options_for` that every method understands (validated by handeye_bench.methods.parse);
#: the CLI gives each by a flag of its own (``time_limit`` as ``--time-limit``), not by ``--option``.
GENERAL_OPTIONS = ("time_limit", "strategy", "select", "threshold", "start", "seed", "certify")


@dataclass(frozen=True)
class Request:
    """A validated calibration request: method, typed options, setup, pairing, κ_t threshold, the
    bootstrap's resamples (0 = off) and seed, and whether a certifiable method runs with its certificate
    switched off (``certify_off``)."""

    method: str
    options: ValidOptions
    setup: str = "eye-in-hand"
    pairs: str = "consecutive"
    min_kappa: float = DEFAULT_MIN_KAPPA
    bootstrap: int = DEFAULT_BOOTSTRAP
    bootstrap_seed: int = DEFAULT_BOOTSTRAP_SEED
    certify_off: bool = False


def request(*, setup: str = "eye-in-hand", method: str = "linf-dq", solver: str | None = None,
            profile: str = "default", check: bool = True, pairs: str = "consecutive",
            min_kappa: float = DEFAULT_MIN_KAPPA, **options: Any) -> Request:
    """Validate everything but the poses (the arguments of :func:`calibrate`); raises HandEyeError. The same
    arguments give the same validated Request, parsed once (:func:`_parsed`; ~50 µs a parse)."""
    items = tuple([(k, type(v), v) for k, v in sorted(options.items())])  # with the types: 1 is not True
    args = (setup, method, solver, profile, check, pairs, min_kappa)
    try:
        hash((args, items))
    except TypeError:  # an unhashable value (e.g. an array prior): parse afresh
        return _request(*args, options)
    return _parsed(*args, items, _registries())


@lru_cache(maxsize=64, typed=True)
def _parsed(setup: str, method: str, solver: str | None, profile: str, check: bool, pairs: str, min_kappa: float,
            items: tuple, registries: tuple) -> Request:
    """:func:`_request`, cached per arguments (typed: 1 is not True, nor 0.05 a str subclass) and registries
    (the oldest dropped first beyond the bound); a bad request raises and is never stored."""
    return _request(setup, method, solver, profile, check, pairs, min_kappa, {k: v for k, _, v in items})


def _request(setup: str, method: str, solver: str | None, profile: str, check: bool, pairs: str,
             min_kappa: float, options: dict[str, Any]) -> Request:
    if setup not in SETUPS:
        raise HandEyeError(f"setup (--setup): unknown setup {setup!r}: use 'eye-in-hand' or 'eye-to-hand'")
    if pairs not in PAIRS:
        raise HandEyeError(f"pairs (--pairs): unknown pairing {pairs!r}: use 'consecutive' or 'all'")
    kappa_min = check_min_kappa(min_kappa)
    options = dict(options)
    resamples = _count("bootstrap (--bootstrap)", options.pop("bootstrap", DEFAULT_BOOTSTRAP))
    boot_seed = _count("bootstrap_seed (--bootstrap-seed)", options.pop("bootstrap_seed", DEFAULT_BOOTSTRAP_SEED))
    # the local L2 methods certify by default; certify=False switches that off (and the verdict says so)
    certify = options.pop("certify", None)
    local = method in certifiable() and not method.startswith("sdp-")
    if certify is None:
        certify = local
    opts = options_for(method, solver, profile, check, certify=certify, **options)
    return Request(method, opts, setup, pairs, kappa_min, resamples, boot_seed,
                   certify_off=local and certify is False)


def _count(what: str, value: Any) -> int:
    """A whole number >= 0 (``bootstrap``, ``bootstrap_seed``)."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
        raise HandEyeError(f"{what} must be a whole number >= 0, got {value!r}")
    return int(value)


def _registries() -> tuple:
    """What a parsed request depends on besides its arguments: the registered formulations and backends
    (either may change at run time)."""
    return tuple(map(id, FORMULATIONS)), tuple(map(id, solvers.BACKENDS))


def run(req: Request, hand: Any, eye: Any, doctor: bool = True, quaternions: bool = True) -> Calibration:
    """Calibrate the poses ``hand``, ``eye`` under a validated :class:`Request`. ``doctor``: refuse data with a
    mistake (:func:`handeye_bench.doctor.refuse_mistakes`; ``quaternions``: the rotations may come from
    quaternions, so their component order is checked too)."""
    hand, eye, rotation_error = _checked_poses(hand, eye)
    motions = motions_from_poses(hand, eye, req.setup, req.pairs)
    if doctor:
        diagnosis = refuse_mistakes(hand, eye, req.setup, motions, req.min_kappa, quaternions, rotation_error)
        for f in diagnosis.findings if diagnosis is not None else ():
            if f.severity == "warning":  # (the CLI prints each as one "warning:" line)
                warn_user(f"data doctor: {f.code}: {f.message}")
    est = estimate(motions, req.method, req.options, min_kappa=req.min_kappa)
    return _answer(req, est, motions, hand, eye)


def _answer(req: Request, est: Estimate, motions, hand: np.ndarray, eye: np.ndarray) -> Calibration:
    """The :class:`Calibration` of the method's estimate: X in the user's frame, the certificate, the
    verdict, the per-motion residuals and the bootstrap (each after the method's own timers: they verify
    or qualify the answer, they are not part of data → X)."""
    t0 = time.perf_counter()
    cert = certificate_of(est, motions, req.method, req.options)
    certify_s = time.perf_counter() - t0 if cert is not None and est.certificate is None else None
    ok = est.ok  # (once: each look-up tests R and t for finiteness again)
    verdict = _verdict(req, est, cert, motions, ok)
    # X = C_T_E; users get cam2gripper, or base_T_cam for eye-to-hand
    X_user = invert_transform(make_transform(est.R, est.t))
    target = None
    if req.setup == "eye-to-hand" and ok:
        # ee_T_target = (base_T_ee)⁻¹ base_T_cam cam_T_target, one per sample, averaged.
        target = _mean_transform(invert_transform(hand) @ X_user @ eye)
    residuals = user_residuals(est, motions) if ok else np.full(motions.n, np.nan)
    errors = motion_errors(est, motions) if ok else None
    unc, boot_s = None, None
    if ok and req.bootstrap:
        t1 = time.perf_counter()
        unc = _bootstrap(req, motions, X_user)
        boot_s = time.perf_counter() - t1
    for a in (X_user, residuals, target):  # a frozen result: its arrays are read-only too
        if a is not None:
            a.flags.writeable = False
    return Calibration(
        X=X_user, method=est.method, solver=est.solver, status=est.status,
        objective=float(est.objective) if math.isfinite(est.objective) else None, residuals=residuals,
        kappa=float(motions.kappa),
        timings=Timings(est.build_s, est.solve_s, est.total_s, est.check_s, certify_s, boot_s),
        setup=req.setup, n_motions=motions.n, iterations=est.iterations, message=est.message,
        target_in_hand=target, kept=est.kept, removed=est.removed, lower_bound=est.lower_bound,
        upper_bound=est.upper_bound, certificate=cert, estimate=est, verdict=verdict, motion_errors=errors,
        uncertainty=unc)


def _verdict(req: Request, est: Estimate, cert: Certificate | None, motions, ok: bool) -> Verdict:
    """The verdict of ``est`` (``ok``: ``est.ok``); for a conic answer whose backend returned no dual, the same
    problem is solved again on the default backend of its class (which returns duals) to confirm it (verdict
    rule 3)."""
    m = get_method(req.method)
    confirmed = None
    c = est.check
    if (m.family in CONIC_FAMILIES and ok and c is not None and c.success and not c.certified
            and cert is None):
        other = solvers.default_solver(m.problem_class)
        if other != est.solver:
            second = estimate(motions, req.method, replace(req.options, solver=other, certify=False),
                              min_kappa=req.min_kappa)
            if second.ok and second.check is not None and second.check.success and second.check.certified \
                    and agrees(float(est.objective), float(second.objective), c):
                confirmed = other
    return judge(est, m.family, cert, certify_off=req.certify_off, confirmed_by=confirmed)


def motion_errors(est: Estimate, motions) -> MotionErrors:
    """The per-motion residuals of ``est`` in degrees and mm (:class:`MotionErrors`)."""
    rot, trans = _prediction_residuals(est.R, est.t, motions)
    poses = None if motions.pairs is None else np.asarray(motions.pairs)
    for a in (rot, trans, poses):
        if a is not None:
            a.flags.writeable = False
    return MotionErrors(rot, trans, poses)


def _prediction_residuals(R_X: np.ndarray, t_X: np.ndarray, motions) -> tuple[np.ndarray, np.ndarray]:
    """(rotation_deg, translation_mm) of :class:`MotionErrors`: the values of
    :func:`handeye_bench.metrics.prediction_errors` (to rounding, ~1e-14°), in a few whole-array operations on
    the 3×3 blocks instead of 4×4 transforms and a quaternion round trip (a fifth of a calibration at N = 10).

    ``Â_i = X B_i X⁻¹``: R̂_i = R_X R_Bi R_Xᵀ, t̂_i = R_X t_Bi + t_X − R̂_i t_X; the angle of M_i = R̂_iᵀ R_Ai is
    atan2(‖vee(M_i − M_iᵀ)‖, tr M_i − 1), accurate to rounding at every angle (no arccos near 0 or π)."""
    R_hat = R_X @ motions.RB @ R_X.T
    t_hat = motions.tB @ R_X.T + (t_X - R_hat @ t_X)
    M = np.matmul(R_hat.swapaxes(1, 2), motions.RA).reshape(-1, 9)
    g = M.take(_VEE_TRACE, axis=1)  # one gather of the entries vee and the trace need
    vee = g[:, :3] - g[:, 3:6]  # (M21 − M12, M02 − M20, M10 − M01)
    rot = np.degrees(np.arctan2(np.sqrt((vee * vee).sum(axis=1)), g[:, 6] + g[:, 7] + g[:, 8] - 1.0))
    dt = motions.tA - t_hat
    return rot, np.sqrt((dt * dt).sum(axis=1)) * 1000.0


#: Where :func:`_prediction_residuals` takes (M21, M02, M10, M12, M20, M01, M00, M11, M22) from a flat 3×3 M.
_VEE_TRACE = np.array([7, 2, 3, 5, 6, 1, 0, 4, 8])
_VEE_TRACE.flags.writeable = False


def _bootstrap(req: Request, motions, X_user: np.ndarray) -> Uncertainty | None:
    """The bootstrap of :mod:`handeye_bench.uncertainty` with the request's method and options (no
    certificate, no check: neither moves an answer); warnings of the resamples are not repeated."""
    quiet = replace(req.options, certify=False, verify=False)

    def solve(m):
        return estimate(m, req.method, quiet, min_kappa=req.min_kappa)

    def to_user(R: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return R.T, -R.T @ t

    companion = l2_companion(req.method)  # an L∞ answer: its L2 companion's bootstrap, enlarged
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if companion is not None:
            l2 = replace(options_for(companion, check=False), certify=False)
            return enlarged(motions, lambda m: estimate(m, companion, l2, min_kappa=req.min_kappa), X_user[:3, :3],
                            X_user[:3, 3], to_user, req.bootstrap, req.bootstrap_seed, companion)
        return bootstrap(motions, solve, X_user[:3, :3], X_user[:3, 3], to_user, req.bootstrap,
                         req.bootstrap_seed)


def calibrate(hand: Any, eye: Any, *, setup: str = "eye-in-hand", method: str = "linf-dq",
              solver: str | None = None, profile: str = "default", check: bool = True,
              fixes: PoseFixes | None = None, ignore_doctor: bool = False, **options: Any) -> Calibration:
    """X from absolute poses (see the module docstring). ``options``: ``pairs`` ("consecutive" or "all"),
    ``min_kappa`` (refuse data whose κ_t is below it), ``bootstrap`` (resamples of the 95 % intervals of X,
    default :data:`~handeye_bench.uncertainty.DEFAULT_BOOTSTRAP`; 0 = off), ``bootstrap_seed`` (default 0),
    ``certify`` (hd, zs, nlp-*: default True), and those of :func:`options_for`. ``fixes``: pose
    corrections applied first (units, inversions, quaternion order:
    :class:`~handeye_bench.doctor_fixes.PoseFixes`); the data doctor refuses data with a mistake
    (:class:`~handeye_bench.doctor.DataMistakeError`) unless ``ignore_doctor``. Raises HandEyeError on any
    bad input or option that does not apply."""
    req = request(setup=setup, method=method, solver=solver, profile=profile, check=check, **options)
    if fixes is not None:
        hand, eye = fixes.apply(*check_poses(hand, eye))
    return run(req, hand, eye, doctor=not ignore_doctor)


def _mean_transform(T: np.ndarray) -> np.ndarray:
    """Chordal L2 mean of rotations (scipy) and arithmetic mean of translations."""
    return make_transform(Rotation.from_matrix(T[:, :3, :3]).mean().as_matrix(), T[:, :3, 3].mean(axis=0))


def load_poses(path, format: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """``(hand, eye)`` (N, 4, 4) arrays from a pose file (opencv-yaml, moveit-json or csv; ``auto`` by
    extension, then content); raises HandEyeError naming the file and the line or sample."""
    ps = load_pose_file(path, format)
    return ps.hand, ps.eye
