"""Every outcome of the real-data ledger rows C8–C10 (bench/report/claims_real.py), on real-window rows crafted
here, written into a real SQLite store and read back through the report's own table (summary.windows_table).

Each window has a base error and a base time shared by every method (the same poses), and each method its own
jitter, so the population RMS ratio of two methods' errors and the median ratio of their times are the ratios
of their scales."""

import itertools
import json

import numpy as np
import pandas as pd
import pytest
from handeye_bench.bench.report import claims, claims_real, summary
from handeye_bench.bench.store import Store, load_tasks

OUR1, OUR2, HD, ZS = claims.OUR1, claims.OUR2, claims.HD, claims.ZS
ALL = (OUR1, OUR2, HD, ZS)
_ids = itertools.count()


def windows_store(tmp_path, acc=None, cpu=None, wall=None, n=40, recordings=("rec-a", "rec-b"), methods=ALL,
                  jitter=0.1):
    """real-windows rows: per method (rotation, translation) error scale ``acc`` and CPU time scale ``cpu``
    (ms; wall time ``wall`` when it differs, else the CPU time ×1.2); windows of 4 poses, step 1."""
    acc = acc or {}
    cpu = cpu or {}
    wall = wall or {}
    rng = np.random.default_rng(3)
    recs = []
    for ds in recordings:
        base_e = np.abs(rng.normal(size=(2, n))) + 0.5
        base_t = np.exp(0.3 * rng.normal(size=n))
        for m in methods:
            r, t = acc.get(m, (1.0, 1.0))
            jr, jt, jc = np.exp(jitter * rng.normal(size=(3, n)))
            c = cpu.get(m, 1.0) * 1e-3 * base_t * jc
            w = wall.get(m, 1.2 * cpu.get(m, 1.0)) * 1e-3 * base_t * jc
            for k in range(n):
                linf = m.startswith("linf-")
                recs.append(dict(
                    task_id=f"w{next(_ids):07d}", study="real-windows", scenario=ds, kind="dataset", method=m,
                    family="linf" if linf else "nonlinear", solver="clarabel" if linf else "ipopt",
                    profile="default", ok=1, status="optimal", trial=0, n_fit=2, n_pred=1,
                    inputs=json.dumps({"data": {"window": k}}),
                    pred_rot_deg_mean=float(r * base_e[0, k] * jr[k]),
                    pred_trans_mm_mean=float(t * base_e[1, k] * jt[k]),
                    cpu_s=float(c[k]), call_s=float(w[k]), total_s=float(0.9 * w[k]), load_1m=2.0))
    path = tmp_path / f"w{next(_ids)}.sqlite"
    with Store(path) as st:
        st.put(recs, "crafted")
    return summary.windows_table(load_tasks(path))


# --- C8: quaternion (OUR2, HD) against matrix (OUR1) methods ---------------------------------------------------

@pytest.mark.slow
def test_c8_every_outcome(tmp_path):
    better = windows_store(tmp_path, acc={OUR2: (0.7, 0.7), HD: (0.7, 0.7)})
    v = claims_real.c8(better)
    assert v.verdict == "reproduced" and len(v.parts) == 8 and "99.38% intervals" in v.evidence  # 0.05/8
    worse = claims_real.c8(windows_store(tmp_path, acc={OUR2: (1.4, 1.4), HD: (1.4, 1.4)}))
    assert worse.verdict == "contradicted" and "rec-a rotation OUR2<OUR1" in worse.decided_by
    split = claims_real.c8(windows_store(tmp_path, acc={OUR2: (0.7, 1.4), HD: (0.7, 1.4)}))
    assert split.verdict == "mixed" and "translation OUR2<OUR1" in split.decided_by.split(";")[0]
    same = claims_real.c8(windows_store(tmp_path))
    assert same.verdict == "not reproduced" and "not significant" in same.decided_by
    assert claims_real.c8(windows_store(tmp_path, methods=(OUR2, HD))).verdict == "no data"


# --- C9: Table II's time ratios ------------------------------------------------------------------------------

@pytest.mark.slow
def test_c9_every_outcome(tmp_path):
    fast = claims_real.c9(windows_store(tmp_path, cpu={ZS: 20.0, HD: 40.0}))
    assert fast.verdict == "reproduced" and len(fast.parts) == 16, fast.evidence
    assert "paper 14.9x" in fast.evidence and "load (1-min average) median 2.00" in fast.evidence
    modest = claims_real.c9(windows_store(tmp_path, cpu={ZS: 2.0, HD: 3.0}))  # faster, but not by Table II's
    assert modest.verdict == "mixed", modest.evidence
    assert "rec-a HD/OUR1 ≥ 14.9x" in modest.decided_by and "rec-a HD/OUR1 > 1" in modest.decided_by
    slower = claims_real.c9(windows_store(tmp_path, cpu={ZS: 0.5, HD: 0.5}))
    assert slower.verdict == "contradicted"
    at_paper = claims_real.c9(windows_store(tmp_path, cpu={ZS: 3.5, HD: 14.9, OUR2: 1.3}, jitter=0.6, n=12))
    assert at_paper.verdict == "not reproduced", at_paper.evidence  # sizes straddle the paper's factors
    assert claims_real.c9(windows_store(tmp_path, methods=(OUR1, OUR2, HD))).verdict == "no data"


@pytest.mark.slow
def test_c9_decides_on_cpu_time_not_wall_time(tmp_path):
    """A loaded machine inflates ZS's and HD's wall time to 20x/40x; their CPU time is only 2x/3x: the size
    parts are contradicted (CPU decides), the wall ratio is listed beside."""
    v = claims_real.c9(windows_store(tmp_path, cpu={ZS: 2.0, HD: 3.0}, wall={ZS: 20.0, HD: 40.0}))
    assert v.verdict == "mixed" and "ZS/OUR1 CPU 2" in v.evidence and "(wall 16" in v.evidence


# --- C10: OUR1 and OUR2 equally fast (equivalence, the package's margin) -----------------------------------------

@pytest.mark.slow
def test_c10_every_outcome(tmp_path):
    same = claims_real.c10(windows_store(tmp_path, jitter=0.05))
    assert same.verdict == "reproduced" and "the package's" in same.evidence
    assert claims_real.c10(windows_store(tmp_path, cpu={OUR2: 2.0})).verdict == "contradicted"
    assert claims_real.C10_MARGIN == 1.5  # the paper's own Table II ratio, 0.1805 / 0.1347 = 1.34, lies inside
    near = claims_real.c10(windows_store(tmp_path, cpu={OUR2: 1.5}, jitter=0.3, n=12))
    assert near.verdict == "not reproduced", near.evidence  # the interval straddles the margin
    assert claims_real.c10(windows_store(tmp_path, methods=(OUR2, HD))).verdict == "no data"


@pytest.mark.slow
def test_c10_joins_the_synthetic_timings_and_can_be_mixed(tmp_path):
    """Equal on the windows, OUR2 twice OUR1 on Table I's synthetic trials: mixed, the synthetic part named."""
    w = windows_store(tmp_path, jitter=0.05, recordings=("rec-a",))
    rng = np.random.default_rng(1)
    common = np.exp(0.2 * rng.normal(size=20))
    rows = [{"method": m, "solver": "clarabel", "scenario": "timing", "sigma": 0.05, "trial": k, "data_seed": k,
             "total_s": f * 1e-3 * common[k], "solve_s": f * 1e-3 * common[k], "call_s": f * 1e-3 * common[k],
             "cpu_s": f * 1e-3 * common[k] * np.exp(0.05 * rng.normal()), "load_1m": 1.0}
            for m, f in ((OUR1, 1.0), (OUR2, 2.0)) for k in range(20)]
    v = claims_real.c10(w, pd.DataFrame(rows))
    assert v.verdict == "mixed" and "synthetic (Table I) OUR2≈OUR1 contradicted" in v.decided_by
