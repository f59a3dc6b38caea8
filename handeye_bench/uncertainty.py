"""The uncertainty of X: 95 % intervals from a bootstrap over the motions (pose pairs).

The motions (A_i, B_i) are resampled with replacement (``resamples`` times, from the seeded generator
``numpy.random.default_rng(seed)``), the same method with the same options is re-run on each resample
(without the certificate and the independent check: they verify an answer, they do not move it), and the
spread of the resampled answers X_b gives, at ``level`` = 95 %, with the deviations
``d_b = k · (x_b − mean_b x_b)`` (x = the rotation vector δ_b = log(R̂ᵀR_b) in degrees, or the translation
t_b in mm; k = ``inflation``):

- ``rotation_deg``: the radius r_R with angle(R̂ᵀR) ≤ r_R: the level-quantile of |d_b| of the rotation;
- ``translation_mm``: the radius r_t with ‖t − t̂‖ ≤ r_t: the level-quantile of ‖d_b‖ of the translation
  (mm for poses in metres);
- ``rotation_interval_deg`` (3, 2): per axis of X̂'s own frame, the interval [q_lo, q_hi] of d_b for the
  rotation vector δ with R = R̂ exp(δ);
- ``translation_interval_mm`` (3, 2): per axis, X's translation in [t̂ + q_lo, t̂ + q_hi] (mm),

with q_lo, q_hi the (1 ∓ level)/2 quantiles of d_b over the resamples. X is the user-facing pose
(cam2gripper, or the camera in the base for eye-to-hand), so the intervals are in its frame and units.
Resamples on which the method refuses the data (κ_t) or fails are left out and counted (``used`` <
``resamples``).

Two measured corrections of the plain bootstrap (10 motions, σ = 0.01, 40–60 seeded datasets, linf-dq):

- **centring**: a resample holds only ~63 % distinct motions, and the method re-run on it is biased
  against the full-sample answer (the mean of t_b lies up to 0.6 standard deviations from t̂ for the L∞
  method), an artefact of resampling, not an error of X̂: deviations from X̂ gave per-axis "basic"
  intervals covering 0.75 and radii covering 1.00; deviations from the bootstrap mean cover 0.94–0.97;
- **widening**: the plain pairs bootstrap's variance is that of the heteroskedasticity-consistent sandwich
  estimator HC0, biased low in small samples (plain coverage 0.78–0.85); the deviations are widened by the
  HC1 degrees-of-freedom factor √(n / (n − p)) (n motions, p = 6 parameters of X).

**The L∞ methods** (``linf-*``; :func:`enlarged`, docs/mathematics.md §13): the pairs bootstrap is not
valid for an L∞ answer. Such an answer is set by its few worst motions (a non-smooth, extreme-value
estimator), and the plain bootstrap is inconsistent for it: on KinHEC's `small` tier it covered 0.77
(rotation). For ``linf-*`` the intervals are those of the method's L2 companion (``l2-*``, the same
formulation: a smooth least-squares estimator, for which the pairs bootstrap above is the classical valid
one), enlarged by the distance between the two answers. If the L2 ball B(X₂, r₂) holds the true X, the
triangle inequality puts the true X within r₂ + d(X∞, X₂) of the L∞ answer X∞, so the enlarged interval
covers at least as often as the L2 one; it costs one L2 fit more than the L2 bootstrap.

The coverage against known X is measured by ``python -m handeye_bench.bench.coverage`` (README,
"Uncertainty of X").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from handeye_bench.formulations.errors import HandEyeError
from handeye_bench.formulations.geometry import geodesic_deg
from handeye_bench.formulations.motions import Motions
from handeye_bench.formulations.result import Estimate

#: Bootstrap resamples of ``calibrate`` by default (0 = off); its time is measured in the README.
DEFAULT_BOOTSTRAP = 100
DEFAULT_BOOTSTRAP_SEED = 0
LEVEL = 0.95
#: Degrees of freedom of X (rotation 3, translation 3), for the small-sample widening.
X_DOF = 6


@dataclass(frozen=True, eq=False)
class Uncertainty:
    """95 % intervals of X (see the module docstring for each field; degrees and mm).

    ``resamples`` requested, ``used`` that gave an answer, ``seed`` of the generator, ``level``,
    ``inflation`` the small-sample factor applied to the deviations, ``method`` its name. For an L∞ method
    (:func:`enlarged`): ``companion`` the L2 method whose bootstrap the intervals come from, and
    ``offset_deg`` / ``offset_mm`` the distance between the two answers added to its radii (None otherwise)."""

    rotation_deg: float
    translation_mm: float
    rotation_interval_deg: np.ndarray
    translation_interval_mm: np.ndarray
    resamples: int
    used: int
    seed: int
    level: float = LEVEL
    inflation: float = 1.0
    method: str = "bootstrap over motions, centred, HC1-widened"
    companion: str | None = None
    offset_deg: float | None = None
    offset_mm: float | None = None

    def as_dict(self) -> dict[str, object]:
        """The ``--json`` form (``uncertainty``)."""
        return {"rotation_deg": self.rotation_deg, "translation_mm": self.translation_mm,
                "rotation_interval_deg": self.rotation_interval_deg.tolist(),
                "translation_interval_mm": self.translation_interval_mm.tolist(), "level": self.level,
                "resamples": self.resamples, "used": self.used, "seed": self.seed, "inflation": self.inflation,
                "method": self.method, "companion": self.companion, "offset_deg": self.offset_deg,
                "offset_mm": self.offset_mm}


def resample_indices(n: int, resamples: int, seed: int) -> np.ndarray:
    """(resamples, n) motion indices drawn with replacement from ``default_rng(seed)``."""
    return np.random.default_rng(seed).integers(0, n, size=(resamples, n))


def bootstrap(motions: Motions, solve: Callable[[Motions], Estimate], R_hat: np.ndarray, t_hat: np.ndarray,
              to_user: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
              resamples: int, seed: int, length_to_mm: float = 1000.0) -> Uncertainty | None:
    """The :class:`Uncertainty` of the user-frame answer (``R_hat``, ``t_hat``; metres).

    ``solve`` runs the method on a resample of ``motions`` (raising HandEyeError when it refuses the data);
    ``to_user`` maps the method's (R, t) to the user frame. None when fewer than 2 resamples gave an
    answer."""
    idx = resample_indices(motions.n, resamples, seed)
    Rs, ts = _answers((motions.subset(row) for row in idx), solve, to_user)
    if len(Rs) < 2:
        return None
    # centred on the bootstrap mean (module docstring)
    return _spread(Rs, ts, R_hat, t_hat, motions.n, True, resamples, seed, length_to_mm)


def _answers(samples, solve: Callable[[Motions], Estimate],
             to_user: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]) -> tuple[list, list]:
    """The user-frame (R, t) of ``solve`` on each sample of motions; refused (κ_t) or failed ones left out."""
    Rs, ts = [], []
    for m in samples:
        try:
            est = solve(m)
        except HandEyeError:  # a degenerate resample (κ_t): left out
            continue
        if not est.ok:
            continue
        R, t = to_user(est.R, est.t)
        Rs.append(R)
        ts.append(t)
    return Rs, ts


def _spread(Rs: list, ts: list, R_hat: np.ndarray, t_hat: np.ndarray, n: int, centre: bool, resamples: int,
            seed: int, length_to_mm: float, method: str = Uncertainty.method) -> Uncertainty:
    """The :class:`Uncertainty` from the resampled answers (``Rs``, ``ts``) around (``R_hat``, ``t_hat``):
    deviations from their mean (``centre``) or from the answer, HC1-widened (module docstring)."""
    # HC1: √(n / (n − p)); with no more motions than parameters there is no such factor: √n, very wide
    inflation = float(np.sqrt(n / (n - X_DOF))) if n > X_DOF else float(np.sqrt(n))
    delta = Rotation.from_matrix(np.einsum("ji,njk->nik", R_hat, np.asarray(Rs))).as_rotvec(degrees=True)
    d_t = np.asarray(ts) * length_to_mm
    if centre:
        delta, d_t = delta - delta.mean(axis=0), d_t - d_t.mean(axis=0)
    else:
        d_t = d_t - np.asarray(t_hat) * length_to_mm
    d_rot, d_t = inflation * delta, inflation * d_t
    lo_q, hi_q = (1 - LEVEL) / 2, (1 + LEVEL) / 2
    rot_radius = min(float(np.quantile(np.linalg.norm(d_rot, axis=1), LEVEL)), 180.0)  # no angle exceeds 180°
    trans_radius = float(np.quantile(np.linalg.norm(d_t, axis=1), LEVEL))
    rot_iv = np.stack([np.quantile(d_rot, lo_q, axis=0), np.quantile(d_rot, hi_q, axis=0)], axis=1)
    t_hat_mm = np.asarray(t_hat) * length_to_mm
    trans_iv = np.stack([t_hat_mm + np.quantile(d_t, lo_q, axis=0), t_hat_mm + np.quantile(d_t, hi_q, axis=0)],
                        axis=1)
    for a in (rot_iv, trans_iv):
        a.flags.writeable = False
    return Uncertainty(rot_radius, trans_radius, rot_iv, trans_iv, resamples, len(Rs), seed, LEVEL, inflation,
                       method)


def wild_samples(motions: Motions, R: np.ndarray, t: np.ndarray, resamples: int, seed: int):
    """``resamples`` wild-bootstrap samples of ``motions`` around the fit X = (``R``, ``t``) (method frame,
    A X = X B): the hand motions B_i are kept, and each eye motion is rebuilt as A*_i = E_i^{s_i} Â_i from the
    prediction Â_i = X B_i X⁻¹ and the fit's misfit E_i = A_i Â_i⁻¹ (a rigid motion), with Rademacher signs
    s_i = ±1 from ``default_rng(seed)`` (E⁻¹ for −1). Each sample has every motion once, with misfits of the
    size the data show."""
    R_pred = R @ motions.RB @ R.T
    t_pred = motions.tB @ R.T + (t - R_pred @ t)
    R_err = motions.RA @ R_pred.transpose(0, 2, 1)  # A = E Â: R_A = R_E R̂, t_A = R_E t̂ + t_E
    t_err = motions.tA - np.einsum("nij,nj->ni", R_err, t_pred)
    w_err = Rotation.from_matrix(R_err).as_rotvec()
    t_inv = -np.einsum("nji,nj->ni", R_err, t_err)  # the translation of E⁻¹ = (R_Eᵀ, −R_Eᵀ t_E)
    signs = np.random.default_rng(seed).choice([-1.0, 1.0], size=(resamples, motions.n))
    for s in signs:
        R_s = Rotation.from_rotvec(w_err * s[:, None]).as_matrix()
        t_s = np.where(s[:, None] > 0, t_err, t_inv)
        yield Motions(R_s @ R_pred, np.einsum("nij,nj->ni", R_s, t_pred) + t_s, motions.RB, motions.tB)


def wild_bootstrap(motions: Motions, solve: Callable[[Motions], Estimate], est: Estimate,
                   to_user: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]], resamples: int,
                   seed: int, length_to_mm: float = 1000.0) -> Uncertainty | None:
    """The :class:`Uncertainty` of ``est`` (the fit of ``solve`` on ``motions``) from ``solve`` re-run on
    :func:`wild_samples` around it: deviations of the resampled answers from the answer (the samples are
    centred on it by construction), HC1-widened. None when fewer than 2 samples gave an answer."""
    Rs, ts = _answers(wild_samples(motions, est.R, est.t, resamples, seed), solve, to_user)
    if len(Rs) < 2:
        return None
    R_hat, t_hat = to_user(est.R, est.t)
    return _spread(Rs, ts, R_hat, t_hat, motions.n, False, resamples, seed, length_to_mm,
                   "wild bootstrap (Rademacher signs on the misfits), HC1-widened")


def l2_companion(method: str) -> str | None:
    """The L2 method of the same formulation whose bootstrap gives the intervals of the L∞ ``method``
    (``linf-dq`` → ``l2-dq``); None for every other method (its own bootstrap is used)."""
    return "l2-" + method[len("linf-"):] if method.startswith("linf-") else None


def enlarged(motions: Motions, solve_l2: Callable[[Motions], Estimate], R_hat: np.ndarray, t_hat: np.ndarray,
             to_user: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]], resamples: int,
             seed: int, companion: str, length_to_mm: float = 1000.0) -> Uncertainty | None:
    """The :class:`Uncertainty` of an L∞ answer (``R_hat``, ``t_hat``; user frame, metres): the
    :func:`bootstrap` of its L2 companion ``solve_l2`` (named ``companion``), centred on the L2 answer X₂ and
    enlarged by d(X∞, X₂) (module docstring; docs/mathematics.md §13):

    - radii: r_R = r_R,2 + angle(R∞ᵀ R₂) (at most 180°), r_t = r_t,2 + ‖t∞ − t₂‖;
    - per-axis translation: the L2 interval of the true translation, widened to hold t∞ (it holds the truth
      whenever the L2 one does);
    - per-axis rotation: the L2 interval of δ₂ (R = R₂ exp(δ₂)) moved into R∞'s frame by c = log(R∞ᵀ R₂)
      (to first order, R = R∞ exp(c + δ₂)) and widened to hold 0.

    None when the L2 fit fails on the full data or fewer than 2 resamples gave an answer."""
    try:
        est = solve_l2(motions)
    except HandEyeError:
        return None
    if not est.ok:
        return None
    R2, t2 = to_user(est.R, est.t)
    u2 = wild_bootstrap(motions, solve_l2, est, to_user, resamples, seed, length_to_mm)
    if u2 is None:
        return None
    d_deg = float(geodesic_deg(R_hat, R2))
    d_mm = float(np.linalg.norm(np.asarray(t_hat) - t2) * length_to_mm)
    c = Rotation.from_matrix(np.asarray(R_hat).T @ R2).as_rotvec(degrees=True)
    rot_iv = u2.rotation_interval_deg + c[:, None]
    rot_iv = np.stack([np.minimum(rot_iv[:, 0], 0.0), np.maximum(rot_iv[:, 1], 0.0)], axis=1)
    t_hat_mm = np.asarray(t_hat) * length_to_mm
    tiv = u2.translation_interval_mm
    trans_iv = np.stack([np.minimum(tiv[:, 0], t_hat_mm), np.maximum(tiv[:, 1], t_hat_mm)], axis=1)
    for a in (rot_iv, trans_iv):
        a.flags.writeable = False
    return Uncertainty(min(u2.rotation_deg + d_deg, 180.0), u2.translation_mm + d_mm, rot_iv, trans_iv,
                       u2.resamples, u2.used, seed, LEVEL, u2.inflation,
                       f"wild bootstrap of the L2 companion {companion}, HC1-widened, enlarged by its distance to "
                       "the L-inf answer", companion, d_deg, d_mm)
