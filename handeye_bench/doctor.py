"""The data doctor: what is wrong with a set of hand-eye poses before anything is solved.

:func:`diagnose` takes absolute poses as ``calibrate`` does (``hand`` = gripper2base, ``eye`` = target2cam,
(N, 4, 4), metres) and returns a :class:`Diagnosis`: the screw-congruence invariants (rotation angle θ and
pitch d of every relative motion agree between the eye and the hand for any X), the identifiability of X
(κ_t, the rotation-axis spread, the weakest translation direction and the motion to add next) and ranked
hypotheses for the usual mistakes. Each hypothesis is a correction of the data; it is decided by comparing a
residual of the data as given with the same residual of the corrected data (:mod:`handeye_bench.doctor_checks`):

========================  ===========================================  ==========================================
mistake                   residual (median over all pairs of samples)  correction tried
========================  ===========================================  ==========================================
quaternion order          |θ_eye − θ_hand| (rad)                       components of one side or both rotated
time offset               |θ_eye − θ_hand| (rad)                       eye sample k paired with hand sample k ± 1
mis-paired samples        per-sample median of the pair residuals      the sample left out
length unit               |d_eye − k d_hand| / (|d_eye| + |k d_hand|)  k = unit ratio of m / cm / mm
setup, inverted poses     |v_A − R_X v_B| after a Kabsch fit of R_X    the other three of the four chains
outlier motions           residual of one consecutive motion           (a warning: the motion is named)
========================  ===========================================  ==========================================

A correction is a finding when it lowers its residual by at least :data:`MIN_RATIO` and the residual as given
is above the noise floor of its kind (the thresholds below; the acceptance study
``python -m handeye_bench.bench.doctor_study`` measures both on data with and without each mistake). Findings
of severity ``error`` are mistakes: ``calibrate`` refuses the data unless ``ignore_doctor=True``
(``--ignore-doctor``).

Limits: no data can tell the setup from inverted hand poses or inverted eye poses: ``hand⁻¹ X eye = C`` (eye-to-hand)
is the eye-in-hand chain with the hand inverted, and also reads ``hand C eye⁻¹ = X`` (eye-in-hand, eye inverted).
The doctor finds that the other chain fits, names inverted hand poses when the hand translations say so
(gripper2base positions stay in the workspace; inverted, they scatter with the orientations), else the setup
or inverted eye poses together, and gives the fixes of each.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from handeye_bench.doctor_checks import (
    CHAINS,
    best_next_axis,
    finite_pitch_ratio,
    fit_chains,
    median,
    nan_median_rows,
    pair_values,
    pairs_of_both,
    partners,
    pitch_ratio,
    pose_dq,
    reorder,
    unit_axes_gram,
    unordered_partners,
    vectors_by_chain,
    with_dual,
)
from handeye_bench.doctor_fixes import UNITS, PoseFixes
from handeye_bench.formulations.errors import HandEyeError
from handeye_bench.formulations.geometry import VALID_ROTATION_TOL
from handeye_bench.formulations.motions import (
    DEFAULT_MIN_KAPPA,
    WARN_KAPPA,
    Motions,
    kappa_t_of_vectors,
    motions_from_poses,
)

__all__ = ["Diagnosis", "Finding", "Hypothesis", "diagnose", "refuse_mistakes", "DataMistakeError"]

SETUPS = ("eye-in-hand", "eye-to-hand")
#: A correction must lower its residual by this factor to be a finding [choice; the study measures the margin:
#: corrections of clean data make the residual larger (ratio < 1), true corrections lower it 10–1000×].
MIN_RATIO = 3.0
#: Noise floors of the residuals as given, below which nothing is worth correcting: 0.3° of angle disagreement,
#: a Kabsch residual of 0.0025 (≈ 0.3° of axis), and a relative pitch disagreement of 0.3.
ANGLE_FLOOR = 0.005
AXIS_FLOOR = 0.0025
PITCH_FLOOR = 0.3
#: A sample is mis-paired when the median over its pairs of (pair residual / median pair residual) exceeds
#: this [choice: clean samples stay below 2.5 in the study at every σ; a mis-paired one is at 5–50].
SAMPLE_Z = 4.0
#: The quaternion orders are tried only when the axis + pitch residual as given is at least this [choice: a
#: wrong order gives ≥ 0.3 in the study; clean data at σ = 0.05 give ~0.05, so the six extra fits run only on
#: suspicious or very noisy data, which keeps the doctor cheap before every calibration].
QUAT_GATE = 0.1
#: The hook's screen (see :func:`refuse_mistakes`) needs the pitches to agree to this (relative) [choice: a
#: wrong quaternion order on both sides leaves ≥ 0.25 in the study; clean data leave ~σ: ≤ 0.08 at σ = 0.05].
PITCH_SCREEN = 0.1
#: A unit mistake is named only when the pitches' own ratio is within this factor of the unit ratio [choice: the
#: ratio is within 5 % of it at σ = 0.05 in the study; a camera of unknown scale gives any ratio].
UNIT_TOLERANCE = 1.25
#: A flagged sample is mis-paired (an error) when it is off by more than this in absolute terms, median over its
#: pairs: axis residual (sin θ/2 units) or relative pitch disagreement; else it is an outlier sample (a warning).
#: [choice: mis-paired synthetic samples are off by ≥ 0.38 in pitch, most also by ~0.85 in axis; the worst
#: sample of the CamOdoCal recording by 0.20 / 0.18, its median sample by 0.02 / 0.02; the end samples of a
#: chain of noisy motions (the Fig. 2 protocol at σ = 0.1) by up to 0.33 / 0.24. The angle is left out: those
#: chain ends are off by up to 29°, more than some mis-paired samples.]
MISPAIR_AXIS = 0.4
MISPAIR_PITCH = 0.3
#: A consecutive motion is an outlier when its residual exceeds this many median pair residuals.
MOTION_Z = 8.0


class DataMistakeError(HandEyeError):
    """``calibrate`` refused the data: the doctor found a mistake (``diagnosis`` holds every finding)."""

    def __init__(self, message: str, diagnosis: Diagnosis):
        super().__init__(message)
        self.diagnosis = diagnosis


@dataclass(frozen=True)
class Finding:
    """One line of the diagnosis: ``code`` (see :data:`CODES`), ``severity`` ``error`` (a mistake: calibrate
    refuses), ``warning`` or ``info``; ``message`` names the samples/motions and the fix; ``fixes`` the
    :class:`~handeye_bench.doctor_fixes.PoseFixes` that correct it, when flags can."""

    code: str
    severity: str
    message: str
    ratio: float = float("nan")
    samples: tuple[int, ...] = ()
    fixes: PoseFixes | None = None

    def line(self) -> str:
        return f"{self.severity}: {self.code}: {self.message}"


#: Every finding code.
CODES = ("quaternion-order", "time-offset", "mis-paired", "outlier-sample", "units", "scale", "setup-or-inverted-eye",
         "inverted-hand", "outlier-motion", "degenerate", "weak", "identifiability", "implausible-translation")

#: Metres: a pose whose translation is longer than this is no hand-eye recording in metres (robot arms reach
#: a few metres and cameras see targets at a few metres; a factory cell is tens of metres). The unit test of
#: the doctor compares the two sides' pitches, which cannot see one scale shared by both; this bound can.
MAX_PLAUSIBLE_TRANSLATION_M = 1000.0


@dataclass(frozen=True)
class Hypothesis:
    """One correction tried: the residual as given, the residual corrected (same kind, same pairs), and
    ``ratio`` = given / corrected (> 1: the correction fits better)."""

    code: str
    correction: str
    given: float
    corrected: float

    @property
    def ratio(self) -> float:
        return self.given / self.corrected if self.corrected > 0 else (np.inf if self.given > 0 else 1.0)


@dataclass(frozen=True, eq=False)
class Diagnosis:
    """The doctor's answer. ``findings`` (errors first); ``hypotheses`` every correction tried, best first;
    ``angle_residual`` (rad) and ``pitch_residual`` (relative) the median invariant disagreements of the data as
    given; ``kappa`` κ_t of the consecutive motions as calibrate forms them; ``axis_spread`` σ2/σ1 of the hand
    motions' rotation vectors (0 = all axes parallel); ``weakest_direction`` the unit direction (hand-motion
    frame: end-effector for eye-in-hand, robot base for eye-to-hand) along which X's translation is least
    determined; ``next_axis`` the rotation axis (same frame) of the motion that most raises κ_t, by 90°, and
    ``next_kappa`` the κ_t it would give."""

    setup: str
    n_poses: int
    findings: tuple[Finding, ...]
    hypotheses: tuple[Hypothesis, ...]
    angle_residual: float
    pitch_residual: float
    kappa: float
    axis_spread: float
    weakest_direction: np.ndarray | None = None
    next_axis: np.ndarray | None = None
    next_kappa: float | None = None
    suspect_samples: tuple[int, ...] = field(default=())

    @property
    def mistakes(self) -> tuple[Finding, ...]:
        return tuple(f for f in self.findings if f.severity == "error")

    @property
    def ok(self) -> bool:
        """No mistake (warnings and advice allowed)."""
        return not self.mistakes

    def codes(self, severity: str | None = None) -> tuple[str, ...]:
        return tuple(f.code for f in self.findings if severity is None or f.severity == severity)

    def lines(self) -> list[str]:
        return [f.line() for f in self.findings]

    def as_dict(self) -> dict:
        vec = lambda v: None if v is None else [float(x) for x in v]  # noqa: E731
        return {
            "setup": self.setup, "n_poses": self.n_poses, "ok": self.ok,
            "findings": [{"code": f.code, "severity": f.severity, "message": f.message,
                          "ratio": None if not np.isfinite(f.ratio) else float(f.ratio),
                          "samples": list(f.samples), "flags": f.fixes.flags() if f.fixes else None}
                         for f in self.findings],
            "hypotheses": [{"code": h.code, "correction": h.correction, "given": h.given, "corrected": h.corrected,
                            "ratio": float(h.ratio)} for h in self.hypotheses],
            "angle_residual_rad": self.angle_residual, "pitch_residual": self.pitch_residual,
            "kappa": self.kappa, "axis_spread": self.axis_spread,
            "weakest_direction": vec(self.weakest_direction), "next_axis": vec(self.next_axis),
            "next_kappa": self.next_kappa, "suspect_samples": list(self.suspect_samples),
        }


def as_poses(hand, eye) -> tuple[np.ndarray, np.ndarray]:
    """``hand``, ``eye`` as float (N, 4, 4) rigid transforms, N ≥ 3; HandEyeError naming the array and pose."""
    out = []
    for what, T in (("hand", hand), ("eye", eye)):
        try:
            T = np.asarray(T, dtype=float)
        except (TypeError, ValueError):
            raise HandEyeError(f"{what} poses must be an (N, 4, 4) array of numbers") from None
        if T.ndim != 3 or T.shape[1:] != (4, 4):
            raise HandEyeError(f"{what} poses must be an (N, 4, 4) array, got shape {T.shape}")
        if not np.isfinite(T).all():
            k = int(np.flatnonzero(~np.isfinite(T).all(axis=(1, 2)))[0])
            raise HandEyeError(f"{what} pose {k} contains NaN or Inf")
        R = T[:, :3, :3]
        err = np.abs(R.transpose(0, 2, 1) @ R - np.eye(3)).max(axis=(1, 2))
        bad = np.flatnonzero((err > 1e-6) | (np.linalg.det(R) <= 0))
        if len(bad):
            raise HandEyeError(f"{what} pose {int(bad[0])}: rotation is not orthonormal with det +1 "
                               f"(max |RᵀR − I| = {err[bad[0]]:.3g})")
        out.append(T)
    if len(out[0]) != len(out[1]):
        raise HandEyeError(f"hand and eye must hold the same number of poses, got {len(out[0])} and {len(out[1])}")
    if len(out[0]) < 3:
        raise HandEyeError(f"only {len(out[0])} pose(s); at least 3 are needed (2 motions)")
    return out[0], out[1]


def diagnose(hand, eye, *, setup: str = "eye-in-hand", min_kappa: float = DEFAULT_MIN_KAPPA,
             quaternions: bool = True, advice: bool = True, fixes: PoseFixes | None = None,
             motions: Motions | None = None) -> Diagnosis:
    """The :class:`Diagnosis` of absolute poses (module docstring). ``quaternions``: also try the other
    quaternion component orders (the rotations came from quaternions, e.g. a CSV); ``advice``: compute the
    weakest direction and the next motion; ``fixes``: corrections applied first (as calibrate applies them);
    ``motions``: the consecutive motions of (corrected) hand and eye under ``setup`` when the caller has them
    (calibrate does), for κ_t. Raises HandEyeError on bad poses or options."""
    if setup not in SETUPS:
        raise HandEyeError(f"setup (--setup): unknown setup {setup!r}: use 'eye-in-hand' or 'eye-to-hand'")
    hand, eye = as_poses(hand, eye)
    if fixes is not None:
        hand, eye = fixes.apply(hand, eye)
    return _Doctor(hand, eye, setup, min_kappa, quaternions, advice, motions).run()


def refuse_mistakes(hand: np.ndarray, eye: np.ndarray, setup: str, motions: Motions, min_kappa: float,
                    quaternions: bool = True, rotation_error: float | None = None) -> Diagnosis | None:
    """calibrate's hook: raise :class:`DataMistakeError` (the mistakes, one line each, and how to override)
    when the doctor finds one; None for degenerate data (κ_t below ``min_kappa``: calibrate's own error speaks),
    else the diagnosis. ``hand``, ``eye`` are validated poses; ``rotation_error`` an upper bound the caller measured
    of max |RᵀR − I| over their rotations (calibrate's pose check), which spares measuring it again.

    To stay cheap it screens: when the declared chain fits :data:`MIN_RATIO` times better than the other one,
    the quaternion orders and the time offsets are not tried (they scramble the motion axes, which would leave
    neither chain a clear fit); the acceptance study counts what the hook refuses beside what diagnose finds."""
    if motions.kappa < min_kappa:
        return None
    valid = rotation_error is not None and rotation_error <= VALID_ROTATION_TOL
    d = _Doctor(hand, eye, setup, min_kappa, quaternions, False, motions, screen=True, valid=valid).run()
    if not d.ok:
        raise DataMistakeError("data doctor: " + "; ".join(f"{f.code}: {f.message}" for f in d.mistakes)
                               + " (to calibrate anyway: --ignore-doctor, or ignore_doctor=True)", d)
    return d


class _Doctor:
    """One diagnosis, step by step (each step works on the data corrected by the steps before it). Pair values
    are (M,) arrays over the pairs once each (``iu``, ``ju``: :func:`~handeye_bench.doctor_checks.unordered_partners`),
    on which every median over the pairs is taken; ``v[full]`` lays them out as (P·W,) over
    :func:`~handeye_bench.doctor_checks.partners` (``i``, ``j``): reshaped (P, W), row k holds sample k's pairs."""

    def __init__(self, hand, eye, setup, min_kappa, quaternions, advice, motions, screen=False, valid=False):
        self.hand, self.eye, self.setup, self.screen, self.valid = hand, eye, setup, screen, valid
        self.min_kappa, self.quaternions, self.advice, self.motions = min_kappa, quaternions, advice, motions
        self.P = len(hand)
        self.findings: list[Finding] = []
        self.hypotheses: list[Hypothesis] = []
        self.hand_order = np.arange(self.P)  # which hand sample each working sample is (after a time shift)
        self.eye_order = np.arange(self.P)

    def run(self) -> Diagnosis:
        T = self._T = np.concatenate([self.hand, self.eye])  # (every pose as given: the working ones are among them)
        self.x = pose_dq(T, self.valid)  # the working (q, q'): hand rows, then eye rows
        self._set_pairs()
        self._pair_values()
        given_angle = self._global_rotation_fixes()
        bad = self._mis_paired()
        keep = np.ones(self.P, bool)
        keep[bad] = False
        self.pair_ok = keep[self.iu] & keep[self.ju]
        self._all_pairs_ok = not len(bad)  # (a flagged sample has pairs, which are then not ok)
        pitch_res = self._units()
        if not any(f.code == "units" for f in self.findings):  # a unit finding already names the cause and fix
            self._plausible_translations()
        self._chain()
        self._outlier_motions(bad)
        kappa, spread, weak, nxt, nk = self._identifiability()
        order = {"error": 0, "warning": 1, "info": 2}
        findings = tuple(sorted(self.findings, key=lambda f: order[f.severity]))
        hyps = tuple(sorted(self.hypotheses, key=lambda h: -h.ratio))
        return Diagnosis(self.setup, len(self.hand_order), findings, hyps, given_angle, pitch_res, kappa, spread,
                         weak, nxt, nk, tuple(int(self.eye_order[k]) for k in bad))

    def _plausible_translations(self) -> None:
        """An error per side whose longest pose translation exceeds :data:`MAX_PLAUSIBLE_TRANSLATION_M`."""
        if np.maximum.reduce(np.abs(self._T[:, :3, 3]), axis=None) <= MAX_PLAUSIBLE_TRANSLATION_M / 2:
            return  # (the usual case: every pose, given or working, is within 1000/2·√3 < 1000 m of its origin)
        t = np.concatenate([self.hand[:, :3, 3], self.eye[:, :3, 3]])  # the working hand poses, then eye poses
        both = np.sqrt(np.einsum("nk,nk->n", t, t))
        if not both.max() > MAX_PLAUSIBLE_TRANSLATION_M:  # (the usual case: one test for both sides)
            return
        for side, norms in (("hand", both[:len(self.hand)]), ("eye", both[len(self.hand):])):
            k = int(np.argmax(norms))
            if norms[k] > MAX_PLAUSIBLE_TRANSLATION_M:
                self.findings.append(Finding(
                    "implausible-translation", "error",
                    f"{side} pose {k} lies {norms[k]:.3g} m from its frame's origin (more than "
                    f"{MAX_PLAUSIBLE_TRANSLATION_M:g} m): poses must be in metres; check the unit and that sample",
                    samples=(k,)))

    def _set_pairs(self) -> None:
        self.i, self.j = partners(self.P)
        self.iu, self.ju, self.full = unordered_partners(self.P)

    def _pair_values(self) -> None:
        """The invariants and chain fits of the working data, over the pairs (once each)."""
        self._all_pairs_ratio = self._given_angle = None
        self.th, self.dh, self.te, self.de, self._vectors = _pairs_of(self.x)
        self.scores, self.chain_res = fit_chains(*self._vectors)

    # --- quaternion order and time offset --------------------------------------------------------------------

    def _global_rotation_fixes(self) -> float:
        self._dtheta = np.abs(self.te - self.th)
        given = self._given_angle = float(median(self._dtheta))
        tries: list[tuple[Hypothesis, object]] = []
        declared = CHAINS.index(self.setup)
        if (self.screen and self.scores[declared] * MIN_RATIO <= self.scores[1 - declared]
                and self._pitch_at_nearest_ratio() < PITCH_SCREEN):
            # calibrate's hook: the declared chain fits clearly better than the other one and the pitches agree
            # (at their unit ratio), which a wrong quaternion order (of one side: the axes; of both: the
            # pitches) or a time offset (both) would not leave; skip those hypotheses
            return given
        P = self.P
        xh, xe = self.x[:P], self.x[P:]
        if self.quaternions:
            # A fixed permutation of the quaternion components keeps every relative angle (|<Pq_i, Pq_j>| =
            # |<q_i, q_j>|), and on both sides at once it even keeps the chain of the rotations (P is q ↦ a q* b):
            # the order shows in the axes (one side) and in the pitches (both), so both judge these.
            given_q = float(np.min(self.scores)) + self._pitch_at_nearest_ratio()
        if self.quaternions and given_q >= QUAT_GATE:  # (below it, no order can be wrong: skip the 6 fits)
            for shift, what in ((1, "x, y, z, w read as w, x, y, z"), (-1, "w, x, y, z read as x, y, z, w")):
                # the dual parts follow the rotation: q' = ½ (0, t) q with the poses' own translations
                xh2 = with_dual(reorder(xh[:, :4], shift), self.hand[:, :3, 3])
                xe2 = with_dual(reorder(xe[:, :4], shift), self.eye[:, :3, 3])
                for sides, x in (("eye", (xh, xe2)), ("hand", (xh2, xe)), ("hand and eye", (xh2, xe2))):
                    x = np.concatenate(x)
                    tries.append((Hypothesis("quaternion-order", f"{sides} quaternions {what}", given_q,
                                             _rotation_cost(x)), ("quat", shift, sides, x)))
        if P >= 4:
            for shift in (1, -1):
                x = np.concatenate((xh[:-1], xe[1:]) if shift == 1 else (xh[1:], xe[:-1]))
                th, _, te, _, _ = _pairs_of(x)
                cost = float(median(np.abs(te - th)))
                what = ("eye sample k+1 belongs to hand sample k" if shift == 1
                        else "eye sample k belongs to hand sample k+1")
                tries.append((Hypothesis("time-offset", what, given, cost), ("shift", shift, None, None)))
        self.hypotheses += [h for h, _ in tries]
        tries = [t for t in tries if t[0].given >= (AXIS_FLOOR if t[0].code == "quaternion-order" else ANGLE_FLOOR)]
        if not tries:
            return given
        h, (kind, shift, sides, x) = max(tries, key=lambda t: t[0].ratio)
        if h.ratio < MIN_RATIO:
            return given
        if kind == "quat":
            self.x = x
            if shift == 1:
                flags = PoseFixes(hand_quat="xyzw" if "hand" in sides else "wxyz",
                                  eye_quat="xyzw" if "eye" in sides else "wxyz")
                fix = f"pass {flags.flags()}"
            else:
                flags, fix = None, "build them with Rotation.from_quat(q, scalar_first=True)"
            self._add("quaternion-order", "error", f"the {h.correction} (axis and pitch residual {h.given:.3g} as "
                      f"given, {h.corrected:.3g} reordered): {fix}", h.ratio, fixes=flags)
            self._pair_values()
        else:
            if shift == 1:  # working sample k = (hand k, eye k+1)
                self.hand_order, self.eye_order = np.arange(P - 1), np.arange(1, P)
                advice = "drop the first eye pose and the last hand pose"
            else:
                self.hand_order, self.eye_order = np.arange(1, P), np.arange(P - 1)
                advice = "drop the first hand pose and the last eye pose"
            self._apply_order()
            self._pair_values()
            self._add("time-offset", "error", f"the samples are offset by one: {h.correction} (angle disagreement "
                      f"{_deg(h.given)} as given, {_deg(h.corrected)} shifted): {advice}", h.ratio)
        return given

    def _pitch_at_nearest_ratio(self) -> float:
        """The relative pitch disagreement of the working data at the unit ratio nearest their pitch ratio (which
        is kept for :meth:`_units`)."""
        ok = np.isfinite(self.de) & np.isfinite(self.dh)
        if np.count_nonzero(ok) < 3:
            return 0.0
        de, dh = self.de[ok], self.dh[ok]
        # the three medians of the usual case from one sort: |d_hand| (for the ratio) and, at the unit ratio 1,
        # the two of _rel_pitch (each row sorted on its own: the same floats as their own sorts)
        a = np.abs(dh)
        med = median(np.concatenate([a, np.abs(de - dh), np.abs(de) + a]).reshape(3, -1), axis=1)
        self._all_pairs_ratio = finite_pitch_ratio(de, dh, a, med[0])
        k = _nearest_ratio(self._all_pairs_ratio)
        if k == 1.0:  # (_rel_pitch at 1: kd = d_h)
            return float(med[1] / max(med[2], 1e-300))
        return _rel_pitch(de, dh, k)

    def _apply_order(self) -> None:
        P = self.P
        self.x = np.concatenate([self.x[:P][self.hand_order], self.x[P:][self.eye_order]])
        self.hand, self.eye = self.hand[self.hand_order], self.eye[self.eye_order]
        self.P = len(self.hand_order)
        self._set_pairs()

    # --- mis-paired samples: rows of the pair residuals ---------------------------------------------------

    def _mis_paired(self) -> np.ndarray:
        P, i, j, full = self.P, self.i, self.j, self.full
        # over the pairs once each until some residual stands out (the angle disagreements, as _global_rotation_fixes
        # measured them unless a correction changed the working data since)
        dtheta = self._dtheta if self._given_angle is not None else np.abs(self.te - self.th)
        axis = self.chain_res[int(self.scores.argmin())]
        bad = np.zeros(0, dtype=int)
        z = None
        self._quiet = False  # no pair residual above SAMPLE_Z (so none above MOTION_Z either)
        for _ in range(2):  # the second pass measures the noise without the samples the first flagged
            if not len(bad):  # the usual first pass: every sample, every pair
                if self._given_angle is not None:  # the medians over all pairs, known already
                    s_theta = max(self._given_angle, ANGLE_FLOOR / 2)
                    s_axis = max(min(self.scores.tolist()), AXIS_FLOOR / 2)
                else:
                    s_theta = max(float(median(dtheta)), ANGLE_FLOOR / 2)
                    s_axis = max(float(median(axis)), AXIS_FLOOR / 2)
                z = np.maximum(dtheta / s_theta, axis / s_axis)
                if not np.maximum.reduce(z) > SAMPLE_Z:  # a row's median exceeds SAMPLE_Z only if some value does
                    self._quiet = True
                    break
                dtheta, axis, z = dtheta[full], axis[full], z[full]  # by sample from here on
                zk = median(z.reshape(P, -1), axis=1)
            else:  # over each sample's unflagged partners
                ok = np.ones(P, bool)
                ok[bad] = False
                use = ok[i] & ok[j]
                if not use.any():
                    break
                s_theta = max(float(median(dtheta[use])), ANGLE_FLOOR / 2)
                s_axis = max(float(median(axis[use])), AXIS_FLOOR / 2)
                z = np.maximum(dtheta / s_theta, axis / s_axis)
                zk = _row_median(np.where(ok[j], z, np.nan), P)
            flagged = np.flatnonzero(zk > SAMPLE_Z)
            if not len(flagged) or np.array_equal(flagged, bad):  # nothing (more) to measure without
                bad = flagged
                break
            bad = flagged
            if len(bad) > P // 3:  # most samples disagree: no pairing fault of a few samples explains it
                bad = np.zeros(0, dtype=int)
                break
        self.pair_z = z
        if not len(bad):
            return bad
        # how far each flagged sample is off in absolute terms (median over its unflagged partners): a pose paired
        # with another sample's pose disagrees by tens of degrees or much pitch; a noisy pose, by a few degrees
        ok = np.ones(P, bool)
        ok[bad] = False
        off_theta = _row_median(np.where(ok[j], dtheta, np.nan), P)[bad]
        off_axis = _row_median(np.where(ok[j], axis, np.nan), P)[bad]
        k = _nearest_ratio(pitch_ratio(self.de, self.dh))
        with np.errstate(invalid="ignore", divide="ignore"):
            pitch = (np.abs(self.de - k * self.dh) / (np.abs(self.de) + np.abs(k * self.dh)))[full]
        off_pitch = np.nan_to_num(_row_median(np.where(ok[j], pitch, np.nan), P)[bad])
        gross = (off_axis > MISPAIR_AXIS) | (off_pitch > MISPAIR_PITCH)
        for sel, code, severity, what in (
                (gross, "mis-paired", "error", "their hand and eye poses do not belong together; drop them or fix "
                                               "the pairing"),
                (~gross, "outlier-sample", "warning", "check those poses or drop them")):
            if sel.any():
                ks = bad[sel]
                desc = ", ".join(f"{int(self.eye_order[k])} ({_deg(t)} angle, {a:.2f} axis, {r:.2f} pitch off; "
                                 f"{zk[k]:.0f}x)"
                                 for k, t, a, r in zip(ks, off_theta[sel], off_axis[sel], off_pitch[sel], strict=True))
                self._add(code, severity, f"sample(s) {desc} disagree with every other sample (x: pair residual "
                          f"in median pair residuals): {what}", float(np.min(zk[ks])),
                          samples=tuple(int(self.eye_order[k]) for k in ks))
        return bad

    # --- length unit: the pitches -------------------------------------------------------------------------

    def _units(self) -> float:
        if self.screen and self._all_pairs_ratio is not None and self._all_pairs_ok \
                and _nearest_ratio(self._all_pairs_ratio) == 1.0:
            return float("nan")  # (what the screen below returns for these data, without the copies)
        d_e = self.de[self.pair_ok]
        d_h = self.dh[self.pair_ok]
        ok = np.isfinite(d_e) & np.isfinite(d_h)
        d_e, d_h = d_e[ok], d_h[ok]
        if len(d_e) < 3:
            return float("nan")
        s = self._all_pairs_ratio if self._all_pairs_ok and self._all_pairs_ratio is not None else pitch_ratio(d_e, d_h)
        if self.screen and _nearest_ratio(s) == 1.0:  # no other unit ratio is nearer the pitches' own
            return float("nan")
        pairs = [(hu, eu, es / hs) for hu, hs in UNITS.items() for eu, es in UNITS.items() if es != hs]
        cost = _rel_pitch(d_e, d_h, [1.0] + [k for _, _, k in pairs])  # all unit ratios at once
        given = float(cost[0])
        best = None
        for (hu, eu, _), c in zip(pairs, cost[1:], strict=True):
            h = Hypothesis("units", f"hand in {hu}, eye in {eu}", given, float(c))
            self.hypotheses.append(h)
            if best is None or h.ratio > best[0].ratio:
                best = (h, hu, eu)
        if best is None:
            return given
        h, hu, eu = best
        if h.ratio < MIN_RATIO or given < PITCH_FLOOR:
            return given
        k = UNITS[eu] / UNITS[hu]
        if not abs(np.log(s / k)) <= np.log(UNIT_TOLERANCE):
            # the sides disagree in scale, but by no ratio of units (e.g. a monocular camera's unknown scale)
            self._add("scale", "warning", f"the eye translations are {s:.4g}x the hand's (pitch ratio), not a ratio "
                      f"of m / cm / mm: is the camera's translation scale known (e.g. monocular)?", h.ratio)
            return given
        # hand in m and eye in mm is the same ratio as hand in cm and eye in 10 cm: name the m/cm/mm pair above
        fixes = PoseFixes(hand_unit=hu, eye_unit=eu)
        sides = " and ".join(f"{side} translations look like {_UNIT_NAME[u]}" for side, u in (("hand", hu), ("eye", eu))
                             if u != "m")
        self._add("units", "error", f"{sides} (pitch ratio eye/hand {s:.4g}; pitch disagreement {h.given:.2f} as "
                  f"given, {h.corrected:.3f} rescaled): pass {fixes.flags()}", h.ratio, fixes=fixes)
        return given

    # --- setup and inverted poses: the four chains --------------------------------------------------------

    def _chain(self) -> None:
        scores = self.scores
        if not self._all_pairs_ok:
            scores = fit_chains(*self._vectors, self.pair_ok.astype(float))[0]
        declared = CHAINS.index(self.setup)
        other = CHAINS[1 - declared]
        self.hypotheses.append(Hypothesis("chain", f"the {other} chain", float(scores[declared]),
                                          float(scores[1 - declared])))
        ratio = float(scores[declared] / scores[1 - declared]) if scores[1 - declared] > 0 else np.inf
        if ratio < MIN_RATIO or scores[declared] < AXIS_FLOOR:
            return
        fit = f"(axis residual {scores[declared]:.3g} as {self.setup}, {scores[1 - declared]:.3g} as {other})"
        # The data cannot tell the setup from inverted hand poses or inverted eye poses (module docstring); the
        # hand poses can: gripper2base translations are the gripper's positions, which stay in the robot's
        # workspace, while base2gripper ones (−Rᵀt) are those positions turned by every orientation of the
        # session and scatter more. The reading whose positions spread less is taken for gripper2base.
        spread_given = _spread(self.hand[:, :3, 3])
        spread_inverted = _spread(-np.einsum("nji,nj->ni", self.hand[:, :3, :3], self.hand[:, :3, 3]))
        if spread_inverted < spread_given:
            self._add("inverted-hand", "error", f"the hand poses look inverted (base2gripper where gripper2base is "
                      f"expected: gripper positions spread {spread_given:.3g} as given, {spread_inverted:.3g} "
                      f"inverted) {fit}: "
                      f"pass --invert-hand (or, if they are right, --setup {other} or --invert-eye)", ratio,
                      fixes=PoseFixes(invert_hand=True))
        else:
            self._add("setup-or-inverted-eye", "error", f"the poses fit {other}, not {self.setup} {fit}: pass --setup "
                      f"{other}, or, if the setup is right, the eye poses are cam2target: pass --invert-eye (the data "
                      f"cannot tell these two apart)", ratio)

    # --- outlier motions ----------------------------------------------------------------------------------

    def _outlier_motions(self, bad: np.ndarray) -> None:
        if self.pair_z is None or self.P < 4 or self._quiet:  # (quiet: no pair residual above SAMPLE_Z < MOTION_Z)
            return
        # the pair (k, k+1) is the first partner of sample k in both layouts of partners()
        W = len(self.i) // self.P
        z = self.pair_z.reshape(self.P, W)[:-1, 0]
        flagged = [int(m) for m in np.flatnonzero(z > MOTION_Z) if m not in bad and m + 1 not in bad]
        if flagged:
            desc = ", ".join(f"{m} (poses {int(self.eye_order[m])}->{int(self.eye_order[m + 1])}, "
                             f"{z[m]:.0f}x)" for m in flagged)
            self._add("outlier-motion", "warning", f"motion(s) {desc} disagree with the others (residual in median "
                      f"pair residuals): check those poses, or calibrate with motion selection (--select)",
                      float(np.min(z[flagged])), samples=tuple(flagged))

    # --- identifiability ----------------------------------------------------------------------------------

    def _identifiability(self):
        m = self.motions
        if m is None:
            m = motions_from_poses(self.hand, self.eye, self.setup)
        kappa = float(m.kappa)
        spread = kappa_t_of_vectors(_rotvec(m.RB)) if self.advice or kappa < WARN_KAPPA else float("nan")
        frame = "end-effector" if self.setup == "eye-in-hand" else "robot base"
        if kappa < self.min_kappa:
            self._add("degenerate", "error", f"kappa_t = {kappa:.3g} < {self.min_kappa:g} over {m.n} motions: the "
                      f"rotation axes are (nearly) parallel (axis spread {spread:.3g}); add motions about other axes",
                      kappa)
        elif kappa < WARN_KAPPA:
            self._add("weak", "warning", f"kappa_t = {kappa:.3g} < {WARN_KAPPA:g}: X is weakly determined", kappa)
        if not self.advice:
            return kappa, spread, None, None, None
        G = unit_axes_gram(m.RB)
        lam, vec = np.linalg.eigh(G)
        weak = vec[:, 0] * (1.0 if vec[np.argmax(np.abs(vec[:, 0])), 0] >= 0 else -1.0)
        axis, k2 = best_next_axis(G)
        self._add("identifiability", "info", f"kappa_t {kappa:.3f}, axis spread {spread:.3f}; the translation of X "
                  f"is least determined along {_vec(weak)} ({frame} frame); next motion: rotate the hand by 90 deg or "
                  f"more about {_vec(axis)} ({frame} frame), kappa_t -> {k2:.3f}")
        return kappa, spread, weak, axis, k2

    def _add(self, code, severity, message, ratio=float("nan"), samples=(), fixes=None) -> None:
        self.findings.append(Finding(code, severity, message, float(ratio), tuple(samples), fixes))


_UNIT_NAME = {"cm": "centimetres", "mm": "millimetres", "m": "metres"}


#: Every ratio eye unit / hand unit of two units of UNITS.
_UNIT_RATIOS = sorted({e / h for h in UNITS.values() for e in UNITS.values()})


def _rel_pitch(d_e: np.ndarray, d_h: np.ndarray, k):
    """Median |d_e − k d_h| / median (|d_e| + |k d_h|): the pitch disagreement at unit ratio k (a float, or an
    array of them: one value each), scale-free."""
    if isinstance(k, float):  # (calibrate's hook: one ratio; both medians from one sort)
        kd = d_h if k == 1.0 else k * d_h  # (1.0 x is x)
        num, den = median(np.concatenate([np.abs(d_e - kd), np.abs(d_e) + np.abs(kd)]).reshape(2, -1), axis=1)
        return float(num / max(den, 1e-300))
    k = np.asarray(k, dtype=float)[:, None]
    r = median(np.abs(d_e - k * d_h), axis=1) / np.maximum(median(np.abs(d_e) + np.abs(k * d_h), axis=1), 1e-300)
    return r if r.size > 1 else float(r[0])


def _spread(t: np.ndarray) -> float:
    """RMS distance of positions (n, 3) from their mean (the data's length unit)."""
    return float(np.sqrt(np.mean(np.sum((t - t.mean(axis=0)) ** 2, axis=1))))


def _nearest_ratio(s: float) -> float:
    """The unit ratio of _UNIT_RATIOS nearest s (in log scale); 1 when s is not a positive number."""
    if not (math.isfinite(s) and s > 0):
        return 1.0
    if abs(math.log(s)) < 1.0:  # the usual case: every other ratio r is a power of 10, |log(r / s)| > 2.3 − 1
        return 1.0
    return min(_UNIT_RATIOS, key=lambda r: abs(math.log(r / s)))


def _row_median(v: np.ndarray, P: int) -> np.ndarray:
    """Median of each sample's row of pair values (P·W,), NaN ignored (NaN for a row of NaN)."""
    return nan_median_rows(v.reshape(P, -1))


def _pairs_of(x: np.ndarray):
    """(θ_hand, d_hand, θ_eye, d_eye, the chain vectors) over the pairs once each of the working (q, q') ``x``
    (hand rows, then eye rows; :func:`~handeye_bench.doctor_checks.pair_values`)."""
    n = len(unordered_partners(len(x) // 2)[0])
    th, d, V = pair_values(x, *pairs_of_both(len(x) // 2))
    return th[:n], d[:n], th[n:], d[n:], vectors_by_chain(V, n)


def _rotation_cost(x: np.ndarray) -> float:
    """The residual that judges a quaternion order of the (q, q') ``x`` (hand rows, then eye rows): the better
    chain's axis residual plus the pitch disagreement at the unit ratio nearest the pitches' own (both
    dimensionless; of the working data, :meth:`_Doctor._pitch_at_nearest_ratio` adds it)."""
    _, dh, _, de, vectors = _pairs_of(x)
    axis = float(np.min(fit_chains(*vectors)[0]))
    ok = np.isfinite(de) & np.isfinite(dh)
    if ok.sum() < 3:
        return axis
    return axis + _rel_pitch(de[ok], dh[ok], _nearest_ratio(pitch_ratio(de[ok], dh[ok])))


def _rotvec(R: np.ndarray) -> np.ndarray:
    """Rotation vectors (N, 3) via scipy."""
    return Rotation.from_matrix(R).as_rotvec()


def _deg(rad: float) -> str:
    return f"{np.degrees(rad):.2f} deg"


def _vec(v: np.ndarray) -> str:
    return "(" + ", ".join(f"{x:+.2f}" for x in v) + ")"
