"""bench.x_harness: the same-results harness runs real calls and its comparison says yes and no."""

from __future__ import annotations

import numpy as np
from handeye_bench.bench import x_harness


def test_harness_has_at_least_4800_calls_with_the_active_set_at_scale():
    calls = list(x_harness.calls())
    assert len(calls) >= 4800
    assert {c[1] for c in calls if c[5] == "active-set"} == {1_000, 10_000, 100_000}


def test_compare_passes_identical_runs_and_fails_a_moved_or_missing_x(tmp_path, capsys):
    labels, x = x_harness.run(limit=4)  # real estimates of the first calls
    assert len(labels) == 4 and np.isfinite(x).all()
    a, b, c = tmp_path / "a.npz", tmp_path / "b.npz", tmp_path / "c.npz"
    np.savez(a, labels=np.array(labels), x=x)
    assert x_harness.main(["--compare", str(a), str(a)]) == 0
    assert "4 bit-identical" in capsys.readouterr().out
    moved = x.copy()
    moved[2, 9] *= 1.0 + 1e-9
    np.savez(b, labels=np.array(labels), x=moved)
    assert x_harness.main(["--compare", str(a), str(b)]) == 1
    assert x_harness.main(["--compare", str(a), str(b), "--tol", "1e-8"]) == 0
    missing = x.copy()
    missing[1] = np.nan
    np.savez(c, labels=np.array(labels), x=missing)
    assert x_harness.main(["--compare", str(a), str(c)]) == 1
    assert "1 in one only" in capsys.readouterr().out


def test_poses_grid_has_5200_calls_and_its_comparison_reports_the_other_values(tmp_path, capsys):
    assert len(list(x_harness.pose_calls())) == 5200  # ECOS, QOCO and Clarabel are core dependencies
    values = x_harness.run_poses(limit=3)  # real calibrate calls from poses
    assert np.isfinite(values["x"]).all() and np.isfinite(values["motion_errors"]).all()
    a, b = tmp_path / "a.npz", tmp_path / "b.npz"
    np.savez(a, **values)
    other = dict(values, motion_errors=values["motion_errors"] * (1.0 + 1e-6))
    np.savez(b, **other)
    assert x_harness.main(["--compare", str(a), str(b)]) == 0  # X unchanged: only the errors moved
    assert "motion_errors: 3 calls differ" in capsys.readouterr().out
