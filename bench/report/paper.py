"""The paper's own numbers (Zhao, ICRA 2011) that the report puts beside ours."""

from __future__ import annotations

#: Our method names for the paper's labels.
PAPER_LABELS = {"linf-kron": "OUR1", "linf-dq": "OUR2", "linf-screw": "S", "hd": "HD", "zs": "ZS"}

#: Table I: average running time per trial (s), MATLAB 7.6 + SeDuMi on a Pentium 4 3.0 GHz, 10 motions.
TABLE_I_S = {"linf-kron": 0.1935, "zs": 2.6643, "linf-dq": 0.2025, "hd": 5.8863}


def label(method: str) -> str:
    """``linf-dq`` → ``OUR2 (linf-dq)``; other methods keep their name."""
    return f"{PAPER_LABELS[method]} ({method})" if method in PAPER_LABELS else method
