"""Geometry facts of docs/mathematics.md §1 and §4, checked on the project's own functions."""

import numpy as np
import pytest
from handeye_bench.formulations.geometry import (
    cross3,
    dq_from_rt,
    hamilton,
    invert_transform,
    make_transform,
    matrix_from_quat,
    project_so3,
    quat_from_matrix,
    rt_from_dq,
    skew,
)
from handeye_bench.formulations.screw import plucker
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

seeds = st.integers(min_value=0, max_value=2**31 - 1)


def _rand(seed, n=5):
    rng = np.random.default_rng(seed)
    return Rotation.random(n, random_state=rng).as_matrix(), rng.normal(size=(n, 3))


@given(seeds)
@settings(max_examples=30, deadline=None)
def test_hamilton_product_composes_rotations(seed):
    R, _ = _rand(seed, 6)
    p, q = quat_from_matrix(R[:3]), quat_from_matrix(R[3:])
    np.testing.assert_allclose(matrix_from_quat(hamilton(p, q)), R[:3] @ R[3:], atol=1e-12)


def test_quaternion_is_scalar_first_and_nonnegative():
    R = Rotation.from_rotvec([0.0, 0.0, 3.0]).as_matrix()
    q = quat_from_matrix(R)
    assert q[0] >= 0 and abs(q[0] - np.cos(1.5)) < 1e-12 and abs(q[3] - np.sin(1.5)) < 1e-12


def test_skew_is_cross_product():
    rng = np.random.default_rng(0)
    v, u = rng.normal(size=(2, 7, 3))
    np.testing.assert_allclose(np.einsum("nij,nj->ni", skew(v), u), np.cross(v, u), atol=1e-14)


@given(seeds)
@settings(max_examples=30, deadline=None)
def test_dual_quaternion_round_trip_and_unit_constraints(seed):
    R, t = _rand(seed)
    q, qd = dq_from_rt(R, t)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.sum(q * qd, axis=1), 0.0, atol=1e-12)
    R2, t2 = rt_from_dq(q, qd)
    np.testing.assert_allclose(R2, R, atol=1e-12)
    np.testing.assert_allclose(t2, t, atol=1e-12)


def test_dual_quaternion_is_a_homomorphism_up_to_sign():
    R, t = _rand(3, 2)
    T = make_transform(R, t)
    q, qd = dq_from_rt(R, t)
    prod_q = hamilton(q[0], q[1])
    prod_qd = hamilton(q[0], qd[1]) + hamilton(qd[0], q[1])
    T12 = T[0] @ T[1]
    R12, t12 = rt_from_dq(prod_q, prod_qd)
    np.testing.assert_allclose(R12, T12[:3, :3], atol=1e-12)
    np.testing.assert_allclose(t12, T12[:3, 3], atol=1e-12)


def test_project_so3_fixes_reflections():
    M = np.diag([1.0, 1.0, -1.0]) + 0.01
    R = project_so3(M)
    assert np.linalg.det(R) > 0
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    Rtrue, _ = _rand(1, 1)
    np.testing.assert_allclose(project_so3(1.7 * Rtrue[0]), Rtrue[0], atol=1e-12)


def test_invert_transform():
    R, t = _rand(2, 4)
    T = make_transform(R, t)
    np.testing.assert_allclose(invert_transform(T) @ T, np.broadcast_to(np.eye(4), T.shape), atol=1e-12)


def test_screw_parameters_match_dual_quaternion():
    """docs/mathematics.md §4: (cos θ/2, sin θ/2 l) + ε(−d/2 sin θ/2, sin θ/2 m + d/2 cos θ/2 l) = (q, ½ t q),
    for the screw (l, m, θ) formulation S reads off the dual quaternion (screw.plucker) and the pitch d = t·l."""
    R, t = _rand(5, 8)
    l, m, th = plucker(*dq_from_rt(R, t))
    d = np.sum(t * l, axis=1)
    s, c = np.sin(th / 2), np.cos(th / 2)
    q = np.concatenate([c[:, None], s[:, None] * l], axis=1)
    qd = np.concatenate([(-d / 2 * s)[:, None], s[:, None] * m + (d / 2 * c)[:, None] * l], axis=1)
    q_ref, qd_ref = dq_from_rt(R, t)
    np.testing.assert_allclose(q, q_ref, atol=1e-12)
    np.testing.assert_allclose(qd, qd_ref, atol=1e-12)
    # The point p = m-derived closest point satisfies (I − R) p + d l = t.
    p = np.cross(l, m)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", np.eye(3) - R, p) + d[:, None] * l, t, atol=1e-10)


def test_cross3_gives_np_cross_floats_row_wise_and_broadcast():
    """geometry.cross3 (the screw moments' cross products) is np.cross bit for bit, on (N, 3) rows and
    broadcast stacks, over lengths from 1e-3 to 1e3."""
    rng = np.random.default_rng(7)
    for shape in ((1, 3), (10, 3), (4, 5, 3)):
        u = rng.standard_normal(shape) * rng.uniform(1e-3, 1e3, shape)
        v = rng.standard_normal(shape)
        assert np.array_equal(cross3(u, v), np.cross(u, v))
    assert cross3(rng.standard_normal((6, 3)), np.array([0.0, 0.0, 1.0])).shape == (6, 3)


def test_dq_from_rt_is_one_path_for_any_stack_shape():
    """A single (R, t), a stack and a (2, n) stack give the same floats per motion (one element-wise path),
    equal to ½ (0, t) q by the Hamilton product; R and t that do not pair up are refused."""
    R, t = _rand(11, 6)
    q, qd = dq_from_rt(R, t)
    tq = np.concatenate([np.zeros((6, 1)), t], axis=1)
    np.testing.assert_allclose(qd, 0.5 * hamilton(tq, q), atol=1e-15)
    q0, qd0 = dq_from_rt(R[0], t[0])
    assert q0.shape == qd0.shape == (4,) and np.array_equal(q0, q[0]) and np.array_equal(qd0, qd[0])
    q2, qd2 = dq_from_rt(R.reshape(2, 3, 3, 3), t.reshape(2, 3, 3))
    assert np.array_equal(q2.reshape(6, 4), q) and np.array_equal(qd2.reshape(6, 4), qd)
    with pytest.raises(ValueError, match="do not pair up"):
        dq_from_rt(R, t[:5])
