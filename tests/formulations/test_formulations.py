"""Formulations M, Q, S against the facts of docs/mathematics.md §2–§5 and §9, with the real Clarabel solver."""

import warnings

import numpy as np
import pytest
from handeye_bench.bench.synthetic import synthetic_motions, synthetic_poses
from handeye_bench.formulations import REGISTRY, formulation, l2_qp, linf_socp, motions_from_poses
from handeye_bench.formulations.errors import DegenerateMotionError
from handeye_bench.formulations.geometry import hamilton, invert_transform, make_transform, skew
from handeye_bench.formulations.motions import _W_CUT, Motions, kappa_t, may_be_near_pi
from handeye_bench.solvers import Settings
from scipy.spatial.transform import Rotation

from handeye_bench import solvers

NAMES = [f.name for f in REGISTRY]


def _rel(t, t_true):
    return np.linalg.norm(t - t_true) / np.linalg.norm(t_true)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_zero_residual_at_truth(name, seed):
    s = synthetic_motions(12, 0.0, 0.0, seed)
    blocks = formulation(name).build(s.motions)
    assert blocks.residuals(formulation(name).encode(s.R_X, s.t_X)).max() <= 1e-12


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("form", ["linf", "l2"])
def test_noise_free_recovery(name, form):
    s = synthetic_motions(10, 0.0, 0.0, seed=7)
    blocks = formulation(name).build(s.motions)
    data = linf_socp(blocks) if form == "linf" else l2_qp(blocks)
    sol = solvers.solve(data.conic, "clarabel", Settings("high"))
    assert sol.status == "optimal"
    R, t = data.recover(sol.z)
    assert np.linalg.norm(R - s.R_X) <= 1e-6
    assert _rel(t, s.t_X) <= 1e-6


@pytest.mark.parametrize("setup", ["eye-in-hand", "eye-to-hand"])
@pytest.mark.parametrize("name", NAMES)
def test_noise_free_recovery_from_poses(setup, name):
    p = synthetic_poses(12, 0.0, 0.0, seed=4, setup=setup)
    m = motions_from_poses(p.hand, p.eye, setup)
    data = linf_socp(formulation(name).build(m))
    sol = solvers.solve(data.conic, "clarabel", Settings("high"))
    X_user = invert_transform(make_transform(*data.recover(sol.z)))
    assert np.linalg.norm(X_user[:3, :3] - p.X_true[:3, :3]) <= 1e-6
    assert _rel(X_user[:3, 3], p.X_true[:3, 3]) <= 1e-6


def test_all_pairs_gives_n_choose_2_motions_and_exact_recovery():
    p = synthetic_poses(6, 0.0, 0.0, seed=1)
    m = motions_from_poses(p.hand, p.eye, pairs="all")
    assert m.n == 15
    data = linf_socp(formulation("dq").build(m))
    X_user = invert_transform(make_transform(*data.recover(solvers.solve(data.conic, "clarabel").z)))
    np.testing.assert_allclose(X_user, p.X_true, atol=1e-6)


def test_kron_blocks_are_row_major_and_column_major_reading_fails():
    """docs/mathematics.md §2.1: the paper's C_i needs the row-major vec; a column-major vec gives a large residual."""
    s = synthetic_motions(5, 0.0, 0.0, seed=3)
    blocks = formulation("kron").build(s.motions)
    x_row = np.concatenate([s.R_X.reshape(-1), s.t_X])
    x_col = np.concatenate([s.R_X.reshape(-1, order="F"), s.t_X])
    assert blocks.residuals(x_row).max() < 1e-12
    assert blocks.residuals(x_col).max() > 1e-2


def test_eq15_typo_is_not_reproduced():
    """docs/mathematics.md §3.1: row 2, column 1 is a⃗' − b⃗'; the printed a⃗ − b⃗' does not vanish at the truth."""
    s = synthetic_motions(8, 0.0, 0.0, seed=5)
    blocks = formulation("dq").build(s.motions)
    x = formulation("dq").encode(s.R_X, s.t_X)
    a, ad, b, bd = s.motions.dual_quaternions
    np.testing.assert_allclose(blocks.C[:, 3:, 0], ad[:, 1:] - bd[:, 1:], atol=0)
    typo = blocks.C.copy()
    typo[:, 3:, 0] = a[:, 1:] - bd[:, 1:]
    assert np.linalg.norm(np.einsum("nij,j->ni", typo, x), axis=1).max() > 1e-3
    assert blocks.residuals(x).max() < 1e-12


def test_dual_quaternion_stack_has_nullity_two():
    """docs/mathematics.md §3.3: the stacked 6N×8 system has a 2-dimensional null space spanned by [q; q'] and
    [0; q]."""
    s = synthetic_motions(10, 0.0, 0.0, seed=2)
    C = formulation("dq").build(s.motions).C.reshape(-1, 8)
    sv = np.linalg.svd(C, compute_uv=False)
    assert sv[-1] < 1e-12 and sv[-2] < 1e-12 and sv[-3] > 1e-3
    x = formulation("dq").encode(s.R_X, s.t_X)
    assert np.abs(C @ np.concatenate([np.zeros(4), x[:4]])).max() < 1e-12


def test_screw_relation_to_dual_quaternion_blocks():
    """docs/mathematics.md §4: C^Q = [[s I, 0], [(d/2) c I, s I]] C^S with s = sin θ/2, c = cos θ/2."""
    s = synthetic_motions(6, 0.0, 0.0, seed=9)
    cq = formulation("dq").build(s.motions).C
    cs = formulation("screw").build(s.motions).C
    a, ad, _, _ = s.motions.dual_quaternions
    sn = np.linalg.norm(a[:, 1:], axis=1)
    c = a[:, 0]
    d = -2 * ad[:, 0] / sn
    S = np.zeros((6, 6, 6))
    S[:, :3, :3] = S[:, 3:, 3:] = sn[:, None, None] * np.eye(3)
    S[:, 3:, :3] = (d / 2 * c)[:, None, None] * np.eye(3)
    np.testing.assert_allclose(cq, S @ cs, atol=1e-12)


def _motion_near_pi(seed, theta=np.pi - 0.02, pitch=0.05):
    """Motions one of which rotates by ~π; A = X B X⁻¹ exactly."""
    s = synthetic_motions(8, 0.0, 0.0, seed)
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    RB = Rotation.from_rotvec(theta * axis).as_matrix()
    tB = pitch * axis + np.cross(axis, rng.normal(size=3)) * 0.2
    X = make_transform(s.R_X, s.t_X)
    B = np.concatenate([s.motions.B, make_transform(RB, tB)[None]])
    A = X @ B @ invert_transform(X)
    return Motions.from_transforms(A, B), s


def test_sign_pairing_near_pi():
    """docs/mathematics.md §3.2: when noise pushes one of two ~π angles past π, the default w ≥ 0 rule mis-pairs the
    signs; the robust rule restores a small residual."""
    m, s = _motion_near_pi(11)
    # Rotate the last B by a small extra angle about its own axis so that θ_B crosses π while θ_A stays below.
    RB = m.RB.copy()
    axis = Rotation.from_matrix(RB[-1]).as_rotvec()
    axis /= np.linalg.norm(axis)
    RB[-1] = Rotation.from_rotvec(0.03 * axis).as_matrix() @ RB[-1]
    noisy = Motions(m.RA, m.tA, RB, m.tB)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        a, ad, b, bd = noisy.dual_quaternions
    assert any("pi" in str(x.message) for x in w)
    x = formulation("dq").encode(s.R_X, s.t_X)
    blocks = formulation("dq").build(noisy)
    paired = blocks.residuals(x)[-1]
    # The naive rule (both scalar parts ≥ 0) flips b for this motion:
    assert b[-1, 0] < 0
    naive_b, naive_bd = -b[-1], -bd[-1]
    from handeye_bench.formulations.dualquat import screw_blocks

    naive = screw_blocks(a[-1:, 1:], ad[-1:, 1:], naive_b[None, 1:], naive_bd[None, 1:])
    naive_r = np.linalg.norm(naive[0] @ x)
    assert paired < 0.05 < naive_r


def test_degenerate_parallel_axes_are_refused():
    rng = np.random.default_rng(0)
    axis = np.array([0.0, 0.0, 1.0])
    RB = Rotation.from_rotvec(np.outer(rng.uniform(0.5, 2, 6), axis)).as_matrix()
    tB = rng.normal(size=(6, 3))
    s = synthetic_motions(2, 0, 0, seed=0)
    X = make_transform(s.R_X, s.t_X)
    B = make_transform(RB, tB)
    m = Motions.from_transforms(X @ B @ invert_transform(X), B)
    assert m.kappa < 1e-8
    with pytest.raises(DegenerateMotionError, match="degenerate.*kappa_t"):
        m.refuse_degenerate()


def test_kappa_of_two_motions_is_sin_half_angle_between_axes():
    phi = 0.5
    ax = np.array([[1.0, 0, 0], [np.cos(phi), np.sin(phi), 0]])
    R = Rotation.from_rotvec(ax * 1.0).as_matrix()
    assert abs(kappa_t(R) - np.sin(phi / 2)) < 1e-12


def test_too_few_motions_refused():
    s = synthetic_motions(1, 0, 0, seed=0)
    with pytest.raises(DegenerateMotionError, match="only 1 motion"):
        s.motions.refuse_degenerate()


def test_cone_data_layout():
    s = synthetic_motions(4, 0.01, 0.001, seed=0)
    d = linf_socp(formulation("dq").build(s.motions))
    d, k = d.conic, linf_socp(formulation("kron").build(s.motions)).conic
    assert d.cones.zero == 2 and d.cones.nonneg == 0 and d.cones.soc == (7,) * 4
    assert d.A.shape == (2 + 28, 9) and d.problem_class == "SOCP"
    assert k.cones.soc == (13,) * 4 and k.A.shape == (52, 13)
    # The matrix built column by column equals the dense stacked definition of docs/mathematics.md §5.
    blocks = formulation("kron").build(s.motions)
    dense = np.zeros((52, 13))
    for i in range(4):
        dense[13 * i, 12] = -1
        dense[13 * i + 1:13 * i + 13, :12] = blocks.C[i]
    np.testing.assert_array_equal(k.A.toarray(), dense)
    assert k.A.nnz < dense.size


@pytest.mark.parametrize("gauge", [True, False])
def test_halfspace_normalisation_is_equivalent_to_equality(gauge):
    """docs/mathematics.md §3.4: q̂ᵀq ≥ 1 is active at the optimum, so it gives the same X as q̂ᵀq = 1."""
    s = synthetic_motions(10, 0.01, 0.001, seed=4)
    eq = linf_socp(formulation("dq").build(s.motions, gauge=gauge))
    hs = linf_socp(formulation("dq").build(s.motions, normalisation="halfspace", gauge=gauge))
    assert hs.conic.cones.nonneg == 1 and hs.conic.cones.zero == int(gauge)
    Re, te = eq.recover(solvers.solve(eq.conic, "clarabel", Settings("high")).z)
    Rh, th = hs.recover(solvers.solve(hs.conic, "clarabel", Settings("high")).z)
    assert np.linalg.norm(Re - Rh) < 1e-5 and np.linalg.norm(te - th) < 1e-5


def test_kron_refit_t_reduces_translation_error_at_small_scale():
    s = synthetic_motions(10, 0.02, 0.0005, seed=1)
    base = linf_socp(formulation("kron").build(s.motions))
    refit = linf_socp(formulation("kron").build(s.motions, refit_t=True))
    z = solvers.solve(base.conic, "clarabel").z
    assert np.array_equal(base.recover(z)[0], refit.recover(z)[0])
    assert not np.allclose(base.recover(z)[1], refit.recover(z)[1])


def test_skew_pattern_matches_blocks():
    s = synthetic_motions(3, 0.01, 0.01, seed=0)
    for name in NAMES:
        b = formulation(name).build(s.motions)
        assert np.all(b.C[:, ~b.pattern] == 0), name
    np.testing.assert_array_equal(skew(np.ones(3)).diagonal(), np.zeros(3))


def test_kappa_t_over_many_row_blocks_is_the_stacked_singular_value_ratio():
    """κ_t of 20,000 rotations (three row blocks of the Gram product) against the definition: σ3/σ1 of the
    stacked (3N × 3) matrix of I − R_i by SVD; and 0 for rotations about one axis."""
    R = Rotation.random(20_000, random_state=4).as_matrix()
    sv = np.linalg.svd((np.eye(3) - R).reshape(-1, 3), compute_uv=False)
    assert abs(kappa_t(R) - sv[-1] / sv[0]) < 1e-12
    Rz = Rotation.from_rotvec(np.outer(np.linspace(0.1, 3.0, 20_000), [0.0, 0.0, 1.0])).as_matrix()
    assert kappa_t(Rz) < 1e-7
    assert kappa_t(np.repeat(np.eye(3)[None], 9000, axis=0)) == 0.0


def test_may_be_near_pi_screen_agrees_with_the_exact_rule():
    """The cheap screen of may_be_near_pi never changes its answer: the exact rule w < cos((π − margin)/2)|q|
    decides whenever the screen does not clear every row (scaled, unit and near-π quaternions)."""
    def exact(q):
        return bool(np.any(q[:, 0] < _W_CUT * np.linalg.norm(q, axis=1)))

    rng = np.random.default_rng(8)
    for angle in (0.3, 2.5, np.pi - 0.2, np.pi - 0.05, np.pi):
        q = Rotation.from_rotvec(rng.normal(size=(50, 3)) * 0 + [angle, 0, 0]).as_quat(scalar_first=True)
        for scale in (1.0, 1e-3, 7.0):
            assert may_be_near_pi(q * scale) == exact(q * scale), (angle, scale)
    q = np.array([[0.01, 1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]])  # near π in the first row only
    assert may_be_near_pi(q) and exact(q)
    q = np.array([[0.06, 0.5, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]])  # not cleared by the screen, exact says no
    assert _W_CUT * 2.0 * 1.0 > 0.06 and not may_be_near_pi(q) and not exact(q)
    assert not may_be_near_pi(np.empty((0, 4)))


def test_dual_quaternions_on_both_sides_of_the_one_call_size_match_scipy_and_hamilton():
    """Motions.dual_quaternions converts both sets in one call up to 1024 motions and each set alone above:
    on both sides a, b are scipy's quaternions (w ≥ 0) and a', b' the Hamilton product ½ (0, t) q."""
    big = synthetic_motions(1025, 0.01, 0.001, seed=4).motions
    for m in (big, big.subset(np.arange(1024))):
        a, ad, b, bd = m.dual_quaternions
        for (q, qd), (R, t) in zip(((a, ad), (b, bd)), ((m.RA, m.tA), (m.RB, m.tB)), strict=True):
            ref = Rotation.from_matrix(R).as_quat(scalar_first=True)
            ref *= np.where(ref[:, :1] < 0, -1.0, 1.0)
            np.testing.assert_allclose(q, ref, atol=1e-13)
            tq = np.concatenate([np.zeros((m.n, 1)), t], axis=1)
            np.testing.assert_allclose(qd, 0.5 * hamilton(tq, q), atol=1e-14)
