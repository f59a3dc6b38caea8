"""The store's ``trusted`` with the second-backend confirmation of :mod:`handeye_bench.verdict` (rule 3).

A worker stores each task's verdict on its own (``trusted`` by :func:`handeye_bench.verdict.judge`): a conic
answer whose backend returned no dual has the check ``unverified`` and is not trusted. The library trusts
such an answer when a second backend that returns duals solved the same problem, passed the check and
agrees on the objective; the benchmark already has that second solve whenever a study runs the same
problem on several backends. So after every run, :func:`confirm_store` applies the same rule to the task
table:

- an answer *needs confirmation* when it is finite (``ok``), of a conic family (``linf``, ``l2``), its check
  succeeded without a dual (``check.success`` and not ``check.certified``) and it has no certificate
  (a certificate decides on its own, rule 2);
- it is *confirmed by* a task on the same instance (the same hashed inputs but for the backend, the study,
  the repeats and the time limit: same data, method, options, formulation and profile) whose backend
  returned duals and passed the check (``check.success`` and ``check.certified``), with objectives that agree
  within the confirmed answer's check tolerance (:func:`handeye_bench.verdict.agrees`);
- a confirmed answer gets ``trusted = 1`` and ``confirmed_by`` = that backend (the first in name order);
  an unconfirmed one ``trusted = 0`` and ``confirmed_by`` NULL (recomputed from the whole table each time,
  so a resumed run gives the same column).
"""

from __future__ import annotations

import json
import sqlite3
from contextlib import closing
from pathlib import Path
from types import SimpleNamespace

import pandas as pd
from handeye_bench.formulations.errors import HandEyeError

from handeye_bench.verdict import CONIC_FAMILIES, agrees

#: Inputs that do not change the problem a task solves (the instance key is the inputs without them).
NOT_THE_INSTANCE = ("solver", "study", "repeats", "time_limit")


def _check(raw) -> dict:
    try:
        return json.loads(raw) if isinstance(raw, str) else {}
    except json.JSONDecodeError:
        return {}


def instance_key(inputs: str) -> str:
    """The task's inputs without :data:`NOT_THE_INSTANCE`, as canonical JSON."""
    doc = json.loads(inputs)
    return json.dumps({k: v for k, v in doc.items() if k not in NOT_THE_INSTANCE}, sort_keys=True)


def confirmations(tasks: pd.DataFrame) -> dict[str, str | None]:
    """task_id → the backend that confirms it (None: not confirmed), for every task that needs
    confirmation (module docstring); other tasks are not in the result."""
    checks = [_check(c) for c in tasks["check"]]
    need, by_key = [], {}
    for i, (row, chk) in enumerate(zip(tasks.itertuples(index=False), checks, strict=True)):
        if not chk or not chk.get("success") or row.ok != 1 or not isinstance(row.inputs, str):
            continue
        key = instance_key(row.inputs)
        if chk.get("certified"):
            by_key.setdefault(key, []).append(i)
        elif row.family in CONIC_FAMILIES and pd.isna(row.cert_global):
            need.append((i, key))
    out: dict[str, str | None] = {}
    for i, key in need:
        me, chk = tasks.iloc[i], checks[i]
        tol = SimpleNamespace(tolerance=SimpleNamespace(**chk.get("tolerance", {"abs": 0.0, "rel": 0.0})))
        ok = sorted(str(tasks.iloc[j]["solver"]) for j in by_key.get(key, [])
                    if tasks.iloc[j]["solver"] != me["solver"]
                    and agrees(float(me["objective"]), float(tasks.iloc[j]["objective"]), tol))
        out[str(me["task_id"])] = ok[0] if ok else None
    return out


def confirm_store(store: str | Path) -> int:
    """Apply :func:`confirmations` to the store's ``trusted`` and ``confirmed_by`` columns; returns how many
    answers a second backend confirmed."""
    try:
        with closing(sqlite3.connect(store, timeout=30.0)) as db:
            tasks = pd.read_sql_query('SELECT task_id, ok, family, solver, objective, cert_global, "check", inputs '
                                      "FROM tasks", db)
            conf = confirmations(tasks)
            with db:
                db.executemany("UPDATE tasks SET trusted = ?, confirmed_by = ? WHERE task_id = ?",
                               [(int(s is not None), s, t) for t, s in conf.items()])
    except sqlite3.DatabaseError as exc:
        raise HandEyeError(f"{store}: cannot update the trusted column ({exc})") from None
    return sum(s is not None for s in conf.values())
