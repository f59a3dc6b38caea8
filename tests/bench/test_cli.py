"""The calibrate command end to end: exact recovery through the CLI, the real dataset, clear errors."""

import json
import subprocess
import sys

import numpy as np
import pytest
from handeye_bench.bench.cli import main
from handeye_bench.bench.synthetic import synthetic_poses
from handeye_bench.formulations import REGISTRY
from handeye_bench.formulations.geometry import make_transform
from scipy.spatial.transform import Rotation

from tests.conftest import REPO
from tests.library.test_datasets import write_csv

MOVEIT_T = np.array([0.659, -0.249, 0.830])
MOVEIT_R = Rotation.from_euler("XYZ", [0.230, -2.540, 1.950]).as_matrix()  # Eigen eulerAngles(0, 1, 2)


def run_json(capsys, *argv):
    rc = main(["calibrate", *argv, "--json"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    return json.loads(out)


@pytest.mark.parametrize("setup", ["eye-in-hand", "eye-to-hand"])
@pytest.mark.parametrize("method", [f"linf-{f.name}" for f in REGISTRY])
def test_noise_free_recovery_through_cli(tmp_path, capsys, setup, method):
    p = synthetic_poses(10, 0.0, 0.0, seed=6, setup=setup)
    f = write_csv(tmp_path / "poses.csv", p.hand, p.eye)
    # the bootstrap (100 solves) once, on the first formulation; it has its own tests (test_option_effects.py)
    boot = [] if (method, setup) == (f"linf-{REGISTRY[0].name}", "eye-in-hand") else ["--bootstrap", "0"]
    out = run_json(capsys, str(f), "--setup", setup, "--method", method, "--profile", "high", *boot)
    X = np.asarray(out["X"])
    assert np.linalg.norm(X[:3, :3] - p.X_true[:3, :3]) <= 1e-6
    assert np.linalg.norm(X[:3, 3] - p.X_true[:3, 3]) / np.linalg.norm(p.X_true[:3, 3]) <= 1e-6
    for key in ("method", "solver", "status", "n_motions", "objective", "residuals", "kappa", "setup", "timings"):
        assert key in out
    assert out["n_motions"] == 9 and len(out["residuals"]) == 9 and max(out["residuals"]) < 1e-7
    # check_s: the check; bootstrap_s only where the bootstrap ran
    assert set(out["timings"]) == {"build_s", "solve_s", "total_s", "check_s"} | (set() if boot else {"bootstrap_s"})
    if setup == "eye-to-hand":
        np.testing.assert_allclose(out["target_in_hand"], p.target_in_hand, atol=1e-6)
    else:
        assert "target_in_hand" not in out


def test_demo_runs_without_input(capsys):
    out = run_json(capsys, "--demo")
    assert out["status"] == "optimal" and out["demo_error"]["rotation_deg"] < 1.0


def test_moveit_linf_dq_matches_reference(capsys, moveit_file):
    out = run_json(capsys, str(moveit_file), "--setup", "eye-to-hand", "--method", "linf-dq", "--bootstrap", "0")
    X = np.asarray(out["X"])
    assert np.linalg.norm(X[:3, 3] - MOVEIT_T) / np.linalg.norm(MOVEIT_T) < 0.01
    angle = np.degrees(Rotation.from_matrix(MOVEIT_R.T @ X[:3, :3]).magnitude())
    assert angle < 1.0


def _degenerate_poses():
    """Every hand motion rotates about the base z axis: κ_t = 0."""
    rng = np.random.default_rng(0)
    p = synthetic_poses(2, 0, 0, seed=0)
    Y = make_transform(Rotation.random(random_state=rng).as_matrix(), [0.05, 0.0, 0.1])
    W = make_transform(np.eye(3), [0.6, 0.1, 0.0])
    hand = make_transform(Rotation.from_rotvec(np.outer(rng.uniform(-2, 2, 6), [0, 0, 1])).as_matrix(),
                          rng.normal(size=(6, 3)))
    eye = np.linalg.inv(Y) @ np.linalg.inv(hand) @ W
    return hand, eye, p


def test_cli_errors_are_one_line_with_nonzero_exit(tmp_path, capsys):
    hand, eye, _ = _degenerate_poses()
    deg = write_csv(tmp_path / "deg.csv", hand, eye)
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    cases = [
        ([str(tmp_path / "missing.csv")], "not found"),
        ([str(empty)], "empty"),
        ([str(deg)], "degenerate motions: kappa_t = "),
        (["--demo", "--method", "nope"], "unknown method 'nope'"),
        (["--demo", "--solver", "nope"], "unknown solver 'nope'"),
        (["--demo", "--select", "support"], "needs threshold (--threshold E)"),
    ]
    for argv, pattern in cases:
        rc = main(["calibrate", *argv])
        out, err = capsys.readouterr()
        assert rc != 0, argv
        lines = [ln for ln in err.strip().splitlines() if "warning" not in ln]
        assert len(lines) == 1 and pattern in lines[0], (argv, err)
        assert "Traceback" not in err


@pytest.mark.slow
def test_console_entry_point_subprocess(tmp_path):
    """The real process: exit code and a one-line message, no traceback."""
    r = subprocess.run([sys.executable, "-m", "handeye_bench.bench.cli", "calibrate", str(tmp_path / "x.yml")],
                       capture_output=True, text=True, cwd=REPO)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    r = subprocess.run([sys.executable, "-m", "handeye_bench.bench.cli", "calibrate", "--demo"], capture_output=True,
                       text=True, cwd=REPO)
    assert r.returncode == 0 and "demo: error vs the true X" in r.stdout


@pytest.mark.slow
def test_option_passes_a_declared_option_like_the_api(capsys):
    from handeye_bench.bench.commands.calibrate import DEMO

    import handeye_bench

    demo = synthetic_poses(DEMO["n_poses"], DEMO["sigma_r"], DEMO["sigma_t"], DEMO["seed"], "eye-in-hand")
    for argv, kwargs in ((["--method", "linf-dq", "--option", "gauge=false"], {"method": "linf-dq", "gauge": False}),
                         (["--method", "linf-kron", "--option", "refit_t=yes"], {"method": "linf-kron",
                                                                                 "refit_t": True}),
                         (["--method", "hd", "--option", "max_iter=50"], {"method": "hd", "max_iter": 50})):
        out = run_json(capsys, "--demo", *argv)
        api = handeye_bench.calibrate(demo.hand, demo.eye, **kwargs)
        assert np.array_equal(np.asarray(out["X"]), api.X), argv
    # the option changes the answer (it is not ignored): gauge on vs off differ
    assert run_json(capsys, "--demo", "--option", "gauge=true")["X"] != run_json(
        capsys, "--demo", "--option", "gauge=false")["X"]


@pytest.mark.parametrize(("argv", "words"), [
    (["--option", "weight=2"], "option 'weight' does not apply to method 'linf-dq'"),
    (["--option", "gauge=maybe"], "option 'gauge' of formulation 'dq' must be true or false"),
    (["--method", "hd", "--option", "max_iter=1.5"], "option 'max_iter' of method 'hd' must be an integer"),
    (["--option", "gauge"], "--option 'gauge': write NAME=VALUE"),
    (["--option", "gauge=true", "--option", "gauge=false"], "--option gauge: given twice"),
    (["--method", "linf-dq", "--option", "prior=1,0,0"], "option 'prior' of formulation 'dq' must be 4"),
    # the command's own settings have their flags: never a second way in (was a TypeError traceback / ignored)
    (["--option", "setup=eye-to-hand"], "--option setup: 'setup' is a setting of the command, not an option of "
                                        "method 'linf-dq': where the command has a flag for it, give it there "
                                        "(--setup; see --help)"),
    (["--method", "zs", "--option", "start=identity"], "--option start: 'start' is a setting of the command"),
    (["--option", "time_limit=1"], "give it there (--time-limit; see --help)"),
    (["--option", "method=hd"], "option 'method' does not apply to method 'linf-dq'"),
    (["--option", "bootstrap=5"], "--option bootstrap: 'bootstrap' is a setting of the command"),
    (["--method", "opencv-park", "--option", "x=1"], "option 'x' does not apply to method 'opencv-park' (it takes "
                                                      "no options)"),
])
@pytest.mark.parametrize("command", ["calibrate", "time"])
def test_option_refuses_bad_input_in_one_line(capsys, argv, words, command):
    """Every command that runs a method takes ``--option`` the same way, and refuses the same way."""
    head = ["--demo"] if command == "calibrate" else ["--repeats", "1", *([] if "--method" in argv else
                                                                          ["--method", "linf-dq"])]
    assert main([command, *head, *argv]) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and "Traceback" not in err


def test_time_passes_a_declared_option(capsys):
    """``time --option`` reaches the timed method: hd capped at one iteration stops at its cap."""
    def status(*argv: str) -> str:
        assert main(["time", "--method", "hd", "--repeats", "1", "--warmup", "0", "--json", *argv]) == 0
        return json.loads(capsys.readouterr().out)["status"]

    assert status() == "optimal" and status("--option", "max_iter=1") == "max_iter"


@pytest.mark.slow
def test_the_cli_imports_only_the_command_it_runs():
    # calibrate loads no benchmark machinery: the CLI imports the module of the command run, nothing else
    code = ("import sys; from handeye_bench.bench import cli; cli.build_parser(['calibrate', 'x.csv']); "
            "print(sorted(m for m in ('pandas', 'matplotlib', 'rich', 'handeye_bench.bench.store', "
            "'handeye_bench.bench.commands.reproduce') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=REPO)
    assert r.stdout.strip() == "[]"
    full = subprocess.run([sys.executable, "-c", code.replace("['calibrate', 'x.csv']", "['report', 's']")],
                          capture_output=True, text=True, check=True, cwd=REPO)
    assert "handeye_bench.bench.store" in full.stdout  # the test can fail: report does load the store
