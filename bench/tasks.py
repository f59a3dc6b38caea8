"""Tasks of a benchmark matrix: the expansion of a config into tasks, and the run of one task.

:func:`expand` turns a config into :class:`~bench.task_model.Task` objects (the task model, ids and seeds:
:mod:`bench.task_model`); :func:`execute` runs one task in the current process — its data
(:mod:`bench.task_data`), the warm-up and the timed repeats, the warnings caught — and returns its store
record (:mod:`bench.task_record`, a flat dict whose keys are :data:`bench.store.TASK_COLUMNS`).
"""

from __future__ import annotations

import os
import signal
import socket
import time
import traceback
import warnings

import numpy as np
from handeye_bench.bench.config import DEBUG_METHODS, Config
from handeye_bench.bench.task_data import TaskData, dataset_size, make_data
from handeye_bench.bench.task_model import SCHEMA_VERSION, Task, canonical, seed_of, task_id_of
from handeye_bench.bench.task_record import (
    base_record,
    fill_certificate,
    fill_estimate,
    method_options,
    utcnow,
)
from handeye_bench.formulations.errors import HandEyeError
from handeye_bench.formulations.result import Estimate

from handeye_bench import solvers
from handeye_bench.certify import certifiable
from handeye_bench.methods import METHODS, estimate


def _method_info(name: str):
    if name in DEBUG_METHODS:
        return "debug", None

    m = METHODS[name]
    return m.family, m


def _solver_ok(solver: str, problem_class: str) -> bool:
    try:
        return problem_class in solvers.backend(solver).problem_classes
    except ImportError:
        return False


def _weight(solver: str) -> float:
    """The scheduling weight of a task on ``solver``: its backend's cost class, or 1 for a baseline's own
    solver (Ipopt, OpenCV, a closed form), which is no registered backend."""
    return solvers.backend(solver).weight if solvers.is_registered(solver) else 1.0


def expand(cfg: Config) -> list[Task]:
    """All tasks of a config, in a deterministic order (study, scenario, σ, trial, method, solver, profile;
    consecutive tasks share their data, which workers then generate once).

    Conic methods (SOCP/QP) run once per listed solver that takes their problem class (incompatible
    pairs such as a QP-only backend with an SOCP are skipped) and once per profile; other methods run
    once, with their own solver and the ``default`` profile. Duplicate ids (the same inputs twice in one
    study) are dropped.
    """
    tasks: list[Task] = []
    seen: set[str] = set()
    for study in cfg.studies:
        if study.kind == "coverage":  # no tasks: bench.coverage runs it (calibrate with the bootstrap)
            continue
        combos = []  # (method, family, solver, profile)
        for mname in study.methods:
            family, m = _method_info(mname)
            if m is not None and m.problem_class is not None:
                solver_list = study.solvers if study.solvers is not None else (m.default_solver,)
                for solver in (s for s in solver_list if _solver_ok(s, m.problem_class)):
                    combos.extend((mname, family, solver, p) for p in study.profiles)
            else:
                combos.append((mname, family, m.default_solver if m is not None else "debug", "default"))
        for sname in study.scenarios:
            sc = cfg.scenarios[sname]
            for point in _points(sc):
                for trial in range(sc.trials):
                    for options in study.option_variants():
                        for mname, family, solver, profile in combos:
                            t = _task(cfg, study, sc, point, mname, family, solver, profile, trial, options)
                            if t.task_id not in seen:
                                seen.add(t.task_id)
                                tasks.append(t)
    return tasks


def _points(sc) -> list[dict]:
    if sc.kind == "synthetic":
        # the noise model and unit enter the inputs only when not the default (existing task ids stay)
        extra = {k: v for k, v, d in (("noise", sc.noise, "motion"), ("unit", sc.unit, "m"),
                                      ("outliers", sc.outliers, 0)) if v != d}
        if sc.outliers:
            extra.update(outlier_deg=sc.outlier_deg, outlier_m=sc.outlier_m)
        if sc.motion_deg is not None:  # motion geometry (the geometry study): only when set
            extra["motion_deg"] = list(sc.motion_deg)
        if sc.motion_m is not None:
            extra["motion_m"] = sc.motion_m
        return [{"kind": "synthetic", "n_motions": sc.n_motions, "sigma": s, "sigma_t": sc.sigma_t(s), **extra}
                for s in sc.sigmas]
    n_poses, n_motions, total = dataset_size(sc.path, sc.format, sc.n_poses)
    if n_motions - sc.fit_motions < 1:
        raise HandEyeError(f"scenario {sc.name!r}: {sc.path} gives {n_motions} consecutive motions; "
                           f"fit_motions = {sc.fit_motions} leaves none to predict")
    point = {"kind": "dataset", "sha256": sc.sha256, "format": sc.format, "setup": sc.setup,
             "n_poses": n_poses, "fit_motions": sc.fit_motions}
    if not sc.windows:
        return [point]
    # every window of n_poses consecutive poses: poses w .. w + n_poses - 1 (the first window is the split)
    return [{**point, "window": w} for w in range(total - n_poses + 1)]


def _task(cfg: Config, study, sc, point: dict, method: str, family: str, solver: str, profile: str,
          trial: int, options: dict | None = None) -> Task:
    options = study.options if options is None else options
    inputs = {"v": SCHEMA_VERSION, "seed": cfg.seed, "study": study.name, "scenario": sc.name, "data": point,
              "trial": trial, "method": method, "solver": solver, "profile": profile,
              "options": options, "formulation": study.formulation, "min_kappa": study.min_kappa,
              "repeats": study.repeats, "time_limit": study.time_limit}
    if study.certify and method in _certifiable():
        inputs["certify"] = True  # only when set, so that the ids of every other task stay as they were
    tid = task_id_of(inputs)
    data_seed = seed_of("data", cfg.seed, point["n_motions"], trial) if point["kind"] == "synthetic" else None
    labels = {"study": study.name, "scenario": sc.name, "family": family,
              "path": sc.path, "dataset": os.path.basename(sc.path) if sc.path else None}
    key = (method, solver, profile, canonical(options), canonical(study.formulation), point["kind"],
           point.get("n_motions", point.get("n_poses")))
    return Task(tid, inputs, labels, data_seed, seed_of("method", tid), study.repeats, study.time_limit,
                cfg.kill_grace, cfg.warmup, _weight(solver), cfg.debug, key)


def _certifiable() -> tuple[str, ...]:
    return certifiable()


# --- the run of one task ----------------------------------------------------------------------------

#: Warm-up keys already run in this process.
WARMED: set[tuple] = set()


def worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def needs_warmup(task: Task) -> bool:
    return task.warmup and task.warmup_key not in WARMED


def _run_debug(task: Task, data: TaskData):
    m = task.inputs["method"]
    if not task.debug:
        raise RuntimeError(f"{m} is a test hook, enabled only by [debug] enabled = true")
    if m == "debug-hang":
        time.sleep(1e9)
    if m == "debug-crash":
        os.kill(os.getpid(), signal.SIGSEGV)
        time.sleep(10)
    if m == "debug-raise":
        raise RuntimeError("debug-raise: deliberate failure")
    time.sleep(float(task.inputs["options"].get("seconds", 0.0)))
    R = data.R_X if data.R_X is not None else np.eye(3)
    t = data.t_X if data.t_X is not None else np.zeros(3)
    return Estimate(R, t, m, "debug", "optimal", objective=0.0, iterations=0)


def _estimate_once(task: Task, data: TaskData, opts):
    if task.inputs["method"] in DEBUG_METHODS:
        return _run_debug(task, data)

    return estimate(data.fit, task.inputs["method"], opts, min_kappa=task.inputs["min_kappa"])


def execute(task: Task, worker: str | None = None) -> dict:
    """Run one task here; never raises for a failing method (the record carries status and reason)."""
    started = utcnow()
    t0 = time.perf_counter()
    rec = base_record(task)
    rec["worker"] = worker or worker_name()
    rec["started_at"] = started
    caught: list[str] = []
    try:
        with warnings.catch_warnings(record=True) as wlist:
            warnings.simplefilter("always")
            opts = method_options(task)
            if needs_warmup(task):
                rec["warmed"] = 1
                try:
                    _estimate_once(task, make_data(task), opts)
                except Exception:  # noqa: BLE001 — the timed call below reports the failure
                    pass
                WARMED.add(task.warmup_key)
                wlist.clear()
            ests, cpu = [], []
            rec["load_1m"] = _load_1m()  # the machine's load as the timed calls begin (beside their times)
            for _ in range(task.repeats):
                # fresh Motions per call: what they compute lazily (dual quaternions, κ) is timed every time
                data = make_data(task)
                w0, c0 = time.perf_counter(), time.process_time()
                est = _estimate_once(task, data, opts)
                # CPU time of this process over the same span as the wall time (every thread of the worker;
                # the runner pins BLAS/OpenMP to one thread, so this is the solving thread's time)
                cpu.append(time.process_time() - c0)
                ests.append((est, time.perf_counter() - w0))
            caught = sorted({str(w.message) for w in wlist})
        fill_estimate(rec, task, data, ests, cpu)
        fill_certificate(rec, task, data, ests[0][0], opts)
    except Exception as exc:  # noqa: BLE001 — a failing task is a record, not a crash

        rec["status"] = "error"
        rec["ok"] = 0
        where = traceback.extract_tb(exc.__traceback__)[-1]
        prefix = "refused: " if isinstance(exc, HandEyeError) else ""
        rec["message"] = (f"{prefix}{type(exc).__name__}: {exc}"
                          f" (at {os.path.basename(where.filename)}:{where.lineno})")
    rec["warnings"] = canonical(caught) if caught else None
    rec["wall_s"] = time.perf_counter() - t0
    rec["finished_at"] = utcnow()
    return rec


def _load_1m() -> float | None:
    """The 1-minute load average of the machine (None where the platform has none)."""
    try:
        return float(os.getloadavg()[0])
    except (OSError, AttributeError):
        return None


def execute_batch(tasks: list[Task]) -> list[dict]:
    """Run tasks in order in this process (the Dask path without isolation)."""
    return [execute(t) for t in tasks]
