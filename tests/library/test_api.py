"""The public Python API: handeye_bench.calibrate and load_poses give what the CLI prints, bit for bit, and
refuse bad input with the CLI's messages."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from handeye_bench.bench.cli import main
from handeye_bench.bench.commands.calibrate import DEMO
from handeye_bench.bench.synthetic import synthetic_poses
from handeye_bench.formulations import errors

import handeye_bench
from tests.library.test_datasets import write_csv


def cli_json(capsys, *argv) -> dict:
    rc = main(["calibrate", *argv, "--json"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    return json.loads(out)


def demo(setup: str):
    return synthetic_poses(DEMO["n_poses"], DEMO["sigma_r"], DEMO["sigma_t"], DEMO["seed"], setup)


@pytest.mark.parametrize("setup", ["eye-in-hand", "eye-to-hand"])
@pytest.mark.parametrize("method,extra", [("linf-dq", []), ("linf-kron", ["--solver", "ecos"]), ("hd", []),
                                          ("tsai", []), ("linf-screw", ["--select", "support", "--threshold", "0.01"])])
@pytest.mark.slow
def test_api_gives_the_cli_answer_bit_for_bit_on_the_demo(capsys, setup, method, extra):
    out = cli_json(capsys, "--demo", "--setup", setup, "--method", method, *extra)
    kw = dict(zip([a.removeprefix("--") for a in extra[::2]], extra[1::2], strict=True))
    if "threshold" in kw:
        kw["threshold"] = float(kw["threshold"])
    p = demo(setup)
    cal = handeye_bench.calibrate(p.hand, p.eye, setup=setup, method=method, **kw)
    assert isinstance(cal, handeye_bench.Calibration) and cal.ok
    assert cal.X.tolist() == out["X"]  # JSON floats round-trip exactly
    assert (cal.method, cal.solver, cal.status, cal.n_motions, cal.kappa) == \
        (out["method"], out["solver"], out["status"], out["n_motions"], out["kappa"])
    assert cal.objective == out["objective"] and cal.residuals.tolist() == out["residuals"]
    # hd certifies by default (its certificate and verdict as the JSON has them); the others have none
    assert (cal.certificate is None) == (method != "hd")
    if cal.certificate is not None:
        timeless = lambda d: {k: v for k, v in d.items() if k != "solve_s"}  # noqa: E731 — a wall time
        assert timeless(cal.certificate.as_dict()) == timeless(out["certificate"])
    assert cal.trusted and out["trusted"] and cal.verdict.as_dict() == out["verdict"]
    if setup == "eye-to-hand":
        assert cal.target_in_hand.shape == (4, 4) and cal.target_in_hand.tolist() == out["target_in_hand"]
        # the demo's truth: the camera in the base, and the target in the end-effector
        assert np.linalg.norm(cal.X[:3, 3] - p.X_true[:3, 3]) < 0.01
        assert np.linalg.norm(cal.target_in_hand[:3, 3] - p.target_in_hand[:3, 3]) < 0.01
    else:
        assert cal.target_in_hand is None and "target_in_hand" not in out
    if "select" in kw:
        assert cal.removed.tolist() == out["removed"] and cal.kept.tolist() == out["kept"]


@pytest.mark.slow
def test_api_on_a_pose_file_matches_the_cli(capsys, tmp_path):
    p = synthetic_poses(14, 0.003, 0.002, seed=12, setup="eye-to-hand")
    f = write_csv(tmp_path / "poses.csv", p.hand, p.eye)
    hand, eye = handeye_bench.load_poses(f)
    assert hand.shape == eye.shape == (14, 4, 4)
    cal = handeye_bench.calibrate(hand, eye, setup="eye-to-hand", pairs="all")
    out = cli_json(capsys, str(f), "--setup", "eye-to-hand", "--pairs", "all")
    assert cal.X.tolist() == out["X"] and cal.n_motions == 91


@pytest.mark.dataset
@pytest.mark.slow
def test_api_on_the_real_recording_matches_the_cli(capsys, moveit_file):
    hand, eye = handeye_bench.load_poses(moveit_file, format="moveit-json")
    cal = handeye_bench.calibrate(hand, eye, setup="eye-to-hand", method="linf-dq")
    assert cal.X.tolist() == cli_json(capsys, str(moveit_file), "--setup", "eye-to-hand")["X"]


def test_check_false_skips_only_the_independent_check():
    p = demo("eye-in-hand")
    # a short bootstrap (10 resamples, not 100): that it still runs without the check is the point here
    on = handeye_bench.calibrate(p.hand, p.eye, bootstrap=10)
    off = handeye_bench.calibrate(p.hand, p.eye, check=False, bootstrap=10)
    assert on.X.tolist() == off.X.tolist()
    assert on.estimate.check is not None and on.timings.check_s > 0
    assert off.estimate.check is None and off.timings.check_s is None
    assert set(off.timings.as_dict()) == {"build_s", "solve_s", "total_s", "bootstrap_s"}
    # and says so: without the check nothing vouches for a conic answer
    assert on.trusted and on.check.state == "passed"
    assert not off.trusted and off.check.state == "unverified" and "check=False" in off.check.reason


def _bad(hand, eye, match: str):
    with pytest.raises(handeye_bench.HandEyeError, match=match):
        handeye_bench.calibrate(hand, eye)


def test_bad_pose_arrays_are_refused_naming_the_pose():
    p = demo("eye-in-hand")
    assert handeye_bench.HandEyeError is errors.HandEyeError
    _bad(p.hand[:, :3], p.eye, r"hand poses must be an \(N, 4, 4\) array, got shape \(11, 3, 4\)")
    _bad(p.hand, p.eye[:5], "same number of poses, got 11 and 5")
    _bad(p.hand[:2], p.eye[:2], "only 2 pose")
    _bad("abc", p.eye, "hand poses must be")
    eye = p.eye.copy()
    eye[4, 0, 3] = np.nan
    _bad(p.hand, eye, "sample 4: eye pose contains NaN or Inf")
    hand = p.hand.copy()
    hand[7, :3, :3] *= 1.1
    _bad(hand, p.eye, "sample 7: hand rotation is not orthonormal")
    hand = p.hand.copy()
    hand[2, 3, :] = [0, 0, 1, 1]
    _bad(hand, p.eye, "sample 2: hand pose's last row")
    hand = p.hand.copy()
    hand[5, 1, 3] = np.inf  # a translation: only the finiteness part of the one-max check sees it
    _bad(hand, p.eye, "sample 5: hand pose contains NaN or Inf")
    hand = p.hand.copy()
    hand[3, :3, 0] *= -1.0  # orthonormal, det −1: only the determinant sees it
    _bad(hand, p.eye, r"sample 3: hand rotation is not orthonormal \(max \|RᵀR − I\| = .*det = -1")
    with pytest.raises(handeye_bench.HandEyeError, match="unknown setup 'eye-on-hand'"):
        handeye_bench.calibrate(p.hand, p.eye, setup="eye-on-hand")
    with pytest.raises(handeye_bench.HandEyeError, match="unknown method 'linf-xyz'"):
        handeye_bench.calibrate(p.hand, p.eye, method="linf-xyz")


def test_degenerate_poses_are_refused_with_the_cli_message(capsys, tmp_path):
    # every motion rotates about the same axis (z): kappa_t = 0, X is not determined
    from handeye_bench.formulations.geometry import invert_transform, make_transform
    from scipy.spatial.transform import Rotation

    p = demo("eye-in-hand")
    hand = make_transform(Rotation.from_euler("z", np.linspace(0, 2, 6)[:, None]).as_matrix(),
                          np.outer(np.arange(6), [0.1, 0.05, 0.0]))
    eye = invert_transform(p.X_true) @ invert_transform(hand) @ p.hand[0]
    with pytest.raises(handeye_bench.HandEyeError) as exc:
        handeye_bench.calibrate(hand, eye)
    f = write_csv(tmp_path / "still.csv", hand, eye)
    rc = main(["calibrate", str(f)])
    err = capsys.readouterr().err.strip()
    # the same message, which the CLI prefixes with the file the poses came from; only kappa_t's
    # rounding-level value differs after the CSV's quaternion round trip
    number = re.compile(r"kappa_t = \S+")
    assert rc == 2 and number.sub("", err) == number.sub("", f"handeye-bench: error: {f}: {exc.value}")
    assert "kappa_t = " in err and "over 5 motions" in err
