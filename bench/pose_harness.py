"""The X harness of the pose path: many seeded ``calibrate`` calls, recorded, so that a change to the code
between poses and X can be shown to leave every answer as it was (bit for bit, or within a bound).

``python -m handeye_bench.bench.pose_harness --out before.npz`` records, for every (seed, setup, method,
backend, check) of the grid, X, the per-motion errors, κ_t, the objective and the verdict's ``trusted``
flag of ``handeye_bench.calibrate(..., bootstrap=0)`` on synthetic poses; ``--compare before.npz`` runs the
same grid again and prints the largest relative change of X (``max |ΔX| / max |X|`` over the calls) and of
the other values, and how many calls differ at all. The grid is ``seeds`` × 2 setups × the conic methods ×
the native SOCP/QP backends installed × check on/off (5,200 calls at the default 100 seeds with
ECOS, QOCO and Clarabel installed).
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.formulations.errors import HandEyeError

from handeye_bench import solvers
from handeye_bench.calibration import calibrate

#: The methods of the grid (every conic formulation, both costs).
METHODS = ("linf-dq", "linf-kron", "linf-screw", "l2-dq", "l2-kron")
#: The backends of the grid, where installed (L∞ on all three; the L2 QP on those that take QPs).
BACKENDS = ("clarabel", "ecos", "qoco")


def grid(seeds: int) -> list[tuple[int, str, str, str, bool]]:
    """Every (seed, setup, method, backend, check) of the harness with ``seeds`` seeds."""
    out = []
    for seed in range(seeds):
        for setup in ("eye-in-hand", "eye-to-hand"):
            for method in METHODS:
                for backend in BACKENDS:
                    if not solvers.is_available(backend):
                        continue
                    if method.startswith("l2-") and "QP" not in solvers.backend(backend).problem_classes:
                        continue
                    for check in (False, True):
                        out.append((seed, setup, method, backend, check))
    return out


def run(seeds: int) -> dict[str, np.ndarray]:
    """The recorded values of every call of :func:`grid` (NaN where a call raised or gave no answer)."""
    calls = grid(seeds)
    n = 11
    X = np.full((len(calls), 4, 4), np.nan)
    rot = np.full((len(calls), n - 1), np.nan)
    trans = np.full((len(calls), n - 1), np.nan)
    scal = np.full((len(calls), 3), np.nan)  # kappa, objective, trusted
    poses = {}
    for c, (seed, setup, method, backend, check) in enumerate(calls):
        if seed not in poses:
            m = synthetic_motions(n - 1, 0.01, 0.01, seed).motions
            poses[seed] = m.absolute_poses()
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
        X[c] = cal.X
        if cal.motion_errors is not None:
            rot[c], trans[c] = cal.motion_errors.rotation_deg, cal.motion_errors.translation_mm
        scal[c] = (cal.kappa, np.nan if cal.objective is None else cal.objective, float(cal.trusted))
    return {"X": X, "rotation_deg": rot, "translation_mm": trans, "scalars": scal}


def compare(before: dict[str, np.ndarray], after: dict[str, np.ndarray]) -> dict[str, object]:
    """Per recorded value: how many calls differ (NaN = NaN), and the largest relative change."""
    out: dict[str, object] = {"calls": int(len(before["X"]))}
    for key in ("X", "rotation_deg", "translation_mm", "scalars"):
        a, b = before[key].reshape(len(before[key]), -1), after[key].reshape(len(after[key]), -1)
        same = (a == b) | (np.isnan(a) & np.isnan(b))
        scale = np.maximum(np.nanmax(np.abs(a), axis=1, initial=0.0), 1e-300)
        with np.errstate(invalid="ignore"):
            rel = np.where(same, 0.0, np.abs(a - b) / scale[:, None])
        out[key] = {"differing_calls": int((~same.all(axis=1)).sum()), "max_rel": float(np.nanmax(rel, initial=0.0))}
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m handeye_bench.bench.pose_harness", description=__doc__)
    p.add_argument("--seeds", type=int, default=100)
    p.add_argument("--out", help="write the recorded values to this .npz")
    p.add_argument("--compare", help="compare with the values recorded in this .npz")
    a = p.parse_args(argv)
    values = run(a.seeds)
    print(f"{len(values['X'])} calls")
    if a.out:
        np.savez(a.out, **values)
    if a.compare:
        with np.load(a.compare) as f:
            print(compare(dict(f), values))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
