"""Same-results harness: X of many seeded calls, to compare two versions of the code bit for bit.

``python -m handeye_bench.bench.x_harness --out A.npz`` runs every call of :func:`calls` (seeded synthetic
data sets × L∞ / L2 / NLP methods × formulations × backends, plus the exact L∞ active set at 10³–10⁵
motions) and stores each call's X (R and t; NaN where the call failed) with its label;
``--compare A.npz B.npz`` prints the largest relative change of X between two such files (made by two
versions of the package, e.g. before and after a change of operation order) and exits 1 when it exceeds
``--tol`` (default 1e-12) or when a call succeeded in one file only.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Iterator

import numpy as np
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.formulations.errors import HandEyeError

from handeye_bench.methods import estimate, parse

#: (method, backends) of the small-N part; every backend is native (no CVXPY) so that the run is quick.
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


def calls() -> Iterator[tuple[str, int, float, int, str, str | None]]:
    """(method, motions, sigma, seed, solver, strategy) of every call, in a fixed order."""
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


def run(limit: int | None = None) -> tuple[list[str], np.ndarray]:
    """Labels and X (k, 12) = [vec R, t] of every call (NaN rows where the call refused or failed)."""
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


def compare(a_path: str, b_path: str, tol: float) -> int:
    """Print the largest relative change of X between two harness files; 1 when above ``tol``."""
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
    return int(bool((fa != fb).any()) or (len(rel) > 0 and rel.max() > tol))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m handeye_bench.bench.x_harness", description=__doc__)
    p.add_argument("--out", help="write the X of every call here (.npz)")
    p.add_argument("--compare", nargs=2, metavar=("A", "B"), help="compare two files written by --out")
    p.add_argument("--tol", type=float, default=1e-12, help="largest relative change of X accepted")
    p.add_argument("--limit", type=int, help="run only the first LIMIT calls")
    args = p.parse_args(argv)
    if args.compare:
        return compare(*args.compare, args.tol)
    if not args.out:
        p.error("give --out FILE or --compare A B")
    labels, x = run(args.limit)
    np.savez(args.out, labels=np.array(labels), x=x)
    print(f"{len(labels)} calls, {int(np.isfinite(x).all(1).sum())} answered -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
