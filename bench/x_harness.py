"""Same-results harness: the answers of many seeded calls, to compare two versions of the code bit for bit.

Two grids, each a fixed list of real calls on seeded synthetic data:

- ``motions`` (default): :func:`handeye_bench.methods.estimate` on ready motions — seeded data sets × L∞ /
  L2 / NLP methods × formulations × backends, plus the exact L∞ active set at 10³–10⁵ motions (4,944
  calls); it records X.
- ``poses``: the public :func:`handeye_bench.calibrate` from 11 poses (``bootstrap=0``, the doctor off so
  that only the path from poses to X is compared) — seeds × both setups × the conic methods × the native
  backends installed × the independent check on and off (5,200 calls with ECOS, QOCO and Clarabel); it
  records X, the per-motion errors (deg, mm), κ_t, the objective and the verdict's ``trusted``.

``python -m handeye_bench.bench.x_harness [--grid poses] --out A.npz`` runs a grid and stores each call's
values with its label (NaN where the call refused or failed); ``--compare A.npz B.npz`` prints, per recorded
value, how many calls differ and the largest relative change, and exits 1 when X moves by more than
``--tol`` (default 1e-12, relative to the call's largest |X| entry) or a call answered in one file only.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Iterator

import numpy as np
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.formulations.errors import HandEyeError

from handeye_bench import solvers
from handeye_bench.calibration import calibrate
from handeye_bench.methods import estimate, parse

#: (method, backends) of the motions grid; every backend is native (no CVXPY) so that the run is quick.
SMALL = (
    ("linf-kron", ("clarabel", "ecos", "qoco")), ("linf-dq", ("clarabel", "ecos", "qoco")),
    ("linf-screw", ("clarabel", "ecos", "qoco")), ("l2-kron", ("clarabel", "osqp")),
    ("l2-dq", ("clarabel", "osqp")), ("l2-screw", ("clarabel", "osqp")),
    ("nlp-dq", ("ipopt",)), ("nlp-kron", ("ipopt",)),
)
#: motions per small data set, noise (rad; translation noise is a tenth of it, metres) and seeds
SIZES = (4, 10, 30, 100, 1500)
SIGMAS = (0.0, 0.002, 0.02)
SEEDS = range(26)
#: (motions, seeds) of the active-set part (linf-dq, linf-screw, linf-kron; default backend)
ACTIVE = ((1_000, range(6)), (10_000, range(3)), (100_000, range(1)))

#: The poses grid: its methods (every conic formulation, both costs), backends (where installed; the L2
#: QP on those that take QPs), seeds and poses per data set.
POSE_METHODS = ("linf-dq", "linf-kron", "linf-screw", "l2-dq", "l2-kron")
POSE_BACKENDS = ("clarabel", "ecos", "qoco")
POSE_SEEDS = 100
POSES = 11


def calls() -> Iterator[tuple[str, int, float, int, str, str | None]]:
    """The motions grid: (method, motions, sigma, seed, solver, strategy) of every call, in a fixed order."""
    for n in SIZES:
        for sigma in SIGMAS:
            for seed in SEEDS:
                if n == 1500 and seed >= 2:  # the pairing / κ_t paths above 1024 motions: a few suffice
                    continue
                for method, backends in SMALL:
                    if method.startswith("nlp") and (seed >= 6 or n > 100):
                        continue
                    for solver in backends:
                        yield method, n, sigma, seed, solver, None
    for n, seeds in ACTIVE:
        for seed in seeds:
            for method in ("linf-dq", "linf-screw", "linf-kron"):
                yield method, n, 0.01, seed, "clarabel", "active-set"


def pose_calls(seeds: int = POSE_SEEDS) -> Iterator[tuple[int, str, str, str, bool]]:
    """The poses grid: (seed, setup, method, backend, check) of every call, in a fixed order."""
    for seed in range(seeds):
        for setup in ("eye-in-hand", "eye-to-hand"):
            for method in POSE_METHODS:
                for backend in POSE_BACKENDS:
                    if not solvers.is_available(backend):
                        continue
                    if method.startswith("l2-") and "QP" not in solvers.backend(backend).problem_classes:
                        continue
                    for check in (False, True):
                        yield seed, setup, method, backend, check


def run(limit: int | None = None) -> tuple[list[str], np.ndarray]:
    """The motions grid: labels and X (k, 12) = [vec R, t] of every call (NaN rows where a call refused)."""
    labels, xs = [], []
    data: dict[tuple[int, float, int], object] = {}
    for i, (method, n, sigma, seed, solver, strategy) in enumerate(calls()):
        if limit is not None and i >= limit:
            break
        key = (n, sigma, seed)
        if key not in data:
            data[key] = synthetic_motions(n, sigma, 0.1 * sigma, seed).motions
        x = np.full(12, np.nan)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                est = estimate(data[key], method, parse(method, solver=solver, strategy=strategy))
            if est.R is not None and est.t is not None:
                x = np.concatenate([np.asarray(est.R).reshape(-1), np.asarray(est.t)])
        except HandEyeError:
            pass
        labels.append(f"{method}/{solver}/{strategy or 'monolithic'}/n={n}/sigma={sigma}/seed={seed}")
        xs.append(x)
    return labels, np.array(xs)


def run_poses(seeds: int = POSE_SEEDS, limit: int | None = None) -> dict[str, np.ndarray]:
    """The poses grid: labels, X (k, 12) = [vec R, t], the per-motion errors (k, 2 (POSES - 1): rotation deg
    then translation mm) and (κ_t, objective, trusted) per call; NaN where a call refused or gave no answer."""
    grid = list(pose_calls(seeds))[:limit]
    x = np.full((len(grid), 12), np.nan)
    errors = np.full((len(grid), 2 * (POSES - 1)), np.nan)
    scalars = np.full((len(grid), 3), np.nan)
    poses: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for c, (seed, setup, method, backend, check) in enumerate(grid):
        if seed not in poses:
            poses[seed] = synthetic_motions(POSES - 1, 0.01, 0.01, seed).motions.absolute_poses()
        eye, hand = poses[seed]
        if setup == "eye-to-hand":
            hand = np.linalg.inv(hand)  # a base-to-gripper chain: eye-to-hand poses of the same motions
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                cal = calibrate(hand, eye, setup=setup, method=method, solver=backend, check=check, bootstrap=0,
                                ignore_doctor=True)
        except HandEyeError:
            continue
        x[c] = np.concatenate([cal.X[:3, :3].reshape(-1), cal.X[:3, 3]])
        if cal.motion_errors is not None:
            errors[c] = np.concatenate([cal.motion_errors.rotation_deg, cal.motion_errors.translation_mm])
        scalars[c] = (cal.kappa, np.nan if cal.objective is None else cal.objective, float(cal.trusted))
    labels = [f"{m}/{b}/{setup}/check={chk}/seed={s}" for s, setup, m, b, chk in grid]
    return {"labels": np.array(labels), "x": x, "motion_errors": errors, "scalars": scalars}


def compare(a_path: str, b_path: str, tol: float) -> int:
    """Print, per value recorded in both harness files, the calls that differ and the largest relative change;
    1 when X moves by more than ``tol`` or a call answered in one file only."""
    a, b = np.load(a_path), np.load(b_path)
    if list(a["labels"]) != list(b["labels"]):
        print("the two files hold different calls")
        return 1
    xa, xb = a["x"], b["x"]
    fa, fb = np.isfinite(xa).all(1), np.isfinite(xb).all(1)
    both = fa & fb
    scale = np.maximum(np.abs(xa[both]).max(1), 1e-300)
    rel = np.abs(xa[both] - xb[both]).max(1) / scale
    worst = int(np.argmax(rel)) if len(rel) else -1
    identical = int((xa[both] == xb[both]).all(1).sum())
    print(f"{len(xa)} calls: {int(both.sum())} answered in both, {int((fa != fb).sum())} in one only; "
          f"{identical} bit-identical; largest relative change of X {rel.max() if len(rel) else 0.0:.3g}"
          + (f" ({a['labels'][both][worst]})" if worst >= 0 else ""))
    for key in sorted(set(a.files) & set(b.files) - {"labels", "x"}):
        va, vb = a[key].reshape(len(xa), -1), b[key].reshape(len(xa), -1)
        same = (va == vb) | (np.isnan(va) & np.isnan(vb))
        with np.errstate(invalid="ignore"):
            change = np.where(same, 0.0, np.abs(va - vb) / np.maximum(np.nanmax(np.abs(va), axis=1, initial=0.0),
                                                                       1e-300)[:, None])
        print(f"{key}: {int((~same.all(axis=1)).sum())} calls differ; largest relative change "
              f"{float(np.nanmax(change, initial=0.0)):.3g}")
    return int(bool((fa != fb).any()) or (len(rel) > 0 and rel.max() > tol))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m handeye_bench.bench.x_harness", description=__doc__)
    p.add_argument("--grid", choices=("motions", "poses"), default="motions",
                   help="estimate on motions (4,944 calls) or calibrate from poses (5,200 calls)")
    p.add_argument("--out", help="write the recorded values of every call here (.npz)")
    p.add_argument("--compare", nargs=2, metavar=("A", "B"), help="compare two files written by --out")
    p.add_argument("--tol", type=float, default=1e-12, help="largest relative change of X accepted")
    p.add_argument("--limit", type=int, help="run only the first LIMIT calls")
    args = p.parse_args(argv)
    if args.compare:
        return compare(*args.compare, args.tol)
    if not args.out:
        p.error("give --out FILE or --compare A B")
    if args.grid == "poses":
        values = run_poses(limit=args.limit)
    else:
        labels, x = run(args.limit)
        values = {"labels": np.array(labels), "x": x}
    np.savez(args.out, **values)
    print(f"{len(values['labels'])} calls, {int(np.isfinite(values['x']).all(1).sum())} answered -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
