"""The sensitivity study of C1–C3: conditions from the stored inputs, borrowing from sens-base, the
conditional rule, and the data conditions themselves (length unit, pose-level noise)."""

import json

import numpy as np
import pytest
from handeye_bench.bench.config import load_config
from handeye_bench.bench.report import claims, sensitivity, summary
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.bench.task_data import make_data
from handeye_bench.bench.task_model import seed_of
from handeye_bench.bench.tasks import expand

from handeye_bench.methods import estimate, parse
from tests.bench.test_claims import HD, OUR1, OUR2, ZS, base, stored

SIGMAS = (0.05, 0.1)


def sens_rows(study, scales, n=30, seed=0, data=None, formulation="{}"):
    """Rows of one sens-* study: method → (rotation, translation) error scale; common random numbers per
    trial (the same base errors for every method and study), each method with its own jitter."""
    rng = np.random.default_rng(seed)
    recs = []
    for sigma in SIGMAS:
        zR, zt = np.abs(rng.normal(size=(2, n))) + 0.2
        for m, (r, t) in scales.items():
            jR, jt = np.exp(0.15 * rng.normal(size=(2, n)))
            for k in range(n):
                d = {"kind": "synthetic", "n_motions": 10, "sigma": sigma, "sigma_t": 0.1 * sigma, **(data or {})}
                recs.append(base(study, m, scenario="sens", kind="synthetic", sigma=sigma, sigma_t=0.1 * sigma,
                                 n_motions=10, trial=k, data_seed=seed_of("data", seed, 10, k), status="optimal",
                                 e_R_fro=float(r * sigma * zR[k] * jR[k]), e_t_rel=float(t * sigma * zt[k] * jt[k]),
                                 formulation=formulation, inputs=json.dumps({"data": d})))
    return recs


GOOD = {OUR1: (1.0, 1.0), OUR2: (0.7, 0.7), HD: (0.5, 0.5), ZS: (2.0, 2.0)}


@pytest.mark.slow
def test_a_condition_that_flips_c1_makes_it_depend_on_it_with_the_flip_table(tmp_path):
    tasks = stored(tmp_path, sens_rows("sens-base", GOOD)
                   + sens_rows("sens-mm", {**GOOD, OUR2: (1.5, 1.5)}, data={"unit": "mm"}))
    per = claims.sensitivity(summary.sensitivity_trials(tasks))
    assert {c: v.verdict for c, v in per["C1"].items()} == {"base": "reproduced", "mm": "contradicted"}
    main = claims.accuracy_claim("C1", summary.sensitivity_trials(tasks).query("condition == 'base'"))
    v = claims.with_sensitivity(main, per["C1"])
    assert v.verdict == "depends on mm"
    assert "[base] reproduced; [mm] contradicted" in v.evidence and "Main run: reproduced" in v.evidence
    assert sensitivity.main_flips({"C1": main}, per)[:1] == ["C1 under `mm`: OUR2<OUR1 e_R contradicted "
                                                             "(main run: reproduced)"]
    rows = {r[0]: r for r in sensitivity.verdict_rows(per)}
    assert "**contradicted** (OUR2<OUR1 e_R:C OUR2<OUR1 e_t:C)" == rows["mm"][1]
    assert rows["base"][2].startswith("**reproduced**")  # C2 holds in both: HD best
    cond = summary.sensitivity_conditions(tasks).set_index("condition")
    assert cond.loc["mm", "unit"] == "mm" and cond.loc["base", "unit"] == "m"
    assert cond.loc["mm", "sigma_t_over_sigma"] == "0.1" and cond.loc["mm", "trials"] == 30


@pytest.mark.slow
def test_one_verdict_under_every_condition_keeps_the_default_verdict(tmp_path):
    tasks = stored(tmp_path, sens_rows("sens-base", GOOD) + sens_rows("sens-pose-noise", GOOD,
                                                                          data={"noise": "pose"}))
    per = claims.sensitivity(summary.sensitivity_trials(tasks))
    main = claims.Verdict("C2", "st", "not reproduced", "default evidence",
                          parts=(claims.Part("HD<OUR1 e_R", "not significant"),))
    v = claims.with_sensitivity(main, per["C2"])
    assert v.verdict == "not reproduced"  # no condition contradicts: the main run's word stands
    assert "no part contradicts the main result ([base] reproduced; [pose-noise] reproduced)" in v.evidence
    assert claims.with_sensitivity(main, {}) is main


@pytest.mark.slow
def test_an_our2_only_condition_borrows_the_other_methods_from_sens_base(tmp_path):
    tasks = stored(tmp_path, sens_rows("sens-base", GOOD)
                   + sens_rows("sens-gauge", {OUR2: (1.5, 1.5)}, formulation='{"gauge":true}'))
    sens = summary.sensitivity_trials(tasks)
    g = sens[sens["condition"] == "gauge"]
    assert sorted(g["method"].unique()) == sorted([OUR1, OUR2, HD, ZS])
    b = sens[sens["condition"] == "base"]
    key = ["method", "sigma", "trial"]
    merged = g.merge(b, on=key, suffixes=("_g", "_b"))
    other = merged["method"] != OUR2
    np.testing.assert_array_equal(merged.loc[other, "e_R_fro_g"], merged.loc[other, "e_R_fro_b"])
    assert (merged.loc[~other, "e_R_fro_g"] > merged.loc[~other, "e_R_fro_b"]).mean() > 0.75
    per = claims.sensitivity(sens)
    assert per["C1"]["gauge"].verdict == "contradicted"
    cond = summary.sensitivity_conditions(tasks).set_index("condition")
    assert cond.loc["gauge", "formulation"] == 'linf-dq {"gauge":true}' and cond.loc["gauge", "methods"] == OUR2


def test_pose_level_noise_keeps_the_geometry_and_moves_the_noise_onto_poses():
    clean_m, clean_p = synthetic_motions(8, 0, 0, 7), synthetic_motions(8, 0, 0, 7, noise="pose")
    np.testing.assert_allclose(clean_p.motions.RA, clean_m.motions.RA, atol=1e-12)
    np.testing.assert_allclose(clean_p.motions.tB, clean_m.motions.tB, atol=1e-12)
    noisy = synthetic_motions(8, 0.05, 0.005, 7, noise="pose").motions
    # noise on the shared pose between motions i and i+1 makes their rotation errors correlated
    err = np.array([np.linalg.norm(noisy.RB[i] - clean_m.motions.RB[i]) for i in range(8)])
    assert err.min() > 0
    with pytest.raises(ValueError, match="unknown noise model"):
        synthetic_motions(4, 0.1, 0.0, 1, noise="absolute")


def test_the_length_unit_changes_our1_but_not_a_closed_form():
    """Park–Martin (rotation, then least-squares translation) is equivariant under a change of length unit;
    OUR1's L∞ weighting is not (docs/mathematics.md §2.4)."""
    cfg = load_config("quick")
    tasks = {t.labels["study"]: t for t in expand(cfg) if t.labels["study"] in ("sens-base", "sens-mm")
             and t.inputs["trial"] == 3 and t.inputs["data"]["sigma"] == 0.1}
    m, mm = make_data(tasks["sens-base"]), make_data(tasks["sens-mm"])
    np.testing.assert_allclose(mm.fit.tA, 1000 * m.fit.tA)
    np.testing.assert_allclose(mm.t_X, 1000 * m.t_X)

    def rel(data, method):
        e = estimate(data.fit, method)
        return np.linalg.norm(e.t - data.t_X) / np.linalg.norm(data.t_X)

    assert rel(m, "park") == pytest.approx(rel(mm, "park"), rel=1e-6)
    assert abs(rel(m, "linf-kron") - rel(mm, "linf-kron")) > 1e-3 * rel(m, "linf-kron")


def test_protocol_rows_are_read_from_the_stored_inputs(tmp_path):
    from handeye_bench.bench.report import protocol

    recs = []
    for k, m in enumerate([OUR1, OUR2]):
        d = {"kind": "synthetic", "n_motions": 12, "sigma": 0.04, "sigma_t": 0.02, "unit": "mm"}
        recs.append(base("fig2", m, trial=k, formulation='{"gauge":true}' if m == OUR2 else "{}",
                         inputs=json.dumps({"data": d, "seed": 77, "options": {}})))
    rows = {r[0]: r[1] for r in protocol.protocol_rows(stored(tmp_path, recs))}
    assert rows["length unit the solvers see (Fig. 2)"].startswith("mm")
    assert rows["σ_t (Fig. 2)"].startswith("σ_t = 0.5 · σ")
    assert "12 motions" in rows["σ levels and trials (Fig. 2)"]
    assert "config seed 77" in rows["common random numbers"]
    assert rows["OUR2 normalisation and gauge"].startswith("linf-dq: normalisation = equality, gauge = True")
    assert "what Table I's time includes" not in rows  # no table1 study stored


@pytest.mark.parametrize(("line", "message"), [
    ('noise = "absolute"', r"scenario\[0\] 's'\.noise: 'absolute' is not one of motion, pose"),
    ('unit = "cm"', r"scenario\[0\] 's'\.unit: 'cm' is not one of m, mm"),
])
def test_bad_noise_model_or_unit_is_a_one_line_config_error(tmp_path, line, message):
    from handeye_bench.formulations.errors import HandEyeError

    p = tmp_path / "c.toml"
    p.write_text(f'[[scenario]]\nname = "s"\nsigma = [0.01]\n{line}\n[[study]]\nname = "x"\nmethods = ["park"]\n')
    with pytest.raises(HandEyeError, match=message):
        load_config(p)


def test_default_noise_and_unit_leave_the_task_inputs_and_ids_unchanged():
    cfg = load_config("quick")
    fig2 = [t for t in expand(cfg) if t.labels["study"] == "fig2"]
    assert all("noise" not in t.inputs["data"] and "unit" not in t.inputs["data"] for t in fig2)
    pose = [t for t in expand(cfg) if t.labels["study"] == "sens-pose-noise"]
    assert pose and all(t.inputs["data"]["noise"] == "pose" for t in pose)


def test_the_mm_condition_scales_lambda_so_hd_and_zs_solve_the_same_problem():
    """λ (1/length²) scaled with the unit: HD/ZS in mm with λ = 1e-6 mm⁻² give the fit they give in m with
    λ = 1 m⁻² (relative errors equal), so the mm condition changes only the L∞ methods."""
    cfg = load_config("quick")
    tasks = {t.labels["study"]: t for t in expand(cfg) if t.labels["study"] in ("sens-base", "sens-mm")
             and t.inputs["trial"] == 3 and t.inputs["data"]["sigma"] == 0.1}
    m, mm = make_data(tasks["sens-base"]), make_data(tasks["sens-mm"])

    def rel(data, method, lam):
        e = estimate(data.fit, method, parse(method, lam=lam))
        return np.linalg.norm(e.t - data.t_X) / np.linalg.norm(data.t_X)

    for method in ("hd", "zs"):
        assert rel(mm, method, 1e-6) == pytest.approx(rel(m, method, 1.0), rel=1e-5)
        assert rel(mm, method, 1.0) != pytest.approx(rel(m, method, 1.0), rel=1e-3)  # unscaled: another problem


def test_the_paper_config_runs_the_conditions_at_the_main_sample_size():
    cfg = load_config("paper")
    sens = [st for st in cfg.studies if st.name.startswith("sens-")]
    assert "sens-mm+lambda" in {st.name for st in sens}
    assert dict(next(st for st in sens if st.name == "sens-mm+lambda").options) == {"lam": 1e-6}
    assert all(cfg.scenarios[sc].trials == cfg.scenarios["fig2"].trials == 100 for st in sens for sc in st.scenarios)


@pytest.mark.slow
def test_a_part_study_of_a_condition_replaces_that_methods_rows(tmp_path):
    """sens-mm+lambda runs HD/ZS of the mm condition; HD/ZS rows left in sens-mm by an older config are not
    used twice (no duplicate pairs, no traceback)."""
    tasks = stored(tmp_path, sens_rows("sens-base", GOOD) + sens_rows("sens-mm", GOOD, data={"unit": "mm"})
                   + sens_rows("sens-mm+lambda", {HD: (0.5, 0.5), ZS: (2.0, 2.0)}, data={"unit": "mm"}))
    sens = summary.sensitivity_trials(tasks)
    mm = sens[sens["condition"] == "mm"]
    assert not mm.duplicated(["method", "sigma", "trial"]).any() and len(mm) == 4 * 2 * 30
    assert set(summary.sensitivity_conditions(tasks)["condition"]) == {"base", "mm"}
    assert claims.sensitivity(sens)["C2"]["mm"].verdict == "reproduced"


def test_the_quick_config_scales_lambda_with_the_unit_like_the_paper_config():
    """quick.toml's mm condition: the L∞ methods in sens-mm, HD/ZS in sens-mm+lambda with λ = 1e-6 mm⁻²."""
    cfg = load_config("quick")
    studies = {st.name: st for st in cfg.studies}
    assert set(studies["sens-mm"].methods) == {"linf-kron", "linf-dq"}
    assert set(studies["sens-mm+lambda"].methods) == {"hd", "zs"}
    assert dict(studies["sens-mm+lambda"].options) == {"lam": 1e-6}
