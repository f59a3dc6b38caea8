"""calibrate's per-motion residuals (``Calibration.motion_errors``) are those of the benchmark's
:func:`handeye_bench.metrics.prediction_errors` to rounding, at every angle (near 0 and near π too)."""

from __future__ import annotations

import numpy as np
import pytest
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.formulations.motions import Motions
from scipy.spatial.transform import Rotation

from handeye_bench.calibration import _prediction_residuals
from handeye_bench.metrics import prediction_errors


def _motions_at_angles(angles: np.ndarray, seed: int) -> Motions:
    """Motions whose prediction error under a nearby X has the given rotation angles (rad)."""
    rng = np.random.default_rng(seed)
    n = len(angles)
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    RB = Rotation.random(n, random_state=seed).as_matrix()
    RA = Rotation.from_rotvec(axes * angles[:, None]).as_matrix() @ RB  # X = I: Â = B, so A = E B
    return Motions(RA, rng.normal(size=(n, 3)), RB, rng.normal(size=(n, 3)))


@pytest.mark.parametrize("seed", range(5))
def test_residuals_match_prediction_errors(seed: int) -> None:
    m = synthetic_motions(20, 0.05, 0.05, seed).motions
    R = Rotation.random(random_state=seed).as_matrix()
    t = np.random.default_rng(seed).normal(size=3) * 0.1
    rot, trans = _prediction_residuals(R, t, m)
    ref = prediction_errors(R, t, m)
    np.testing.assert_allclose(rot, ref["rot_deg"], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(trans, ref["trans_mm"], rtol=1e-12, atol=1e-12)


def test_residuals_are_accurate_near_zero_and_near_pi() -> None:
    angles = np.array([0.0, 1e-9, 1e-6, 0.3, 2.0, np.pi - 1e-6, np.pi - 1e-3])
    m = _motions_at_angles(angles, 3)
    rot, _ = _prediction_residuals(np.eye(3), np.zeros(3), m)
    np.testing.assert_allclose(rot, np.degrees(angles), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(rot, prediction_errors(np.eye(3), np.zeros(3), m)["rot_deg"], rtol=0, atol=1e-9)
