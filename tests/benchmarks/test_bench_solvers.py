"""Benchmarks: formulation × SOCP backend × N, closed forms, OpenCV, CasADi/Ipopt, active set vs monolithic.

Groups: ``<formulation> N=<N>`` holds, for every SOCP backend, the native solve on prebuilt cone data
(``native[...]``: the backend module's own call, what P2 compares with the solver-reported time kept in
``extra_info``), the dispatched solve (``dispatch[...]``: :func:`solvers.solve`, including its independent
check) and data → X (``data-to-X[...]``: :func:`handeye_bench.methods.estimate` on fresh motions). ``baselines
N=<N>`` holds the closed forms, OpenCV and the Ipopt methods; ``scale N=<N>`` the active set against the
monolithic solve. No speed is asserted; in CI (``--benchmark-disable``) every body runs once.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.bench.timing import fresh, pose_breakdown, pose_level_ratio, poses_to_x
from handeye_bench.formulations import formulation, linf_socp
from handeye_bench.formulations.status import OK_STATUSES
from handeye_bench.solvers.base import Settings

from handeye_bench import solvers
from handeye_bench.methods import METHODS, MethodOptions, estimate
from handeye_bench.options import ActiveSet, Monolithic

SIZES = (10, 100, 1000)
FORMS = ("kron", "dq", "screw")
#: Backends that are minutes at N = 1000 on kron (13 000 rows through a modelling layer or a MATLAB-style
#: solver) run only at the smaller sizes.
SLOW = {"sedumi": 100, "cvxpy-ecos_bb": 100, "scs": 1000}
SIGMA = 0.01
SETTINGS = Settings()


def socp_backends() -> list[str]:
    return [n for n in solvers.available_solvers if "SOCP" in solvers.backend(n).problem_classes]


@cache
def motions(n: int, seed: int = 0):
    return synthetic_motions(n, SIGMA, SIGMA, seed).motions


@cache
def cone_data(form: str, n: int):
    return linf_socp(formulation(form).build(motions(n))).conic


def _cases():
    for form in FORMS:
        for n in SIZES:
            for name in socp_backends():
                if n > SLOW.get(name, 10**9):
                    continue
                yield pytest.param(form, n, name, id=f"{form}-N{n}-{name}")


CASES = list(_cases())


@pytest.mark.parametrize(("form", "n", "name"), CASES)
def test_native(benchmark, form, n, name):
    benchmark.group = f"{form} N={n}"
    benchmark.name = f"native[{name}]"
    data = cone_data(form, n)
    mod = solvers.backend(name)
    sol = benchmark(mod.solve, data, SETTINGS)
    assert sol.status in OK_STATUSES, sol.message
    benchmark.extra_info.update(solver_reported_s=sol.solve_s, setup_s=sol.setup_s, iterations=sol.iterations,
                                status=sol.status, kind="native")


@pytest.mark.parametrize(("form", "n", "name"), CASES)
def test_dispatch(benchmark, form, n, name):
    benchmark.group = f"{form} N={n}"
    benchmark.name = f"dispatch[{name}]"
    sol = benchmark(solvers.solve, cone_data(form, n), name, SETTINGS)
    assert sol.ok, sol.message
    benchmark.extra_info.update(solver_reported_s=sol.solve_s, kind="dispatch")


@pytest.mark.parametrize(("form", "n", "name"), CASES)
def test_data_to_x(benchmark, form, n, name):
    benchmark.group = f"{form} N={n}"
    benchmark.name = f"data-to-X[{name}]"
    base = motions(n)
    opts = MethodOptions(solver=name, settings=SETTINGS)
    est = benchmark(lambda: estimate(fresh(base), f"linf-{form}", opts))
    assert est.ok, est.message
    benchmark.extra_info.update(solver_reported_s=est.solve_s, build_s=est.build_s, kind="data-to-X")


BASELINES = [m for m, meth in METHODS.items() if meth.family in ("closed-form", "opencv", "nonlinear")]
#: OpenCV's calibrateHandEye forms the motions of *every* pair of the N + 1 poses it is given (O(N²): 5 s
#: at N = 1000), so it is benchmarked up to N = 100 only.
MAX_N = {"opencv": 100}


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize("method", BASELINES)
def test_baseline(benchmark, method, n):
    if not METHODS[method].available():
        pytest.skip(f"{method} is not available here")
    if n > MAX_N.get(METHODS[method].family, n):
        pytest.skip(f"{METHODS[method].family} is O(N^2) in the number of poses; benchmarked up to N = 100")
    benchmark.group = f"baselines N={n}"
    benchmark.name = f"data-to-X[{method}]"
    base = motions(n)
    est = benchmark(lambda: estimate(fresh(base), method))
    assert est.ok, est.message
    benchmark.extra_info.update(solver_reported_s=est.solve_s, kind="data-to-X")


@pytest.mark.parametrize("strategy", ["monolithic", "active-set"])
def test_scale_10k(benchmark, strategy):
    """P3's ratio: active set against one monolithic Clarabel SOCP at N = 10⁴."""
    benchmark.group = "scale N=10000"
    benchmark.name = f"linf-dq[clarabel {strategy}]"
    base = motions(10_000)
    opts = MethodOptions(solver="clarabel", settings=SETTINGS,
                         strategy=ActiveSet() if strategy == "active-set" else Monolithic())
    est = benchmark.pedantic(lambda: estimate(fresh(base), "linf-dq", opts), rounds=3 if strategy ==
                             "monolithic" else 10, warmup_rounds=1)
    assert est.ok
    benchmark.extra_info.update(solver_reported_s=est.solve_s, objective=est.objective)


def test_scale_1m(benchmark, bench_large):
    """P3: active-set linf-dq at N = 10⁶ (only with --bench-large: the data take ~10 s to draw)."""
    if not bench_large:
        pytest.skip("10^6 motions only with --bench-large")
    benchmark.group = "scale N=1000000"
    benchmark.name = "linf-dq[clarabel active-set]"
    base = motions(1_000_000)
    opts = MethodOptions(solver="clarabel", settings=SETTINGS, strategy=ActiveSet())
    est = benchmark.pedantic(lambda: estimate(fresh(base), "linf-dq", opts), rounds=5, warmup_rounds=1)
    assert est.ok and est.active_set.converged
    benchmark.extra_info.update(rounds=est.rounds, working_set_size=est.active_set.working_set_size,
                                lower_bound=est.lower_bound, upper_bound=est.upper_bound)
    assert np.isfinite(est.upper_bound)


@pytest.mark.parametrize("check", [False, True], ids=["P1-prime", "P1-double-prime"])
@pytest.mark.parametrize("solver", ["qoco", "ecos", "clarabel"])
def test_poses_to_x(benchmark, solver, check):
    """P1′ / P1″: the public ``calibrate`` from N + 1 = 11 poses (bootstrap off; ``bench.timing.poses_to_x``),
    without and with the independent check; the OpenCV reference is ``baselines N=10`` / bench.timing's
    paired ratio (``python -m handeye_bench.bench.timing --only pose``)."""
    if not solvers.is_available(solver):
        pytest.skip(f"{solver} is not installed")
    benchmark.group = "poses-to-X N=10"
    benchmark.name = f"calibrate[{solver}{' +check' if check else ''}]"
    eye, hand = motions(10).absolute_poses()
    X = benchmark(lambda: poses_to_x(hand, eye, solver, SETTINGS, check))
    assert np.isfinite(X).all()


def test_pose_level_ratio_reports_every_ratio():
    """bench.timing's P1′ / P1″ measurement runs and names its ratios (a few rounds: not a timing)."""
    pytest.importorskip("cv2")
    out = pose_level_ratio(repeats=4, warmup=1)
    for key in ("ratio", "ratio_with_check", "ratio_no_doctor"):
        assert set(out[key]) == {"wall", "cpu"} and all(v > 0 for v in out[key].values())
    assert out["fastest"] in out["selection"] and len(out["calls"]) == 4


def test_pose_breakdown_times_every_stage():
    """bench.timing's P1′ breakdown (``--only breakdown``) runs every stage once and reports µs for each."""
    pytest.importorskip("cv2")
    out = pose_breakdown(repeats=1, number=1)
    assert {"opencv-daniilidis", "calibrate (P1')", "data doctor", "dual quaternions",
            "cone data (linf_socp)"} <= set(out)
    assert all(v > 0 for k, v in out.items() if k != "load_1min")
