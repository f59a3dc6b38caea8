"""The claims ledger's verdict rules on small, hand-made summary tables (each verdict path once)."""

import numpy as np
import pandas as pd
from handeye_bench.bench.report import claims

SIG = [0.0, 0.02, 0.05, 0.1]


def curves(**methods):
    """e_R and e_t curves: each method maps to a per-σ multiplier of a base curve."""
    base = np.array([0.0, 1.0, 2.0, 3.0])
    df = pd.DataFrame({m: base * k for m, k in methods.items()}, index=pd.Index(SIG, name="sigma"))
    return {"e_R": df, "e_t": df.copy()}


def test_c1_c2_c3_paths():
    paper_like = curves(**{"linf-kron": 2.0, "linf-dq": 1.5, "hd": 1.0, "zs": 3.0})
    assert claims.c1(paper_like).verdict == "reproduced"
    assert claims.c2(paper_like).verdict == "reproduced"
    assert claims.c3(paper_like).verdict == "reproduced"
    flipped = curves(**{"linf-kron": 1.0, "linf-dq": 1.5, "hd": 1.2, "zs": 0.5})
    assert claims.c1(flipped).verdict == "not reproduced"
    assert claims.c2(flipped).verdict == "partly"  # HD beats OUR2 but not OUR1
    assert claims.c3(flipped).verdict == "not reproduced"
    mixed = curves(**{"linf-kron": 2.0, "linf-dq": 1.5, "hd": 1.0, "zs": 3.0})
    mixed["e_t"]["linf-dq"] = mixed["e_t"]["linf-kron"] * 2
    assert claims.c1(mixed).verdict == "partly"
    assert claims.c1({}).verdict == "no data"


def test_c4_uses_data_to_x_ratios():
    t = pd.DataFrame({"total_s": [0.001, 0.001, 0.03, 0.011], "solve_s": [0.0005, 0.0005, 0.02, 0.01]},
                     index=["linf-kron", "linf-dq", "hd", "zs"])
    v = claims.c4(t)
    assert v.verdict == "reproduced" and "hd/linf-dq = 30.00x" in v.evidence
    t.loc["hd", "total_s"] = 0.002
    assert claims.c4(t).verdict == "partly"
    t.loc["zs", "total_s"] = 0.002
    assert claims.c4(t).verdict == "not reproduced"


def test_c5():
    rows = pd.DataFrame({"dataset": ["a", "a", "b", "b"], "method": ["linf-dq", "hd"] * 2,
                         "pred_rot_deg_mean": [1.0, 1.0, 2.0, 1.0], "pred_trans_mm_mean": [5.0, 6.0, 5.0, 5.0]})
    assert claims.c5(rows).verdict == "partly"
    assert claims.c5(rows[rows.dataset == "a"]).verdict == "reproduced"
    assert claims.c5(rows[rows.dataset == "b"]).verdict == "not reproduced"


def _starts(zs_errors):
    n = len(zs_errors)
    rows = []
    for k, e in enumerate(zs_errors):
        rows += [("linf-dq", "", 0.05, k, True, 1.0), ("hd", "daniilidis (default)", 0.05, k, True, 1.0),
                 ("zs", "identity", 0.05, k, True, e)]
    assert n
    return pd.DataFrame(rows, columns=["method", "start", "sigma", "trial", "ok", "e_R_deg"])


def test_c6():
    assert claims.c6(_starts([1.0] * 9 + [179.0])).verdict == "reproduced"
    assert claims.c6(_starts([1.0] * 19 + [179.0])).verdict == "partly"
    assert claims.c6(_starts([1.2] * 10)).verdict == "partly"
    broken = _starts([1.0] * 10)
    broken.loc[0, "ok"] = False  # an L∞ row without an answer
    assert claims.c6(broken).verdict == "not reproduced"


def test_c7():
    def sel(removed, res_after, pred_after):
        return pd.DataFrame({"dataset": ["d", "d"], "select": ["", "support"], "ok": [1, 1], "n_fit": [8, 8],
                             "n_kept": [8, 8 - removed], "residual_max": [0.1, res_after],
                             "pred_rot_deg_mean": [2.0, pred_after], "message": [None, None]})
    assert claims.c7(sel(3, 0.01, 1.0)).verdict == "reproduced"
    assert claims.c7(sel(3, 0.01, 3.0)).verdict == "partly"
    assert claims.c7(sel(0, 0.1, 2.0)).verdict == "not reproduced"
