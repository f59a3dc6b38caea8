"""The store's ``trusted`` with the second-backend confirmation (bench/trust.py): an answer whose backend
returned no dual is trusted only when another backend's task on the same instance passed the check with its
duals and agrees on the objective — confirmed → trusted; disagreeing or absent → not trusted.

The store is a real run (linf-dq on Clarabel and ECOS, the same trials). No installed backend lacks duals, so
one stored answer is turned into what such a backend stores (its check's ``certified`` false, ``trusted`` 0,
as :func:`handeye_bench.verdict.judge` gives it); the confirming rows are the real ones."""

from __future__ import annotations

import json
import sqlite3
from contextlib import closing

import pandas as pd
import pytest
from handeye_bench.bench.store import load_tasks
from handeye_bench.bench.trust import confirm_store, confirmations, instance_key

from tests.conftest import stored_run, tiny_config

CONFIG = tiny_config({"name": "b", "methods": ["linf-dq"], "solvers": ["clarabel", "ecos"]}, run={"seed": 4},
                     scenario={"name": "s", "sigma": [0.05], "trials": 2},
                     studies=[{"name": "c", "methods": ["tsai"]}])


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    return stored_run(tmp_path_factory.mktemp("trust"), CONFIG)


@pytest.fixture
def store(base, tmp_path):
    p = tmp_path / "s.sqlite"
    p.write_bytes(base.read_bytes())
    return p


def _rows(store):
    return {(r.solver, r.trial): r for r in load_tasks(store).itertuples(index=False)}


def _sql(store, sql, *args):
    with closing(sqlite3.connect(store)) as db, db:
        db.execute(sql, args)


def _without_dual(store, solver, trial):
    """Make the stored answer of ``solver`` on ``trial`` what a backend without duals stores."""
    r = _rows(store)[(solver, trial)]
    chk = json.loads(r.check)
    chk["certified"] = False
    _sql(store, 'UPDATE tasks SET "check" = ?, trusted = 0 WHERE task_id = ?', json.dumps(chk), r.task_id)
    return r.task_id


@pytest.mark.slow
def test_a_run_leaves_every_answer_with_duals_as_the_worker_judged_it(base):
    rows = _rows(base)
    assert all(r.trusted == 1 and pd.isna(r.confirmed_by) for r in rows.values())  # checks passed, closed form
    assert instance_key(rows[("clarabel", 0)].inputs) == instance_key(rows[("ecos", 0)].inputs)
    assert instance_key(rows[("clarabel", 0)].inputs) != instance_key(rows[("clarabel", 1)].inputs)


@pytest.mark.slow
def test_confirmed_by_an_agreeing_second_backend_is_trusted(store):
    tid = _without_dual(store, "clarabel", 0)
    assert confirm_store(store) == 1
    r = _rows(store)[("clarabel", 0)]
    assert r.task_id == tid and r.trusted == 1 and r.confirmed_by == "ecos"
    assert pd.isna(_rows(store)[("clarabel", 1)].confirmed_by)  # another trial: nothing to confirm


@pytest.mark.slow
def test_a_disagreeing_second_backend_does_not_confirm(store):
    _without_dual(store, "clarabel", 0)
    other = _rows(store)[("ecos", 0)]
    _sql(store, "UPDATE tasks SET objective = ? WHERE task_id = ?", 1.17 * other.objective, other.task_id)
    assert confirm_store(store) == 0
    r = _rows(store)[("clarabel", 0)]
    assert r.trusted == 0 and pd.isna(r.confirmed_by)


@pytest.mark.slow
def test_no_second_backend_or_one_without_duals_does_not_confirm(store):
    _without_dual(store, "clarabel", 0)
    _without_dual(store, "ecos", 0)  # both without duals: neither confirms the other
    assert confirm_store(store) == 0
    assert _rows(store)[("clarabel", 0)].trusted == 0 and _rows(store)[("ecos", 0)].trusted == 0
    _sql(store, "DELETE FROM tasks WHERE solver = 'ecos'")  # absent
    assert confirmations(load_tasks(store)) == {_rows(store)[("clarabel", 0)].task_id: None}
    assert _rows(store)[("clarabel", 0)].trusted == 0


@pytest.mark.slow
def test_a_confirmation_is_recomputed_when_the_confirming_task_changes(store):
    _without_dual(store, "clarabel", 0)
    assert confirm_store(store) == 1
    other = _rows(store)[("ecos", 0)]
    _sql(store, "UPDATE tasks SET ok = 0 WHERE task_id = ?", other.task_id)  # e.g. a rerun that failed
    assert confirm_store(store) == 0 and _rows(store)[("clarabel", 0)].trusted == 0
