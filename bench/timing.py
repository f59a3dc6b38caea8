"""In-process timing of one method on seeded synthetic data (``handeye-bench time``, the scaling study).

What is timed: **data → X**, i.e. :func:`handeye_bench.methods.estimate` on ready :class:`Motions` (the degeneracy
check, dual quaternions, cone-data assembly, the solve and the recovery). Data generation is excluded:
the synthetic motions are drawn once, and every repeat gets a *fresh* ``Motions`` object over the same
arrays, so that nothing cached on the motions (dual quaternions, κ_t) carries over from one repeat to the
next. ``warmup`` untimed runs come first (imports, solver first-call costs, cached CSC structures).

Alongside the wall time, the solver's own reported time (``Estimate.solve_s``) and the assembly time
(``Estimate.build_s``) are summarised. Peak memory is measured in a separate, untimed run under
:mod:`tracemalloc` (Python and numpy allocations; memory a native solver allocates itself is not seen).

Benchmark hygiene: the machine may set ``OPENBLAS_CORETYPE`` / ``OPENBLAS_L2_SIZE`` (see the environment
notes); the record carries both variables and threadpoolctl's view of the BLAS so that a reader knows
which kernel ran. Unset both in the shell of a timing command (not in tests or CI) to time a current BLAS.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import time
import timeit
import tracemalloc
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from typing import Any

import numpy as np
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.formulations import formulation, linf_socp
from handeye_bench.formulations.motions import Motions, motions_from_poses
from handeye_bench.solvers.base import Settings
from threadpoolctl import threadpool_info

from handeye_bench import calibration as cal
from handeye_bench import solvers
from handeye_bench.calibration import calibrate
from handeye_bench.doctor import refuse_mistakes
from handeye_bench.methods import MethodOptions, estimate, get_method, parse, strategy_label
from handeye_bench.options import ActiveSet

DEFAULT_SIGMA_R = 0.01  # rad
DEFAULT_SIGMA_T = 0.01  # m


def fresh(m: Motions) -> Motions:
    """A new Motions over the same arrays (no cached dual quaternions or κ_t)."""
    return Motions(m.RA, m.tA, m.RB, m.tB)


def blas_record() -> dict[str, Any]:
    """OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE as set, and the BLAS kernel threadpoolctl sees."""
    out: dict[str, Any] = {k.lower(): os.environ.get(k) for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")}
    try:
        blas = [d for d in threadpool_info() if d.get("user_api") == "blas"]
        # numpy's own BLAS first (other packages, e.g. a solver wheel, may bundle another OpenBLAS)
        blas.sort(key=lambda d: "numpy" not in str(d.get("filepath", "")))
        if blas:
            out.update(blas_version=blas[0].get("version"), blas_architecture=blas[0].get("architecture"),
                       blas_threads=blas[0].get("num_threads"), blas=blas[0].get("internal_api"))
            out["blas_all"] = [f"{d.get('internal_api')} {d.get('version')} {d.get('architecture')} "
                               f"({d.get('num_threads')} threads)" for d in blas]
    except Exception:  # noqa: BLE001 — the record is informative only
        pass
    return out


def _pct(a: list[float], p: float) -> float:
    return float(np.percentile(np.asarray(a, dtype=float), p)) if a else float("nan")


def time_method(method: str, *, solver: str | None = None, strategy: str | None = None, motions: int = 10,
                repeats: int = 20, seed: int = 0, sigma_r: float = DEFAULT_SIGMA_R,
                sigma_t: float = DEFAULT_SIGMA_T, warmup: int = 1, settings: Settings | None = None,
                extra: Mapping[str, Any] | None = None, memory: bool = False,
                data: Motions | None = None) -> dict[str, Any]:
    """Time ``method`` ``repeats`` times on one seeded synthetic data set; returns the JSON record of
    ``handeye-bench time --json`` (keys ``wall_median_s``, ``wall_p10_s``, ``wall_p90_s``,
    ``solver_median_s``, ``build_median_s``, ``repeats``, ``method``, ``solver``, ``motions``, …)."""
    if repeats < 1:
        raise ValueError("repeats must be >= 1")
    m = get_method(method)
    base = data if data is not None else synthetic_motions(motions, sigma_r, sigma_t, seed).motions
    settings = settings or Settings()
    # the one validation of method options (handeye_bench.options): a strategy only where it applies
    opts = parse(method, solver=solver, profile=settings.profile, time_limit=settings.time_limit,
                 strategy=strategy,
                 **dict(extra or {}))
    last = None
    for _ in range(max(warmup, 0)):
        last = estimate(fresh(base), method, opts)
    wall, solve, build, call, cpu = [], [], [], [], []
    with gc_paused():
        for _ in range(repeats):
            mo = fresh(base)
            c0, t0 = time.process_time(), time.perf_counter()
            last = estimate(mo, method, opts)
            call.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)  # every thread of the process (BLAS or solver threads too)
            # data → X as the method measures it (assembly, solve, recovery); the whole call also holds the
            # input's degeneracy check and the independent residual check, reported as call_*.
            wall.append(last.total_s)
            solve.append(last.solve_s)
            build.append(last.build_s)
    rec: dict[str, Any] = {
        "method": method,
        "solver": last.solver if last is not None else (solver or m.default_solver),
        "strategy": strategy_label(m, opts),
        "motions": int(base.n),
        "repeats": repeats,
        "warmup": warmup,
        "seed": seed,
        "sigma_r": sigma_r,
        "sigma_t": sigma_t,
        "status": last.status,
        "wall_median_s": float(np.median(wall)),
        "wall_p10_s": _pct(wall, 10),
        "wall_p90_s": _pct(wall, 90),
        "wall_min_s": float(np.min(wall)),
        "solver_median_s": float(np.median(solve)),
        "solver_p10_s": _pct(solve, 10),
        "solver_p90_s": _pct(solve, 90),
        "build_median_s": float(np.median(build)),
        "call_median_s": float(np.median(call)),
        "call_cpu_median_s": float(np.median(cpu)),
        "wall_over_solver": float(np.median(wall) / np.median(solve)) if np.median(solve) > 0 else None,
    }
    if last.active_set is not None:
        rec.update(rounds=last.rounds, working_set_size=last.active_set.working_set_size,
                   lower_bound=last.lower_bound, upper_bound=last.upper_bound,
                   converged=last.active_set.converged)
    if memory:
        rec["peak_mem_mib"] = peak_memory_mib(base, method, opts)
    rec.update(blas_record())
    return rec


def peak_memory_mib(base: Motions, method: str, opts: MethodOptions) -> float:
    """Peak traced allocation (MiB) of one data → X run above what was allocated before it."""
    mo = fresh(base)
    gc.collect()
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        before = tracemalloc.get_traced_memory()[0]
        estimate(mo, method, opts)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return (peak - before) / 2**20


@contextmanager
def gc_paused() -> Iterator[None]:
    """Collect, then keep the garbage collector off while timing (a collection inside one repeat would be
    charged to that repeat)."""
    gc.collect()
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def side_by_side(specs: Mapping[str, tuple[str, MethodOptions]], data: Motions, repeats: int = 200,
                 warmup: int = 3) -> dict[str, dict[str, float]]:
    """Time several (method, options) on the same motions, interleaved round-robin so that a load change
    on a shared machine hits every entry alike; per entry the median / p10 / p90 wall (data → X) and the
    median solver-reported time."""
    for _ in range(warmup):
        for method, opts in specs.values():
            estimate(fresh(data), method, opts)
    wall: dict[str, list[float]] = {k: [] for k in specs}
    call: dict[str, list[float]] = {k: [] for k in specs}
    solve: dict[str, list[float]] = {k: [] for k in specs}
    with gc_paused():
        for _ in range(repeats):
            for key, (method, opts) in specs.items():
                mo = fresh(data)
                t0 = time.perf_counter()
                est = estimate(mo, method, opts)
                call[key].append(time.perf_counter() - t0)
                wall[key].append(est.total_s)  # data → X, as in time_method
                solve[key].append(est.solve_s)
    return {k: {"wall_median_s": float(np.median(wall[k])), "wall_p10_s": _pct(wall[k], 10),
                "wall_p90_s": _pct(wall[k], 90), "solver_median_s": float(np.median(solve[k])),
                "call_median_s": float(np.median(call[k]))}
            for k in specs}


#: The timing targets' candidates (P1, P2, the P5 pick), named: a backend registered later joins them only
#: when named here, never by being registered.
TIMING_SOLVERS: tuple[str, ...] = ("clarabel", "ecos", "scs", "qoco", "cvxopt", "moreau")


def native_socp_backends() -> list[str]:
    """The installed backends of :data:`TIMING_SOLVERS` (the timing targets' candidates)."""
    return [s for s in TIMING_SOLVERS if solvers.is_available(s)]


def native_solve_ratio(form: str = "dq", n: int = 10, solver: str | None = None, repeats: int = 300,
                       seed: int = 0) -> dict[str, Any]:
    """P2: wall time of the backend's own solve call (``solvers.backend(name).solve``) and of the
    dispatched :func:`solvers.solve` (with its independent check) against the solver-reported time, on
    prebuilt cone data of one seeded problem; interleaved, medians.

    Two denominators: the reported **solve** phase alone (``native_over_reported``), and, where the
    solver also reports its own setup (``Backend.setup_reported``: ECOS, SCS, QOCO), the reported **setup +
    solve** (``native_over_reported_total``): the wall time the solver itself accounts for, so that this
    ratio is what the suite adds. Clarabel reports no setup time; there both ratios are the same.
    ``solver`` defaults to :func:`solvers.default_solver` of SOCPs.
    """
    solver = solver or solvers.default_solver("SOCP")
    motions = synthetic_motions(n, DEFAULT_SIGMA_R, DEFAULT_SIGMA_T, seed).motions
    data = linf_socp(formulation(form).build(motions)).conic
    mod, st = solvers.backend(solver), Settings()
    with_setup = mod.setup_reported
    for _ in range(5):
        mod.solve(data, st)
        solvers.solve(data, solver, st)
    native, dispatch, reported, total = [], [], [], []
    gc.collect()
    for _ in range(repeats):
        t0 = time.perf_counter()
        sol = mod.solve(data, st)
        t1 = time.perf_counter()
        solvers.solve(data, solver, st)
        t2 = time.perf_counter()
        native.append(t1 - t0)
        dispatch.append(t2 - t1)
        rep = sol.solve_s if sol.solve_s is not None else float("nan")
        reported.append(rep)
        total.append(rep + (sol.setup_s or 0.0) if with_setup else rep)
    rep_med, tot_med, nat = float(np.median(reported)), float(np.median(total)), float(np.median(native))
    return {"solver": solver, "form": form, "motions": n, "native_median_s": nat,
            "dispatch_median_s": float(np.median(dispatch)), "reported_median_s": rep_med,
            "reported_total_median_s": tot_med, "setup_reported": with_setup,
            "native_over_reported": nat / rep_med, "native_over_reported_total": nat / tot_med,
            "dispatch_over_reported": float(np.median(dispatch)) / rep_med}


def poses_to_x(hand: np.ndarray, eye: np.ndarray, solver: str, settings: Settings, check: bool,
               method: str = "linf-dq", doctor: bool = True) -> np.ndarray:
    """The user's call from poses to X: the public ``handeye_bench.calibrate`` (input validation, motions
    from the eye-in-hand poses, the data doctor unless ``doctor`` is False, the κ_t refusal of degenerate
    data, the conic problem, the solve, the recovery and the per-motion residuals); with ``check`` the
    independent residual check of the answer as well. The bootstrap of X's intervals is off
    (``bootstrap=0``): it re-solves the problem 100 times by default, which is not poses → X."""
    return calibrate(hand, eye, method=method, solver=solver, profile=settings.profile, check=check,
                     bootstrap=0, ignore_doctor=not doctor).X


def pose_level_ratio(n: int = 10, repeats: int = 300, seed: int = 0, warmup: int = 20) -> dict[str, Any]:
    """P1′ / P1″: poses → X (:func:`poses_to_x`, N motions from N + 1 poses) against ``cv2.calibrateHandEye``
    (Daniilidis) on the same poses (OpenCV's call including the lists of rotations and translations it
    takes). A first pass (``repeats`` // 4 rounds, no check) picks the fastest native SOCP backend; the
    measured pass then runs OpenCV, that backend without the independent check (P1′), with it (P1″), and
    P1′ without the data doctor (``+no-doctor``), once per round in a random order (seeded), and reports per
    call the medians of wall time and of the calling thread's CPU time, and as ``ratio`` /
    ``ratio_with_check`` / ``ratio_no_doctor`` the **median of the per-round ratios** (each round's calls saw
    the same machine state), in wall and in CPU time."""
    import cv2

    motions = synthetic_motions(n, DEFAULT_SIGMA_R, DEFAULT_SIGMA_T, seed).motions
    eye, hand = motions.absolute_poses()  # A^abs = target2cam, B^abs = gripper2base (eye-in-hand)
    st = Settings()

    def opencv():
        return cv2.calibrateHandEye(list(hand[:, :3, :3]), list(hand[:, :3, 3]), list(eye[:, :3, :3]),
                                    list(eye[:, :3, 3]), method=cv2.CALIB_HAND_EYE_DANIILIDIS)

    def ours(s: str, check: bool, doctor: bool = True):
        return lambda: poses_to_x(hand, eye, s, st, check, doctor=doctor)

    pick = _interleaved({s: ours(s, False) for s in native_socp_backends()}, max(repeats // 4, 10), warmup)
    best = min(pick, key=lambda k: pick[k]["wall_median_s"])
    calls = {"opencv-daniilidis": opencv, best: ours(best, False), best + "+check": ours(best, True),
             best + "+no-doctor": ours(best, False, doctor=False)}
    load = os.getloadavg()[0]
    med = _interleaved(calls, repeats, warmup, seed=seed)
    ratios = {name: {clock: med[key]["ratio_" + clock] for clock in ("wall", "cpu")}
              for name, key in (("ratio", best), ("ratio_with_check", best + "+check"),
                                ("ratio_no_doctor", best + "+no-doctor"))}
    return {"motions": n, "poses": n + 1, "repeats": repeats, "fastest": best,
            "selection": {k: v["wall_median_s"] for k, v in pick.items()}, "calls": med, **ratios,
            "load_1min_before": load, "load_1min_after": os.getloadavg()[0]}


def _interleaved(calls: Mapping[str, Any], repeats: int, warmup: int, seed: int = 0) -> dict[str, dict[str, float]]:
    """Each call run once per round, ``repeats`` rounds, in a random order per round (seeded; GC off): per call
    the median wall time and calling-thread CPU time (s), and the medians of its per-round ratios to the
    first call (``ratio_wall``, ``ratio_cpu``)."""
    for _ in range(warmup):
        for f in calls.values():
            f()
    keys = list(calls)
    wall = np.empty((repeats, len(keys)))
    cpu = np.empty((repeats, len(keys)))
    rng = np.random.default_rng(seed)
    with gc_paused():
        for r in range(repeats):
            for j in rng.permutation(len(keys)):
                f = calls[keys[j]]
                c0, t0 = time.thread_time(), time.perf_counter()
                f()
                wall[r, j], cpu[r, j] = time.perf_counter() - t0, time.thread_time() - c0
    out = {}
    for j, k in enumerate(keys):
        out[k] = {"wall_median_s": float(np.median(wall[:, j])), "cpu_median_s": float(np.median(cpu[:, j])),
                  "ratio_wall": float(np.median(wall[:, j] / wall[:, 0])),
                  "ratio_cpu": float(np.median(cpu[:, j] / np.maximum(cpu[:, 0], 1e-9)))}
    return out


def pose_breakdown(n: int = 10, solver: str = "ecos", repeats: int = 7, number: int = 200, seed: int = 0
                   ) -> dict[str, float]:
    """Where P1′'s time goes: each stage of ``calibrate(hand, eye, solver=solver, check=False, bootstrap=0)``
    timed alone on the same N + 1 poses (µs of the calling thread's CPU, the minimum over ``repeats`` runs
    of ``number`` calls: the least disturbed; stages are timed on their own inputs, so they need not add up to
    the whole call exactly), beside OpenCV's Daniilidis and the whole call with and without the data doctor."""
    import cv2

    motions = synthetic_motions(n, DEFAULT_SIGMA_R, DEFAULT_SIGMA_T, seed).motions
    eye, hand = motions.absolute_poses()
    req = cal.request(solver=solver, check=False, bootstrap=0)
    mo = motions_from_poses(hand, eye, "eye-in-hand", "consecutive")
    rotation_error = cal._checked_poses(hand, eye)[2]  # (what calibrate's pose check hands the doctor)
    decl = formulation("dq")
    opts = dict(req.options.formulation)
    blocks = decl.build(mo, **opts)
    data = linf_socp(blocks)
    st = req.options.settings
    sol = solvers.solve(data.conic, solver, st, check=False)
    est = estimate(fresh(mo), req.method, req.options)

    def fresh_motions() -> Motions:
        return Motions(mo.RA, mo.tA, mo.RB, mo.tB)

    stages = {
        "opencv-daniilidis": lambda: cv2.calibrateHandEye(
            list(hand[:, :3, :3]), list(hand[:, :3, 3]), list(eye[:, :3, :3]), list(eye[:, :3, 3]),
            method=cv2.CALIB_HAND_EYE_DANIILIDIS),
        "calibrate (P1')": lambda: poses_to_x(hand, eye, solver, st, False),
        "calibrate without the doctor": lambda: poses_to_x(hand, eye, solver, st, False, doctor=False),
        "request (validated, cached)": lambda: cal.request(solver=solver, check=False, bootstrap=0),
        "pose check": lambda: cal.check_poses(hand, eye),
        "motions from poses": lambda: motions_from_poses(hand, eye, "eye-in-hand", "consecutive"),
        "data doctor": lambda: refuse_mistakes(hand, eye, "eye-in-hand", mo, req.min_kappa, True, rotation_error),
        "Motions validation": fresh_motions,
        "kappa_t": lambda: fresh_motions().kappa,
        "dual quaternions": lambda: fresh_motions().dual_quaternions,
        "blocks (dq)": lambda: decl.build(mo, **opts),
        "cone data (linf_socp)": lambda: linf_socp(blocks),
        f"solve ({solver}, dispatched)": lambda: solvers.solve(data.conic, solver, st, check=False),
        "recover + residuals": lambda: (data.recover(sol.z), blocks.residuals(sol.z)),
        "estimate (kappa to X)": lambda: estimate(fresh_motions(), req.method, req.options),
        "answer (verdict, X, motion errors)": lambda: cal._answer(req, est, mo, hand, eye),
        "independent check (P1'')": lambda: solvers.attach_check(data.conic, sol, st),
    }
    out = {}
    for name, f in stages.items():
        f()
        best = min(timeit.repeat(f, timer=time.thread_time, number=number, repeat=repeats))
        out[name] = best / number * 1e6
    out["load_1min"] = os.getloadavg()[0]
    return out


#: The parts of :func:`measure_targets`, by the name ``--only`` takes.
PARTS = ("P1", "P2", "pose", "breakdown", "P3_10k", "P3_1m")


def measure_targets(repeats: int = 300, large: bool = True, only: tuple[str, ...] = PARTS) -> dict[str, Any]:
    """The performance targets measured side by side in one run (``python -m handeye_bench.bench.timing``):
    issue 7's P1–P3 and issue 15's P5 (poses → X against OpenCV, :func:`pose_level_ratio`, key
    ``P1' P1'' poses → X``); ``only``: the parts of :data:`PARTS` to run."""
    out: dict[str, Any] = {"blas": blas_record(), "load_1min": os.getloadavg()[0]}
    native = native_socp_backends()
    if "P1" in only:
        small = synthetic_motions(10, DEFAULT_SIGMA_R, DEFAULT_SIGMA_T, 0).motions
        specs = {f"linf-dq/{s}": ("linf-dq", MethodOptions(solver=s)) for s in native}
        specs["opencv-daniilidis"] = ("opencv-daniilidis", MethodOptions())
        specs["daniilidis"] = ("daniilidis", MethodOptions())
        specs = {k: v for k, v in specs.items() if get_method(v[0]).available()}
        p1 = side_by_side(specs, small, repeats)
        out["P1"] = p1
        if "opencv-daniilidis" in p1:
            best = min((k for k in p1 if k.startswith("linf-dq")), key=lambda k: p1[k]["wall_median_s"])
            out["P1_ratio"] = {"fastest": best,
                               "ratio": p1[best]["wall_median_s"] / p1["opencv-daniilidis"]["wall_median_s"]}
    if "P2" in only:
        out["P2"] = [native_solve_ratio(solver=s, repeats=repeats) for s in native]
    if "pose" in only:
        try:
            import cv2  # noqa: F401
        except ImportError:
            out["P1' P1'' poses → X"] = "OpenCV is not installed (the [opencv] extra)"
        else:
            out["P1' P1'' poses → X"] = pose_level_ratio(repeats=repeats)
    if "breakdown" in only:
        try:
            import cv2  # noqa: F401
        except ImportError:
            out["P1' breakdown (us)"] = "OpenCV is not installed (the [opencv] extra)"
        else:
            out["P1' breakdown (us)"] = pose_breakdown()
    default = solvers.default_solver("SOCP")
    if "P3_10k" in only:
        mid = synthetic_motions(10_000, DEFAULT_SIGMA_R, DEFAULT_SIGMA_T, 0).motions
        act = MethodOptions(solver=default, strategy=ActiveSet())
        p3 = side_by_side({"monolithic": ("linf-dq", MethodOptions(solver=default)),
                           "active-set": ("linf-dq", act)}, mid, repeats=3, warmup=1)
        out["P3_10k"] = {**p3, "speedup": p3["monolithic"]["wall_median_s"] / p3["active-set"]["wall_median_s"]}
    if large and "P3_1m" in only:
        out["P3_1m"] = time_method("linf-dq", solver=default, strategy="active-set", motions=1_000_000,
                                   repeats=5, memory=True)
    return out


def main(argv: list[str] | None = None) -> int:
    """``python -m handeye_bench.bench.timing``: the speed targets (:func:`measure_targets`) as JSON."""
    p = argparse.ArgumentParser(prog="python -m handeye_bench.bench.timing",
                                description="measure the speed targets P1-P5 on this machine and print them as "
                                            "JSON (minutes; the 1,000,000-motion P3 run needs a few GB of RAM)")
    p.add_argument("--no-large", dest="large", action="store_false",
                   help="leave out the 1,000,000-motion active-set run (P3_1m)")
    p.add_argument("--only", action="append", choices=PARTS, metavar="PART",
                   help=f"run only this part (repeatable; one of {', '.join(PARTS)}): 'pose' is P1' / P1'' "
                        "(poses → X against OpenCV), 'breakdown' where P1' spends its time, "
                        "P3_1m the exact L∞ at 10⁶ motions")
    p.add_argument("--repeats", type=int, default=300, help="rounds per measurement (default 300)")
    args = p.parse_args(argv)
    if args.repeats < 1:
        p.error("--repeats must be >= 1")
    only = tuple(args.only) if args.only else PARTS
    print(json.dumps(measure_targets(repeats=args.repeats, large=args.large, only=only), indent=1, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
