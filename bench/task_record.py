"""The record of a task: the flat dict the store keeps per task (keys :data:`bench.store.TASK_COLUMNS`).

:func:`base_record` fills the input columns, :func:`fill_estimate` and :func:`fill_certificate` the
columns of a finished run, :func:`failure_record` is the record the runner writes when it had to kill a
worker (time limit) or the worker died (crash)."""

from __future__ import annotations

import dataclasses
import datetime as _dt
import math
import statistics
from typing import Any

import numpy as np
from handeye_bench.bench.store import TASK_COLUMNS
from handeye_bench.bench.task_data import TaskData
from handeye_bench.bench.task_model import Task, canonical

from handeye_bench import metrics
from handeye_bench.certify import certificate_of
from handeye_bench.methods import METHODS, from_study, start_label, strategy_label
from handeye_bench.verdict import judge


def utcnow() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="microseconds")


def method_options(task: Task):
    """The task's typed method options, parsed from the study's raw tables (None for the debug hooks)."""
    inp = task.inputs
    if task.labels["family"] == "debug":
        return None
    # conic methods (and the SDP relaxations) get the task's backend; baselines use their own solver
    solver = inp["solver"] if task.labels["family"] in ("linf", "l2", "sdp") else None
    return from_study(inp["method"], inp["options"], inp["formulation"], inp["profile"], inp["time_limit"],
                      task.method_seed, solver, bool(inp.get("certify", False)))


def fill_certificate(rec: dict, task: Task, data: TaskData, est, opts) -> None:
    """cert_* columns: an sdp-* method's own certificate, or (study ``certify = true``) the certificate of
    an hd/zs/nlp-* answer, computed after the timed calls (verification, not part of data → X)."""
    if opts is None:  # the debug hooks
        return

    cert = certificate_of(est, data.fit, task.inputs["method"], opts)
    if cert is not None:
        rec["cert_lower_bound"], rec["cert_gap"] = _f(cert.lower_bound), _f(cert.gap)
        rec["cert_global"] = int(bool(cert.is_global))
    # the verdict of calibrate, without its second-backend confirmation of a backend that returns no dual
    rec["trusted"] = int(judge(est, METHODS[task.inputs["method"]].family, cert).trusted)


def fill_estimate(rec: dict, task: Task, data: TaskData, ests: list, cpu: list | None = None) -> None:
    """The result columns of a finished run: ``ests`` is one (Estimate, call wall time s) per timed repeat,
    ``cpu`` the process CPU time (s) of each of those calls (``cpu_s``; None: not measured)."""
    est = ests[0][0]
    rec["status"] = est.status
    rec["ok"] = int(bool(est.ok))
    rec["solver"] = est.solver or rec["solver"]
    rec["message"] = est.message or None
    rec["objective"] = _f(est.objective)
    rec["iterations"] = None if est.iterations is None else int(est.iterations)
    rec["X"] = canonical([[_f(v) for v in row] for row in est.X.tolist()]) if est.ok else None
    times = {"build_s": [_f(e.build_s) for e, _ in ests], "solve_s": [_f(e.solve_s) for e, _ in ests],
             "total_s": [_f(e.total_s) for e, _ in ests], "call_s": [w for _, w in ests]}
    if cpu is not None:
        times["cpu_s"] = [_f(c) for c in cpu]
    for k in ("build_s", "solve_s", "total_s", "call_s", "cpu_s"):
        if k in times:
            rec[k] = _median(times[k])
    rec["times"] = canonical(times)
    if est.residuals is not None and len(est.residuals):
        r = np.asarray(est.residuals, dtype=float)
        rec["residual_max"] = _f(np.max(r))
        rec["residual_rms"] = _f(np.sqrt(np.mean(r * r)))
    kept = est.kept
    rec["n_kept"] = len(kept) if kept is not None else None
    try:
        rec["kappa"] = _f(data.fit.kappa)
    except Exception:  # noqa: BLE001
        pass
    if est.check is not None:
        rec["check"] = canonical(_jsonable(est.check))
        ok = getattr(est.check, "success", getattr(est.check, "ok", None))
        rec["check_ok"] = None if ok is None else int(bool(ok))
    detail: dict[str, Any] = {}
    if kept is not None and (task.inputs["data"]["kind"] == "dataset" or task.inputs["options"].get("select")):
        detail["kept"] = [int(i) for i in kept]
    if est.lower_bound is not None:
        detail["lower_bound"] = _jsonable(est.lower_bound)
        detail["upper_bound"] = _jsonable(est.upper_bound)
    if est.removed is not None:
        detail["removed"] = [int(i) for i in est.removed]
        if data.test is not None:  # real data: the X-independent screw congruence |θ_A − θ_B| per fit motion
            detail["screw_gap_deg"] = [_f(v) for v in metrics.screw_gap_deg(data.fit)]
    if est.selection_rounds:
        detail["rounds"] = [{"motions": r.n_motions, "delta": r.delta, "removed": list(r.removed)}
                            for r in est.selection_rounds]
    elif est.rounds is not None:
        detail["rounds"] = est.rounds
    if data.outliers:
        detail["outliers"] = list(data.outliers)
    if data.R_X is not None:
        rec.update(metrics.truth_errors(est.R, est.t, data.R_X, data.t_X))
        for k in ("e_R_fro", "e_R_deg", "e_t_abs", "e_t_rel"):
            rec[k] = _f(rec[k])
    elif data.test is not None:
        rec["n_fit"] = data.fit.n
        rec["n_pred"] = data.test.n
        if est.ok:
            pe = metrics.prediction_errors(est.R, est.t, data.test)
            rec["pred_rot_deg_mean"] = _f(np.mean(pe["rot_deg"]))
            rec["pred_rot_deg_median"] = _f(np.median(pe["rot_deg"]))
            rec["pred_rot_deg_max"] = _f(np.max(pe["rot_deg"]))
            rec["pred_rot_fro_mean"] = _f(np.mean(pe["rot_fro"]))
            rec["pred_trans_mm_mean"] = _f(np.mean(pe["trans_mm"]))
            rec["pred_trans_mm_median"] = _f(np.median(pe["trans_mm"]))
            rec["pred_trans_mm_max"] = _f(np.max(pe["trans_mm"]))
            rec["pred_trans_rel_mean"] = _f(np.nanmean(pe["trans_rel"]))
            detail["pred_rot_deg"] = [_f(v) for v in pe["rot_deg"]]
            detail["pred_trans_mm"] = [_f(v) for v in pe["trans_mm"]]
    rec["detail"] = canonical(detail) if detail else None


def base_record(task: Task) -> dict:
    """The input columns of a task's record (every other column None)."""
    rec = dict.fromkeys(TASK_COLUMNS)
    inp = task.inputs
    d = inp["data"]
    opts = inp["options"]
    start, strategy = _ran(task)
    rec.update(task_id=task.task_id, study=inp["study"], scenario=inp["scenario"], kind=d["kind"],
               method=inp["method"], family=task.labels["family"], solver=inp["solver"],
               profile=inp["profile"], sigma=d.get("sigma"), sigma_t=d.get("sigma_t"),
               n_motions=d.get("n_motions"), trial=inp["trial"],
               dataset=task.labels.get("dataset"), dataset_sha256=d.get("sha256"), setup=d.get("setup"),
               options=canonical(opts), select=opts.get("select"), start=start,
               strategy=strategy, formulation=canonical(inp["formulation"]),
               repeats=task.repeats, time_limit=task.time_limit, data_seed=task.data_seed,
               method_seed=task.method_seed, inputs=canonical(inp), warmed=0, attempt=1)
    if d["kind"] == "dataset":
        rec["n_motions"] = d["n_poses"] - 1
    return rec


def _ran(task: Task) -> tuple[str | None, str | None]:
    """(start, strategy) that the task runs, for the store: the method's default start when the study set
    none, None where the method takes no start or no strategy."""
    if task.labels["family"] == "debug":
        return task.inputs["options"].get("start"), task.inputs["options"].get("strategy")

    m = METHODS[task.inputs["method"]]
    try:
        opts = method_options(task)
    except Exception:  # noqa: BLE001 — refused options: the record says why; nothing ran
        return None, None
    return start_label(m, opts), strategy_label(m, opts)


def failure_record(task: Task, status: str, message: str, worker: str, started_at: str | None = None,
                   wall_s: float | None = None) -> dict:
    """Record of a task the runner had to abandon (killed at its time limit, or its worker died)."""
    rec = base_record(task)
    rec.update(status=status, ok=0, message=message, worker=worker, started_at=started_at or utcnow(),
               finished_at=utcnow(), wall_s=wall_s)
    return rec


def _median(values: list) -> float | None:
    v = [x for x in values if x is not None]
    return statistics.median(v) if v else None


def _f(v) -> float | None:
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def _jsonable(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if obj is None or isinstance(obj, bool | int | str):
        return obj
    if hasattr(obj, "__dict__"):
        return {k: _jsonable(v) for k, v in vars(obj).items() if not k.startswith("_")}
    return str(obj)
