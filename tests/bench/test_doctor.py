"""The data doctor: each mistake found and named on data built with it, not found on the same data without it;
the corrections it suggests (PoseFixes and the calibrate flags) undo the mistakes; the hook refuses; CLI exits."""

import functools
import json

import numpy as np
import pytest
from handeye_bench.bench import doctor_study as study
from handeye_bench.bench.cli import main
from handeye_bench.bench.synthetic import synthetic_poses
from handeye_bench.formulations.geometry import dq_from_rt, invert_transform, make_transform
from handeye_bench.formulations.motions import DEFAULT_MIN_KAPPA, kappa_t, motions_from_poses
from scipy.spatial.transform import Rotation

import handeye_bench
from handeye_bench import DataMistakeError, PoseFixes, calibration, diagnose
from handeye_bench.doctor import refuse_mistakes
from handeye_bench.doctor_checks import (
    NEAR_PI_W,
    best_next_axis,
    fit_chains,
    median,
    pair_values,
    pairs_of_both,
    partners,
    pose_dq,
    pose_dq_stacked,
    unit_axes_gram,
    unordered_partners,
    vectors_by_chain,
)
from tests.library.test_datasets import write_csv

SEED = 7


@pytest.mark.parametrize("trial", [2, 5])  # σ = 0.02 / 0.05 rad, eye-in-hand / eye-to-hand
@pytest.mark.parametrize("mistake", list(study.MISTAKES))
def test_each_mistake_is_found_and_named(tmp_path, mistake, trial):
    hand, eye, setup, quats, code, samples = study.MISTAKES[mistake](trial, SEED, tmp_path)
    d = diagnose(hand, eye, setup=setup, quaternions=quats)
    assert not d.ok
    f = next(f for f in d.mistakes if f.code == code)
    assert samples is None or set(f.samples) == set(samples)
    assert len(f.line().splitlines()) == 1 and f.ratio >= 3.0


@pytest.mark.parametrize("trial", [2, 5])
@pytest.mark.parametrize("n", [11, 15])
def test_clean_sessions_have_no_mistake(trial, n):
    s, _ = study._session(trial, SEED, n)
    d = diagnose(s.hand, s.eye, setup=s.setup)
    assert d.ok, d.lines()
    assert d.codes("info") == ("identifiability",)
    assert all(h.ratio < 3.0 for h in d.hypotheses)  # every correction tried fits worse or no better


@pytest.mark.parametrize(("folder", "setup"), [("moveit", "eye-to-hand"), ("camodocal", "eye-to-hand")])
def test_shipped_recordings(folder, setup):
    hand, eye = handeye_bench.load_poses(f"@datasets/{folder}/" + study.SHIPPED[folder][0])
    assert diagnose(hand, eye, setup=setup).ok
    other = "eye-in-hand"
    d = diagnose(hand, eye, setup=other)  # the case: the recording solved with the default setup
    assert d.codes("error") == ("setup-or-inverted-eye",) and "--setup eye-to-hand" in d.mistakes[0].message


def test_units_are_named_per_side_and_the_fix_undoes_them():
    s = synthetic_poses(15, 0.01, 0.001, SEED)
    for side, unit, scale in (("eye", "mm", 1000.0), ("hand", "cm", 100.0)):
        hand, eye = s.hand.copy(), s.eye.copy()
        (eye if side == "eye" else hand)[:, :3, 3] *= scale
        f = diagnose(hand, eye).mistakes[0]
        assert f.code == "units" and f"--{side}-unit {unit}" in f.message
        assert diagnose(hand, eye, fixes=f.fixes).ok
    both = s.hand.copy(), s.eye.copy()
    both[0][:, :3, 3] *= 1000.0
    both[1][:, :3, 3] *= 1000.0
    assert "units" not in diagnose(*both).codes()  # consistent millimetres: X comes out in millimetres


def test_degenerate_motions_and_the_next_motion():
    rng = np.random.default_rng(0)
    axis = np.array([0.0, 0.0, 1.0])
    R = Rotation.from_rotvec(np.outer(rng.uniform(0.3, 2.0, 8), axis)).as_matrix()  # one rotation axis
    hand = make_transform(R, rng.normal(size=(8, 3)) * 0.3)
    X = make_transform(Rotation.random(random_state=1).as_matrix(), [0.1, 0.0, 0.05])
    eye = invert_transform(X) @ invert_transform(hand) @ make_transform(np.eye(3), [0.6, 0.1, 0.0])
    d = diagnose(hand, eye)
    assert "degenerate" in d.codes("error")
    # the weakest direction is the common axis (in the end-effector frame); the next axis lies across it
    assert abs(abs(d.weakest_direction @ axis) - 1.0) < 1e-6 and abs(d.next_axis @ axis) < 0.2 and d.next_kappa > 0.3
    G = unit_axes_gram(R)
    u, k = best_next_axis(G)
    assert k > kappa_t(R) + 0.3


def test_invariants_agree_for_any_x():
    s = synthetic_poses(6, 0.0, 0.0, SEED)
    th, d, _ = pair_values(pose_dq(np.concatenate([s.hand, s.eye])), *pairs_of_both(6))
    n = len(th) // 2
    (th, te), (dh, de) = (th[:n], th[n:]), (d[:n], d[n:])
    assert np.isfinite(dh).sum() > n // 2 and np.array_equal(np.isfinite(dh), np.isfinite(de))
    assert np.allclose(th, te, atol=1e-6) and np.allclose(dh[np.isfinite(dh)], de[np.isfinite(dh)], atol=1e-6)


@pytest.mark.parametrize("P", [3, 4, 11, 17, 18, 19, 40])
def test_unordered_partners_hold_each_pair_of_partners_once_and_keep_every_median(P):
    # the doctor takes its medians over each pair once: exact only because partners() holds every pair twice
    i, j = partners(P)
    iu, ju, full = unordered_partners(P)
    assert (iu < ju).all() and len(set(zip(iu.tolist(), ju.tolist(), strict=True))) == len(iu)
    assert np.array_equal(np.minimum(i, j), iu[full]) and np.array_equal(np.maximum(i, j), ju[full])
    assert np.bincount(full).tolist() == [2] * len(iu)
    rng = np.random.default_rng(P)
    for n in (len(iu), len(iu) - 1):  # an even and an odd count
        v = rng.random(n)
        assert median(v[np.concatenate([np.arange(n), np.arange(n)])]) == median(v) == float(np.median(v))


def test_pose_quaternions_are_scipys_and_their_dual_parts_dq_from_rts():
    R = Rotation.random(3000, random_state=np.random.default_rng(SEED)).as_matrix()
    # the four branches of Shepperd's formula, at and near their boundaries (180° about each axis, identity)
    special = np.stack([np.eye(3), np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1])])
    R = np.concatenate([R, special, Rotation.from_rotvec([[np.pi - 1e-9, 0, 0], [0, 0, 1e-12]]).as_matrix()])
    T = make_transform(R, np.random.default_rng(1).normal(size=(len(R), 3)))
    x = pose_dq_stacked(T)
    q, qd = dq_from_rt(R, T[:, :3, 3])
    assert (x[:, 0] >= 0).all()
    np.testing.assert_allclose(x[:, :4], q, rtol=0, atol=1e-15)
    np.testing.assert_allclose(x[:, 4:], qd, rtol=0, atol=1e-14)
    assert np.array_equal(pose_dq(T), x)  # measured: rotations to 1e-9
    T[5, :3, :3] *= 1.0 + 1e-7  # not a rotation to 1e-9: scipy's orthogonalising path, not Shepperd's formula
    q2, qd2 = dq_from_rt(T[:, :3, :3], T[:, :3, 3])
    assert np.array_equal(pose_dq(T), np.concatenate([q2, qd2], axis=1))
    assert np.allclose(q2[5], q[5], atol=1e-6) and not np.array_equal(pose_dq(T, valid=True), pose_dq(T))


@pytest.mark.parametrize("setup", ["eye-in-hand", "eye-to-hand"])
def test_pair_values_and_chain_fits_agree_with_a_plain_loop_over_the_pairs(setup):
    # the one pair layer (Gram matrices of the dual quaternions) against each pair's relative motion formed as
    # matrices and read by scipy's Rotation: θ, the pitch along the axis, and the motion quaternions' vector parts
    s = synthetic_poses(11, 0.02, 0.002, SEED, setup=setup)
    T = np.concatenate([s.hand, s.eye])
    i, j = pairs_of_both(11)
    th, d, V = pair_values(pose_dq(T), i, j)
    for k, (a, b) in enumerate(zip(i.tolist(), j.tolist(), strict=True)):
        left = T[b] @ invert_transform(T[a])  # T_j T_i⁻¹: axis in the frame the poses are expressed in
        right = invert_transform(T[b]) @ T[a]  # T_j⁻¹ T_i: axis in the poses' own frame
        rl, rr = Rotation.from_matrix(left[:3, :3]), Rotation.from_matrix(right[:3, :3])
        assert abs(th[k] - rl.magnitude()) < 1e-7  # (arccos near 1: θ's own rounding, ~1e-8 at θ ~ 0)
        ql, qr = rl.as_quat(canonical=True), rr.as_quat(canonical=True)  # scalar last, w ≥ 0
        assert abs(V[0, k] - ql[3]) < 1e-14
        np.testing.assert_allclose(V[4:7, k], ql[:3], rtol=0, atol=1e-14)
        np.testing.assert_allclose(V[1:4, k], qr[:3], rtol=0, atol=1e-14)
        if th[k] >= 0.1:
            axis = rl.as_rotvec() / rl.magnitude()
            assert abs(d[k] - axis @ left[:3, 3]) < 1e-12 * max(1.0, abs(d[k]))
        else:
            assert np.isnan(d[k])
    # the chain fits: Kabsch of R_X per chain by an explicit SVD over the pairs, one refit without gross outliers
    n = len(i) // 2
    vA, w_eye = V[4:7, n:], V[0, n:]
    ref = []
    for vB in (V[1:4, :n], V[4:7, :n]):  # eye-in-hand: right; eye-to-hand: left
        use = np.minimum(w_eye, V[0, :n]) > NEAR_PI_W
        for _ in range(2):
            U, _, Vt = np.linalg.svd(vA[:, use] @ vB[:, use].T)
            R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
            res = np.minimum(np.linalg.norm(vA - R @ vB, axis=0), np.linalg.norm(vA + R @ vB, axis=0))
            if res.max() <= 6 * np.median(res) + 1e-12:
                break
            use &= res <= 3 * np.median(res) + 1e-12
        ref.append(res)
    scores, res = fit_chains(*vectors_by_chain(V, n))
    np.testing.assert_allclose(res, ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(scores, np.median(ref, axis=1), rtol=0, atol=1e-12)
    declared = 0 if setup == "eye-in-hand" else 1
    assert 10 * scores[declared] < scores[1 - declared]


def test_implausible_translations_are_refused_and_plausible_ones_are_not():
    s = synthetic_poses(11, 0.002, 0.001, SEED)
    assert not any(f.code == "implausible-translation" for f in diagnose(s.hand, s.eye).findings)
    huge = s.hand.copy()
    huge[:, :3, 3] *= 1e9  # one scale on the hand side: its pitches still agree in ratio with no unit
    with pytest.raises(DataMistakeError, match=r"implausible-translation: hand pose \d+ lies .* m from"):
        handeye_bench.calibrate(huge, s.eye)
    both = s.eye.copy()
    both[:, :3, 3] *= 1e9
    d = diagnose(huge, both)
    assert {f.samples[0] for f in d.mistakes if f.code == "implausible-translation"} and not d.ok


def test_calibrate_refuses_a_mistake_unless_ignored_and_applies_fixes():
    calibrate = functools.partial(handeye_bench.calibrate, bootstrap=0)  # X is the point, not its intervals
    s = synthetic_poses(11, 0.002, 0.001, SEED)
    eye_mm = s.eye.copy()
    eye_mm[:, :3, 3] *= 1000.0
    with pytest.raises(DataMistakeError, match="eye translations look like millimetres .*: pass --eye-unit mm"):
        calibrate(s.hand, eye_mm)
    assert calibrate(s.hand, eye_mm, ignore_doctor=True).ok
    fixed = calibrate(s.hand, eye_mm, fixes=PoseFixes(eye_unit="mm"))
    clean = calibrate(s.hand, s.eye)
    assert np.allclose(fixed.X, clean.X, atol=1e-9)
    with pytest.raises(DataMistakeError, match="inverted-hand"):
        calibrate(invert_transform(s.hand), s.eye)
    assert np.allclose(calibrate(invert_transform(s.hand), s.eye, fixes=PoseFixes(invert_hand=True)).X,
                       clean.X, atol=1e-9)


def _cli(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.slow
def test_cli_exit_codes_and_flags(tmp_path, capsys):
    s = synthetic_poses(12, 0.002, 0.001, SEED)
    clean = write_csv(tmp_path / "clean.csv", s.hand, s.eye)
    rc, out, _ = _cli(capsys, "doctor", str(clean))
    assert rc == 0 and "no mistake found" in out and "next motion" in out
    hand_mm = s.hand.copy()
    hand_mm[:, :3, 3] *= 1000.0
    mm = write_csv(tmp_path / "mm.csv", hand_mm, s.eye)
    rc, out, _ = _cli(capsys, "doctor", str(mm))
    assert rc == 2 and "error: units: hand translations look like millimetres" in out and "--hand-unit mm" in out
    rc, out, _ = _cli(capsys, "doctor", str(mm), "--hand-unit", "mm", "--json")
    assert rc == 0 and json.loads(out)["ok"] is True
    rc, out, err = _cli(capsys, "calibrate", str(mm))
    assert rc == 2 and err.count("\n") == 1 and "data doctor: units" in err and "Traceback" not in err
    rc, out, err = _cli(capsys, "calibrate", str(mm), "--ignore-doctor")
    assert rc == 0
    rc, out, _ = _cli(capsys, "calibrate", str(mm), "--hand-unit", "mm", "--json")
    ref = handeye_bench.calibrate(s.hand, s.eye)
    assert rc == 0 and np.allclose(json.loads(out)["X"], ref.X, atol=1e-6)
    xyzw = tmp_path / "xyzw.csv"
    study._write_xyzw_csv(xyzw, s.hand, s.eye)
    rc, out, _ = _cli(capsys, "doctor", str(xyzw))
    assert rc == 2 and "quaternion-order" in out and "--hand-quat xyzw --eye-quat xyzw" in out
    assert _cli(capsys, "doctor", str(xyzw), "--hand-quat", "xyzw", "--eye-quat", "xyzw")[0] == 0
    rc, out, _ = _cli(capsys, "calibrate", str(xyzw), "--hand-quat", "xyzw", "--eye-quat", "xyzw", "--json")
    assert rc == 0 and np.allclose(json.loads(out)["X"], ref.X, atol=1e-6)
    rc, _, err = _cli(capsys, "doctor", "@datasets/moveit/pose_samples.json", "--eye-quat", "xyzw")
    assert rc == 2 and "--eye-quat applies to csv files only" in err
    rc, _, err = _cli(capsys, "doctor", str(tmp_path / "missing.csv"))
    assert rc == 2 and "pose file not found" in err and "Traceback" not in err
    rc, out, _ = _cli(capsys, "doctor", "@datasets/moveit/pose_samples.json", "--setup", "eye-to-hand")
    assert rc == 0


def test_bad_input_is_one_line():
    with pytest.raises(handeye_bench.HandEyeError, match="hand poses must be an"):
        diagnose(np.zeros((5, 3, 3)), np.zeros((5, 4, 4)))
    with pytest.raises(handeye_bench.HandEyeError, match="unknown setup"):
        diagnose(np.tile(np.eye(4), (4, 1, 1)), np.tile(np.eye(4), (4, 1, 1)), setup="eye-on-hand")
    with pytest.raises(handeye_bench.HandEyeError, match="unknown unit"):
        PoseFixes(eye_unit="inch")


def test_warnings_reach_the_caller_and_do_not_refuse():
    s = synthetic_poses(15, 0.002, 0.0005, SEED)
    eye = s.eye.copy()
    eye[6] = make_transform(Rotation.from_rotvec([0.0, 0.06, 0.0]).as_matrix(), [0.0, 0.0, 0.0]) @ eye[6]
    d = diagnose(s.hand, eye)
    assert d.ok and d.codes("warning") == ("outlier-sample",) and d.findings[0].samples == (6,)
    with pytest.warns(UserWarning, match="data doctor: outlier-sample: sample.s. 6 "):
        assert handeye_bench.calibrate(s.hand, eye, bootstrap=0).ok
    assert diagnose(s.hand, s.eye).codes("warning") == ()


@pytest.mark.parametrize("mistake", [None, *study.MISTAKES])
def test_hook_given_the_pose_checks_rotation_bound_says_the_same(tmp_path, mistake):
    # calibrate hands the doctor the max |RᵀR − I| its pose check measured (so the doctor skips measuring it); the
    # diagnosis must be the one the doctor gives when it measures for itself, finding for finding, bit for bit
    if mistake is None:
        s, _ = study._session(3, SEED)
        hand, eye, setup = s.hand, s.eye, s.setup
    else:
        hand, eye, setup, *_ = study.MISTAKES[mistake](3, SEED, tmp_path)
    hand, eye, bound = calibration._checked_poses(hand, eye)
    assert bound <= 1e-9
    motions = motions_from_poses(hand, eye, setup)

    def hook(rotation_error):
        try:
            return refuse_mistakes(hand, eye, setup, motions, DEFAULT_MIN_KAPPA, True, rotation_error).as_dict()
        except DataMistakeError as e:
            return e.diagnosis.as_dict()

    given, measured = hook(bound), hook(None)
    assert json.dumps(given) == json.dumps(measured)  # (NaN-safe, every float to the last bit)
    assert given["ok"] is (mistake is None)
