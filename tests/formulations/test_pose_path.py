"""The lean poses → X path gives the bits of the straightforward array code it replaced: each step is
checked against that code (written out here) on random data, including eye-to-hand, all pairs, motions
near π and rotations that are not exactly orthonormal."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from handeye_bench.bench.synthetic import synthetic_motions, synthetic_poses
from handeye_bench.formulations import dualquat, formulation, geometry
from handeye_bench.formulations.blocks import quaternion_scale
from handeye_bench.formulations.geometry import invert_transform, make_transform
from handeye_bench.formulations.motions import motions_from_poses, pose_pairs
from scipy.spatial.transform import Rotation

from handeye_bench.calibration import check_poses


def reference_invert(T: np.ndarray) -> np.ndarray:
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    return make_transform(Rt, -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3]))


def reference_motions(hand, eye, setup, pairs):
    b_abs = hand if setup == "eye-in-hand" else reference_invert(hand)
    ij = pose_pairs(len(hand), pairs)
    i, j = ij[:, 0], ij[:, 1]
    return eye[j] @ reference_invert(eye[i]), reference_invert(b_abs[j]) @ b_abs[i]


def reference_screw_blocks(u, ud, v, vd):
    def put_skew(S, w):
        S[:, 0, 1], S[:, 0, 2], S[:, 1, 0] = -w[:, 2], w[:, 1], w[:, 2]
        S[:, 1, 2], S[:, 2, 0], S[:, 2, 1] = -w[:, 0], -w[:, 1], w[:, 0]

    C = np.zeros((len(u), 6, 8))
    for rows, p, m in ((slice(0, 3), u - v, u + v), (slice(3, 6), ud - vd, ud + vd)):
        C[:, rows, 0] = p
        put_skew(C[:, rows, 1:4], m)
    C[:, 3:, 4] = u - v
    C[:, 3:, 5:8] = C[:, :3, 1:4]
    return C


def reference_recover(x):
    n = np.sqrt(x[:4] @ x[:4])
    q, qd = x[:4] / n, x[4:8] / n
    qd = qd - (q @ qd) * q
    w, v, wd, vd = q[0], q[1:], qd[0], qd[1:]
    cross = np.array([vd[1] * v[2] - vd[2] * v[1], vd[2] * v[0] - vd[0] * v[2], vd[0] * v[1] - vd[1] * v[0]])
    return geometry.matrix_from_unit_quat(q), 2.0 * (w * vd - wd * v - cross)


def noisy_poses(n: int, seed: int, sigma: float = 1e-4):
    p = synthetic_poses(n, 0.01, 0.001, seed=seed)
    rng = np.random.default_rng(seed)
    hand = p.hand.copy()
    hand[:, :3, :3] += rng.normal(scale=sigma * 1e-4, size=(n, 3, 3))  # off SO(3) by ~1e-8
    return hand, p.eye


@pytest.mark.parametrize("setup", ["eye-in-hand", "eye-to-hand"])
@pytest.mark.parametrize("pairs", ["consecutive", "all"])
def test_motions_from_poses_match_pairwise_products(setup: str, pairs: str) -> None:
    for seed in range(4):
        hand, eye = noisy_poses(7 + seed, seed)
        m = motions_from_poses(hand, eye, setup, pairs)
        A, B = reference_motions(hand, eye, setup, pairs)
        for got, want in ((m.RA, A[:, :3, :3]), (m.tA, A[:, :3, 3]), (m.RB, B[:, :3, :3]), (m.tB, B[:, :3, 3])):
            assert np.array_equal(got, want)


def test_near_pi_motions_take_the_pairing_rule_either_way() -> None:
    rng = np.random.default_rng(3)
    n = 9
    axes = rng.normal(size=(n, 3))
    steps = Rotation.from_rotvec(axes / np.linalg.norm(axes, axis=1, keepdims=True) * (np.pi - 0.03))
    R = [Rotation.identity()]
    for k in range(1, n):  # every other consecutive hand motion turns by π − 0.03
        R.append(R[-1] * (steps[k] if k % 2 else Rotation.from_rotvec(0.3 * axes[k])))
    hand = make_transform(Rotation.concatenate(R).as_matrix(), rng.normal(size=(n, 3)))
    eye = make_transform(Rotation.random(n, random_state=4).as_matrix(), rng.normal(size=(n, 3)))
    m = motions_from_poses(hand, eye)
    assert np.max(np.concatenate(m.angles)) > np.pi - 0.1  # some motions are near π
    plain = dataclasses.replace(m)
    with pytest.warns(UserWarning, match="near-pi rule"):
        joint = m.dual_quaternions
    with pytest.warns(UserWarning, match="near-pi rule"):
        for a, b in zip(joint, plain.dual_quaternions, strict=True):
            assert np.array_equal(a, b)


def test_screw_blocks_recovery_and_residuals_match_array_code() -> None:
    rng = np.random.default_rng(5)
    for n in (1, 4, 30):
        u, ud, v, vd = (rng.normal(size=(n, 3)) for _ in range(4))
        assert np.array_equal(dualquat.screw_blocks(u, ud, v, vd), reference_screw_blocks(u, ud, v, vd))
    for _ in range(200):
        x = rng.normal(size=9) * 10.0 ** rng.integers(-3, 3)
        R, t = dualquat.recover(x)
        R0, t0 = reference_recover(x)
        assert np.array_equal(R, R0) and np.array_equal(t, t0)
        assert quaternion_scale(x) == float(np.linalg.norm(x[:4]))
    blocks = formulation("dq").build(synthetic_motions(12, 0.01, 0.001, 2).motions)
    x = rng.normal(size=9)
    r = np.einsum("nij,j->ni", blocks.C, x[:8]) - blocks.d
    assert np.array_equal(blocks.residuals(x), np.linalg.norm(r, axis=1) / float(np.linalg.norm(x[:4])))


def test_inverse_is_the_reference_inverse() -> None:
    T = make_transform(Rotation.random(6, random_state=1).as_matrix(), np.arange(18.0).reshape(6, 3))
    assert np.array_equal(invert_transform(T), reference_invert(T))
    assert np.array_equal(invert_transform(T[0]), reference_invert(T[0]))




def test_a_pose_last_row_off_zero_keeps_the_rotation_test() -> None:
    """Poses whose last row is 9e-11 off (0, 0, 0, 1) pass the pose check, but with millimetre translations
    their motion rotations are ~3e-7 off orthonormal: the quaternions must come from scipy's orthogonalising
    path (the nearest rotation), not from the 1e-9 shortcut (once skipped on a bound that ignored the last row)."""
    p = synthetic_poses(12, 0.01, 0.001, seed=3)
    hand, eye = p.hand.copy(), p.eye.copy()
    for T in (hand, eye):
        T[:, :3, 3] *= 1e3  # millimetres
        T[:, 3, :3] = 9e-11
    check_poses(hand, eye)  # accepted
    m = motions_from_poses(hand, eye, "eye-in-hand", "all")
    R = np.concatenate([m.RA, m.RB])
    assert geometry.rotation_error(R) > 1e-8  # the case the shortcut got wrong
    a, _, b, _ = m.dual_quaternions
    q = np.concatenate([a, b])
    assert np.abs(np.linalg.norm(q, axis=1) - 1.0).max() < 1e-12
    assert np.abs(geometry.matrix_from_unit_quat(q) - geometry.project_so3(R)).max() < 1e-9


def test_motions_from_poses_build_the_motions_the_checked_constructor_would() -> None:
    """motions_from_poses skips the Motions constructor's checks on products it has checked itself
    (Motions._built): every field is the one the constructor gives, and a product that is not finite (a
    translation that overflows) still raises the constructor's error naming the array."""
    from handeye_bench.formulations.errors import HandEyeError
    from handeye_bench.formulations.motions import Motions

    hand, eye = noisy_poses(6, 1)
    for setup in ("eye-in-hand", "eye-to-hand"):
        m = motions_from_poses(hand, eye, setup, "all")
        ref = Motions(m.RA, m.tA, m.RB, m.tB, m.pairs, poses=m.poses)
        for f in dataclasses.fields(Motions):
            a, b = getattr(m, f.name), getattr(ref, f.name)
            assert (a is b) or (a == b), f.name
        assert m.kappa == ref.kappa
    big = eye.copy()
    big[:, :3, 3] = 1e308  # finite poses whose relative motions overflow
    with pytest.raises(HandEyeError, match="motion array tA contains NaN or Inf"):
        motions_from_poses(hand, big)
