"""Pose-file loaders: the three formats, the real files, and clear errors on bad input."""

import json

import numpy as np
import pytest
from handeye_bench.bench.datasets import CSV_COLUMNS, load_poses
from handeye_bench.bench.synthetic import synthetic_poses
from handeye_bench.formulations.errors import HandEyeError
from scipy.spatial.transform import Rotation


def write_csv(path, hand, eye, extra_col=True, order=None):
    cols = list(CSV_COLUMNS) + (["note"] if extra_col else [])
    if order is not None:
        cols = order
    rows = []
    for H, E in zip(hand, eye, strict=True):
        vals = {}
        for side, T in (("hand", H), ("eye", E)):
            q = Rotation.from_matrix(T[:3, :3]).as_quat(scalar_first=True)
            vals.update({f"{side}_tx": T[0, 3], f"{side}_ty": T[1, 3], f"{side}_tz": T[2, 3],
                         f"{side}_qw": q[0], f"{side}_qx": q[1], f"{side}_qy": q[2], f"{side}_qz": q[3]})
        vals["note"] = "x"
        rows.append(",".join(repr(float(vals[c])) if c != "note" else "x" for c in cols))
    path.write_text(",".join(cols) + "\n" + "\n".join(rows) + "\n")
    return path


def write_yaml(path, hand, eye):
    out = ["%YAML:1.0", "---", f"frameCount: {len(hand)}"]
    for i, (H, E) in enumerate(zip(hand, eye, strict=True)):
        for key, T in ((f"T1_{i}", H), (f"T2_{i}", E)):
            out += [f"{key}: !!opencv-matrix", "   rows: 4", "   cols: 4", "   dt: d",
                    "   data: [ " + ", ".join(repr(float(v)) for v in T.ravel()) + " ]"]
    path.write_text("\n".join(out) + "\n")
    return path


@pytest.fixture
def poses():
    return synthetic_poses(6, 0.0, 0.0, seed=2)


def test_three_formats_round_trip(tmp_path, poses):
    files = {
        "csv": write_csv(tmp_path / "p.csv", poses.hand, poses.eye),
        "opencv-yaml": write_yaml(tmp_path / "p.yml", poses.hand, poses.eye),
        "moveit-json": tmp_path / "p.json",
    }
    files["moveit-json"].write_text(json.dumps([[H.tolist(), E.tolist()] for H, E in zip(poses.hand, poses.eye,
                                                                                         strict=True)]))
    for fmt, f in files.items():
        ps = load_poses(f)
        assert ps.format == fmt and ps.n == 6
        np.testing.assert_allclose(ps.hand, poses.hand, atol=1e-12)
        np.testing.assert_allclose(ps.eye, poses.eye, atol=1e-12)


def test_csv_column_order_is_free(tmp_path, poses):
    order = ["note"] + list(reversed(CSV_COLUMNS))
    ps = load_poses(write_csv(tmp_path / "p.csv", poses.hand, poses.eye, order=order))
    np.testing.assert_allclose(ps.hand, poses.hand, atol=1e-12)


def test_real_files(moveit_file, camodocal_file):
    m = load_poses(moveit_file)
    assert (m.n, m.format) == (50, "moveit-json")
    c = load_poses(camodocal_file)
    assert (c.n, c.format) == (42, "opencv-yaml")


def _lines(path):
    return path.read_text().splitlines()


@pytest.mark.parametrize("case, pattern", [
    ("missing", "not found"),
    ("empty", "empty"),
    ("bad-row", r"line 3: column hand_ty is not a number"),
    ("short-row", r"line 4: \d+ fields"),
    ("nan", r"line 2 \(sample 0\): column eye_qx is NaN"),
    ("non-unit", r"line 5 \(sample 3\): hand quaternion has norm 1\.01"),
    ("header", "header lacks column"),
    ("few", "only 2 pose"),
])
def test_csv_errors_name_the_problem(tmp_path, poses, case, pattern):
    f = write_csv(tmp_path / "p.csv", poses.hand, poses.eye, extra_col=False)
    lines = _lines(f)
    hdr = lines[0].split(",")
    if case == "missing":
        f = tmp_path / "nope.csv"
    elif case == "empty":
        f.write_text("")
    elif case == "bad-row":
        row = lines[2].split(",")
        row[hdr.index("hand_ty")] = "abc"
        lines[2] = ",".join(row)
    elif case == "short-row":
        lines[3] = ",".join(lines[3].split(",")[:5])
    elif case == "nan":
        row = lines[1].split(",")
        row[hdr.index("eye_qx")] = "nan"
        lines[1] = ",".join(row)
    elif case == "non-unit":
        row = lines[4].split(",")
        for c in ("hand_qw", "hand_qx", "hand_qy", "hand_qz"):
            row[hdr.index(c)] = repr(float(row[hdr.index(c)]) * 1.01)
        lines[4] = ",".join(row)
    elif case == "header":
        lines[0] = lines[0].replace("eye_tz", "eye_z")
    elif case == "few":
        lines = lines[:3]
    if case not in ("missing", "empty"):
        f.write_text("\n".join(lines) + "\n")
    with pytest.raises(HandEyeError, match=pattern):
        load_poses(f)


def test_yaml_errors(tmp_path, poses):
    hand = poses.hand.copy()
    hand[2, :3, :3] *= 1.001
    with pytest.raises(HandEyeError, match=r"sample 2: hand \(T1\) rotation is not orthonormal"):
        load_poses(write_yaml(tmp_path / "a.yml", hand, poses.eye))
    f = write_yaml(tmp_path / "b.yml", poses.hand, poses.eye)
    text = f.read_text()
    cut = text.index("T2_5:")
    f.write_text(text[:cut].replace("frameCount: 6", "frameCount: 6"))
    with pytest.raises(HandEyeError, match="mismatched counts: 6 hand .* 5 eye"):
        load_poses(f)
    f.write_text("%YAML:1.0\nT1_0: [1, 2\n")
    with pytest.raises(HandEyeError, match="malformed YAML"):
        load_poses(f)


def test_json_errors(tmp_path, poses):
    f = tmp_path / "p.json"
    f.write_text('[\n [[1,2]],\n')
    with pytest.raises(HandEyeError, match="line 3: malformed JSON"):
        load_poses(f)
    f.write_text(json.dumps([[poses.hand[0].tolist()]] * 4))
    with pytest.raises(HandEyeError, match="sample 0: expected"):
        load_poses(f)
    eye = poses.eye.copy()
    eye[1, 0, 3] = np.inf
    f.write_text(json.dumps([[H.tolist(), E.tolist()] for H, E in zip(poses.hand, eye, strict=True)]))
    with pytest.raises(HandEyeError, match="sample 1: eye .* NaN or Inf"):
        load_poses(f)
