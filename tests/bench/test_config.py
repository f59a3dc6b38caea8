"""Config validation and task expansion: every bad key is one clear error before any task runs."""

from __future__ import annotations

from pathlib import Path

import pytest
from handeye_bench.bench import cli
from handeye_bench.bench.config import load_config
from handeye_bench.bench.tasks import expand
from handeye_bench.formulations.errors import HandEyeError

GOOD = """
[run]
seed = 7
[[scenario]]
name = "s"
sigma = [0.0, 0.05]
n_motions = 10
trials = 3
[[study]]
name = "a"
methods = ["linf-kron", "linf-dq"]
"""


def cfg_of(text: str, tmp_path: Path, name: str = "c.toml"):
    p = tmp_path / name
    p.write_text(text)
    return load_config(p)


@pytest.mark.slow
def test_builtin_configs_load_and_expand():
    for name in ("quick", "paper"):
        cfg = load_config(name)
        tasks = expand(cfg)
        assert tasks, name
        methods = {t.inputs["method"] for t in tasks}
        assert {"linf-kron", "linf-dq", "linf-screw", "hd", "zs", "daniilidis"} <= methods
        assert len({t.task_id for t in tasks}) == len(tasks)
    paper = load_config("paper")
    fig2 = [t for t in expand(paper) if t.inputs["study"] == "fig2"]
    assert {t.inputs["data"]["sigma"] for t in fig2} == {round(k / 100, 12) for k in range(11)}
    assert {t.inputs["trial"] for t in fig2} == set(range(100))


def test_task_ids_are_stable_and_layout_independent(tmp_path):
    a = expand(cfg_of(GOOD, tmp_path))
    relaid = GOOD.replace('[run]\nseed = 7', '# comment\n[run]\nseed   =   7  # same').replace(
        'n_motions = 10\ntrials = 3', 'trials = 3\nn_motions = 10')
    b = expand(cfg_of(relaid, tmp_path, "d.toml"))
    assert [t.task_id for t in a] == [t.task_id for t in b]
    assert len(a) == 2 * 2 * 3
    c = expand(cfg_of(GOOD.replace("seed = 7", "seed = 8"), tmp_path, "e.toml"))
    assert not {t.task_id for t in a} & {t.task_id for t in c}


def test_data_seed_shared_across_methods_and_sigma(tmp_path):
    tasks = expand(cfg_of(GOOD, tmp_path))
    by_trial: dict[int, set] = {}
    for t in tasks:
        by_trial.setdefault(t.inputs["trial"], set()).add(t.data_seed)
    assert all(len(s) == 1 for s in by_trial.values())
    assert len({next(iter(s)) for s in by_trial.values()}) == 3
    assert len({t.method_seed for t in tasks}) == len(tasks)


def test_solver_cross_product_only_for_conic_methods(tmp_path):
    text = GOOD.replace('methods = ["linf-kron", "linf-dq"]',
                        'methods = ["linf-dq", "l2-dq", "tsai"]\nsolvers = ["clarabel", "proxsuite"]\n'
                        'profiles = ["default", "high"]')
    tasks = expand(cfg_of(text, tmp_path))
    combos = {(t.inputs["method"], t.inputs["solver"], t.inputs["profile"]) for t in tasks}
    assert ("linf-dq", "proxsuite", "default") not in combos  # QP-only backend, SOCP method: skipped
    assert {("linf-dq", "clarabel", p) for p in ("default", "high")} <= combos
    assert {("l2-dq", s, p) for s in ("clarabel", "proxsuite") for p in ("default", "high")} <= combos
    assert {c for c in combos if c[0] == "tsai"} == {("tsai", "closed-form", "default")}


def test_solver_glob_expands_to_every_cvxpy_route(tmp_path):
    """``cvxpy-*`` in a study's solvers: every CVXPY route the registry lists (the installed ones run)."""
    from handeye_bench import solvers

    text = GOOD.replace('methods = ["linf-kron", "linf-dq"]',
                        'methods = ["linf-dq"]\nsolvers = ["clarabel", "cvxpy-*"]\nskip_unavailable = true')
    cfg = cfg_of(text, tmp_path)
    routes = [n for n in solvers.registry() if n.startswith("cvxpy-") and solvers.is_available(n)
              and not solvers.backend(n).nondeterministic]
    assert len(routes) >= 3 and cfg.studies[0].solvers == ("clarabel", *routes)
    ran = {t.inputs["solver"] for t in expand(cfg)}
    # routes that take no SOCP (cvxpy-osqp, ...) are in the study but get no linf-dq task
    assert ran == {"clarabel"} | {r for r in routes if "SOCP" in solvers.backend(r).problem_classes}


def test_solver_glob_leaves_out_nondeterministic_routes_with_a_note(tmp_path):
    """A route whose answers vary between processes (CVXPY's ProxQP, dense backend) is left out of
    ``cvxpy-*`` with a note in the config's skipped list (the report's Skipped section); named, it runs."""
    from handeye_bench import solvers

    if not solvers.is_available("cvxpy-proxqp"):
        pytest.skip("CVXPY's PROXQP is not installed here")
    assert "bit-reproducible" in solvers.backend("cvxpy-proxqp").nondeterministic
    assert not solvers.backend("cvxpy-osqp").nondeterministic and not solvers.backend("proxsuite").nondeterministic
    study = 'methods = ["l2-dq"]\nsolvers = ["clarabel", "cvxpy-*"]\nskip_unavailable = true'
    glob = cfg_of(GOOD.replace('methods = ["linf-kron", "linf-dq"]', study), tmp_path)
    assert "cvxpy-proxqp" not in glob.studies[0].solvers and "cvxpy-osqp" in glob.studies[0].solvers
    assert any("'cvxpy-proxqp' left out of cvxpy-*: not bit-reproducible" in n for n in glob.skipped)
    named = cfg_of(GOOD.replace('methods = ["linf-kron", "linf-dq"]',
                                'methods = ["l2-dq"]\nsolvers = ["cvxpy-proxqp"]'), tmp_path, "named.toml")
    assert named.studies[0].solvers == ("cvxpy-proxqp",)
    from handeye_bench.bench.report.skipped import install_hint

    why = solvers.backend("cvxpy-proxqp").nondeterministic
    assert "name 'cvxpy-proxqp'" in install_hint("solver", "cvxpy-proxqp", why)


BAD = [
    ("[bogus]\nx = 1\n" + GOOD, "unknown key 'bogus'"),
    (GOOD.replace("seed = 7", "seed = 7\nworkerz = 2"), "run.workerz: unknown key"),
    (GOOD.replace('"linf-dq"]', '"linf-nope"]'), "study[0] 'a'.methods: unknown method 'linf-nope'"),
    (GOOD.replace('name = "a"', 'name = "a"\nsolvers = ["gurobo"]'), "unknown solver 'gurobo'"),
    (GOOD.replace('name = "a"', 'name = "a"\nprofiles = ["fast"]'), "unknown profile 'fast'"),
    (GOOD.replace('name = "a"', 'name = "a"\nsolvers = ["gur*"]'), "pattern 'gur*' matches no solver"),
    (GOOD.replace("sigma = [0.0, 0.05]", "sigma = [0.0, -0.05]"),
     "scenario[0] 's'.sigma[1]: noise level -0.05 < 0"),
    (GOOD.replace("trials = 3", "trials = 0"), "scenario[0] 's'.trials: must be >= 1"),
    (GOOD.replace("n_motions = 10", "n_motions = 10\ncolour = 1"), "scenario[0] 's'.colour: unknown key"),
    (GOOD.replace('name = "a"', 'name = "a"\noptions = { start = "moon" }'),
     "study[0] 'a': start (--start): unknown start 'moon'"),
    (GOOD.replace('"linf-dq"]', '"debug-hang"]'), "unknown method 'debug-hang'"),  # test hook off
    # formulation and method options, generically by their declared names (the --option of the CLI)
    (GOOD.replace('["linf-kron", "linf-dq"]', '["linf-dq"]\nformulation = { gauge = "maybe" }'),
     "study[0] 'a': option 'gauge' of formulation 'dq' must be true or false"),
    (GOOD.replace('["linf-kron", "linf-dq"]', '["linf-dq"]\nformulation = { weight = 2.0 }'),
     "study[0] 'a': option 'weight' does not apply to formulation 'dq'"),
    (GOOD.replace('["linf-kron", "linf-dq"]', '["hd"]\noptions = { max_iter = 1.5 }'),
     "study[0] 'a': option 'max_iter' of method 'hd' must be an integer"),
    (GOOD.replace('["linf-kron", "linf-dq"]', '["hd"]\noptions = { maxiter = 5 }'),
     "study[0] 'a': option 'maxiter' does not apply to method 'hd'"),
    (GOOD + '[[scenario]]\nname = "r"\nkind = "dataset"\npath = "nowhere/poses.json"\n',
     "scenario[1] 'r'.path: dataset file not found"),
    (GOOD.replace("sigma = [0.0, 0.05]", "sigma = 'x'"), "sigma: must be a finite number"),
    ("[run\nseed = 1", "not valid TOML"),
    (GOOD + '[[study]]\nname = "b"\nscenarios = ["zz"]\nmethods = ["tsai"]\n',
     "study[1] 'b'.scenarios: unknown scenario 'zz'"),
]


@pytest.mark.parametrize("text,msg", BAD)
def test_bad_config_is_one_clear_error(tmp_path, text, msg):
    with pytest.raises(HandEyeError) as exc:
        cfg_of(text, tmp_path)
    assert msg in str(exc.value)
    assert str(tmp_path / "c.toml") in str(exc.value)


def test_bad_config_cli_exit_2_before_any_task(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(GOOD.replace("trials = 3", "trials = 0"))
    store = tmp_path / "s.sqlite"
    assert cli.main(["run", str(bad), "--store", str(store)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("handeye-bench: error: ") and "trials" in err[0]
    assert not store.exists()
    assert cli.main(["run", str(tmp_path / "missing.toml"), "--store", str(store)]) == 2
    assert "config file not found" in capsys.readouterr().err


def test_dataset_scenarios(tmp_path, moveit_file):
    text = GOOD + (f'[[scenario]]\nname = "m"\nkind = "dataset"\npath = "{moveit_file}"\n'
                   'setup = "eye-to-hand"\nn_poses = 15\n')
    tasks = expand(cfg_of(text, tmp_path))
    real = [t for t in tasks if t.inputs["data"]["kind"] == "dataset"]
    assert len(real) == 2 and real[0].inputs["data"]["n_poses"] == 15
    with pytest.raises(HandEyeError, match="leaves none to predict"):
        expand(cfg_of(text.replace("n_poses = 15", "n_poses = 9\nfit_motions = 8"), tmp_path, "d.toml"))
    missing = GOOD + ('[[scenario]]\nname = "m"\nkind = "dataset"\npath = "@datasets/none.json"\n'
                      'optional = true\n')
    cfg = cfg_of(missing, tmp_path, "e.toml")
    assert "m" not in cfg.scenarios and any("absent" in s for s in cfg.skipped)
    assert len(expand(cfg)) == 12


def test_dry_run_counts(tmp_path, capsys):
    p = tmp_path / "c.toml"
    p.write_text(GOOD)
    assert cli.main(["run", str(p), "--dry-run", "--store", str(tmp_path / "x.sqlite")]) == 0
    assert "total: 12 tasks" in capsys.readouterr().out
    assert not (tmp_path / "x.sqlite").exists()


def test_datasets_prefix_uses_the_shipped_recordings_unless_overridden(tmp_path, monkeypatch):
    """``@datasets/`` finds the recordings inside the package with no path set (any install, any working
    directory); ``$HANDEYE_DATASETS`` (and the CLI's ``--data``) add files or override shipped ones."""
    from handeye_bench.bench.config import resolve_data_path

    from handeye_bench.pose_files import shipped_root

    monkeypatch.delenv("HANDEYE_DATASETS", raising=False)
    monkeypatch.chdir(tmp_path)
    rel = "moveit/pose_samples.json"
    assert resolve_data_path("@datasets/" + rel, tmp_path / "c.toml") == shipped_root() / rel
    builtin = load_config("quick")
    assert {"moveit", "camodocal"} <= set(builtin.scenarios) and not builtin.scenarios["moveit"].path.startswith(
        str(tmp_path)) and not any("absent" in s for s in builtin.skipped)
    mine = tmp_path / "mine"
    (mine / "moveit").mkdir(parents=True)
    (mine / "moveit" / "pose_samples.json").write_bytes((shipped_root() / rel).read_bytes())
    (mine / "extra.json").write_text("[]")
    monkeypatch.setenv("HANDEYE_DATASETS", str(mine))
    assert resolve_data_path("@datasets/" + rel, tmp_path / "c.toml") == mine / rel  # override
    assert resolve_data_path("@datasets/extra.json", tmp_path / "c.toml") == mine / "extra.json"  # add
    assert resolve_data_path("@datasets/camodocal/TransformPairsInput.yml", tmp_path / "c.toml") == \
        shipped_root() / "camodocal" / "TransformPairsInput.yml"  # the rest stays shipped


def test_a_study_passes_any_declared_formulation_or_method_option_to_its_tasks(tmp_path):
    """The ``formulation`` and ``options`` tables of a study take every declared option by name (as
    ``calibrate --option`` does), typed, into each task's inputs (so into its id and its run)."""
    text = GOOD.replace('["linf-kron", "linf-dq"]', '["linf-dq"]\nformulation = { gauge = false }')
    tasks = expand(cfg_of(text, tmp_path))
    assert tasks and all(t.inputs["formulation"] == {"gauge": False} for t in tasks)
    plain = expand(cfg_of(GOOD.replace('["linf-kron", "linf-dq"]', '["linf-dq"]'), tmp_path, "p.toml"))
    assert {t.task_id for t in tasks}.isdisjoint(t.task_id for t in plain)  # the option is part of the task
    hd = expand(cfg_of(GOOD.replace('["linf-kron", "linf-dq"]', '["hd"]\noptions = { max_iter = 50 }'), tmp_path,
                       "h.toml"))
    assert all(t.inputs["options"] == {"max_iter": 50} for t in hd)
