"""Study kinds: what a ``[[study]]`` is for, which decides the report section that shows it.

A study declares ``kind = "..."`` (one of :data:`KINDS`); its name is free. The report works on kinds: it
gives every task the *report name* of its study's kind (:func:`report_name`) before its sections select
rows, so a study named ``lab`` of kind ``real`` is shown in the real-data section exactly as one named
``real``. Kinds of one study each (``fig2``, ``table1``, …) may be declared once per config; kinds that
label their studies (``start``, ``sensitivity``, ``outliers``, ``real-select``, ``start-prior``) keep
the study's name as the label (``start-identity`` of kind ``start`` is the start ``identity``; a study
``mine`` of kind ``start`` is the start ``mine``).

A study without ``kind`` (configs written before the key existed) gets the kind its name implies under
the built-in naming (:func:`implied_kind`), else ``other``: such a study runs but is in no report
section, and the report says so in its Skipped section.
"""

from __future__ import annotations

import tomllib

#: kind -> what the report shows of it. Kinds that take one study per config:
SINGLE_KINDS = {
    "fig2": "section 1 (Fig. 2, accuracy versus noise) and the claims C1–C3",
    "table1": "section 2 (Table I, running time) and C4",
    "backends": "section 3 (backend comparison, native backends)",
    "backends-wrapped": "section 3 (wrapped backends: CVXPY routes, SeDuMi)",
    "real": "section 4 (real data) and C5",
    "real-windows": "section 4's windows and C5 (every window of n_poses poses)",
    "sensitivity-base": "the sensitivity study's default protocol (C1–C3 per condition)",
    "geometry": "the motion-geometry section: every method's accuracy per scenario (small motions, large "
                "translations, few and many poses)",
    "coverage": "the coverage section (95 % intervals of X against the known truth; runs no tasks: "
                "bench.coverage runs it)",
}
#: Kinds whose studies are labelled by their name: kind -> (prefix of the report name, what it shows).
LABELLED_KINDS = {
    "start": ("start-", "section 5 (starting values) and C6; the label is the start"),
    "start-prior": ("start-prior-", "section 5's prior starts (C6); the label names the prior"),
    "sensitivity": ("sens-", "the sensitivity study of C1–C3; the label is the condition"),
    "outliers": ("outliers-", "the outlier section and C7; the label is the rule"),
    "real-select": ("real-select-", "section 4's rows with Algorithm 1 (select = support/batch)"),
    "c3-condition": ("c3-", "claim C3's conditions on Fig. 2's trials (ZS's start, ZS's optimizer); the label "
                     "is the condition"),
}
OTHER = "other"
KINDS = (*SINGLE_KINDS, *LABELLED_KINDS, OTHER)
_SINGLE_REPORT_NAME = {"sensitivity-base": "sens-base"}


def implied_kind(name: str) -> str:
    """The kind a study name implies under the built-in naming (for studies without ``kind``)."""
    if name == "sens-base":
        return "sensitivity-base"
    if name in SINGLE_KINDS:
        return name
    if name == "real-select":
        return "real-select"
    for kind in ("start-prior", "start", "sensitivity", "outliers", "real-select", "c3-condition"):  # longest first
        if name.startswith(LABELLED_KINDS[kind][0]):
            return kind
    return OTHER


def report_name(name: str, kind: str) -> str:
    """The name the report's sections know a study of ``kind`` by (see the module docstring)."""
    if kind in SINGLE_KINDS:
        return _SINGLE_REPORT_NAME.get(kind, kind)
    if kind in LABELLED_KINDS:
        prefix = LABELLED_KINDS[kind][0]
        if name.startswith(prefix) or name == prefix[:-1]:
            return name
        return prefix + name
    return name


def kinds_of_text(config_text: str) -> dict[str, str]:
    """{study name: kind} of a stored config text (declared kinds, else implied); {} if it does not parse."""
    try:
        doc = tomllib.loads(config_text or "")
    except tomllib.TOMLDecodeError:
        return {}
    out = {}
    for st in doc.get("study", []):
        if isinstance(st, dict) and isinstance(st.get("name"), str):
            kind = st.get("kind")
            out[st["name"]] = kind if kind in KINDS else implied_kind(st["name"])
    return out
