"""``handeye-bench calibrate``: estimate the hand-eye transform from one pose file (or a built-in demo)."""

from __future__ import annotations

import argparse
import json
import sys
import warnings

import numpy as np
from handeye_bench.bench.commands.argtypes import seed
from handeye_bench.bench.datasets import FORMATS, load_poses
from handeye_bench.bench.methods import METHODS, MethodOptions, estimate
from handeye_bench.bench.synthetic import synthetic_poses
from handeye_bench.formulations import ENCODERS, FORMULATIONS
from handeye_bench.formulations.errors import DegenerateMotionError, HandEyeError
from handeye_bench.formulations.geometry import geodesic_deg, invert_transform, make_transform
from handeye_bench.formulations.motions import DEFAULT_MIN_KAPPA, motions_from_poses
from handeye_bench.formulations.result import Estimate
from handeye_bench.solvers.base import PROFILES, Settings
from scipy.spatial.transform import Rotation

NAME = "calibrate"
HELP = "estimate X from one pose file (hand = gripper2base, eye = target2cam)"

#: The built-in demo: 11 poses, 0.002 rad rotation noise and 1 mm translation noise on every pose.
DEMO = {"n_poses": 11, "sigma_r": 0.002, "sigma_t": 0.001, "seed": 0}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("poses", nargs="?", help="pose file (opencv-yaml, moveit-json or csv)")
    p.add_argument("--demo", action="store_true",
                   help=f"use built-in synthetic poses instead of a file ({DEMO['n_poses']} poses, "
                        f"{DEMO['sigma_r']} rad / {DEMO['sigma_t']} m noise, seed {DEMO['seed']})")
    p.add_argument("--format", default="auto", choices=("auto",) + FORMATS)
    p.add_argument("--setup", default="eye-in-hand", choices=("eye-in-hand", "eye-to-hand"))
    p.add_argument("--method", default="linf-dq", metavar="M", help=f"one of: {', '.join(METHODS)}")
    p.add_argument("--solver", default=None, metavar="S",
                   help="backend for conic methods (default clarabel); see 'handeye-bench solvers'")
    p.add_argument("--profile", default="default", choices=tuple(PROFILES))
    p.add_argument("--time-limit", type=float, default=None, metavar="SECONDS")
    p.add_argument("--pairs", default="consecutive", choices=("consecutive", "all"),
                   help="motions from consecutive poses (default) or from every pair of poses")
    p.add_argument("--select", choices=("batch", "support"), default=None,
                   help="Algorithm 1 motion selection (L-infinity methods; needs --threshold)")
    p.add_argument("--threshold", type=float, default=None, metavar="E",
                   help="Algorithm 1 threshold on the per-motion residual (units of the formulation)")
    p.add_argument("--strategy", choices=("monolithic", "active-set"), default="monolithic")
    p.add_argument("--start", choices=("daniilidis", "identity", "random"), default=None,
                   help="starting point of the nonlinear methods (hd, zs)")
    p.add_argument("--seed", type=seed, default=0, help="seed of the demo data and of --start random")
    p.add_argument("--min-kappa", type=float, default=DEFAULT_MIN_KAPPA,
                   help="refuse data whose kappa_t (axis spread, 0 = all rotation axes parallel) is below "
                        "this (default %(default)s)")
    p.add_argument("--refit-t", action="store_true",
                   help="linf-kron/l2-kron: re-solve t after projecting R (not in the paper)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _options(args: argparse.Namespace) -> MethodOptions:
    extra: dict[str, object] = {"strategy": args.strategy, "seed": args.seed}
    if args.select:
        if args.threshold is None:
            raise HandEyeError("--select needs --threshold E")
        extra.update(select=args.select, threshold=args.threshold)
    elif args.threshold is not None:
        raise HandEyeError("--threshold only applies with --select batch|support")
    if args.start:
        extra["start"] = args.start
    method = METHODS.get(args.method)
    if method is None:
        raise HandEyeError(f"unknown method {args.method!r}: known methods are {', '.join(METHODS)}")
    formulation: dict[str, object] = {}
    if args.refit_t:
        if method.formulation != "kron":
            raise HandEyeError("--refit-t applies to the kron methods only")
        formulation["refit_t"] = True
    if args.solver and method.family not in ("linf", "l2") and args.solver != method.default_solver:
        raise HandEyeError(f"method {args.method!r} runs on {method.default_solver!r}; --solver does not apply")
    return MethodOptions(solver=args.solver, settings=Settings(args.profile, args.time_limit),
                         formulation=formulation, extra=extra)


def _mean_transform(T: np.ndarray) -> np.ndarray:
    """Chordal L2 mean of rotations (scipy) and arithmetic mean of translations."""
    return make_transform(Rotation.from_matrix(T[:, :3, :3]).mean().as_matrix(), T[:, :3, 3].mean(axis=0))


def _residuals(est: Estimate, motions) -> list[float]:
    """The method's own per-motion residuals; for methods without any, those of formulation Q at X."""
    if est.residuals is not None:
        return [float(r) for r in est.residuals]
    blocks = FORMULATIONS["dq"](motions)
    return [float(r) for r in blocks.residuals(ENCODERS["dq"](est.R, est.t))]


def run(args: argparse.Namespace) -> int:
    if args.demo and args.poses is not None:
        raise HandEyeError("give a POSES file or --demo, not both")
    if not args.demo and args.poses is None:
        raise HandEyeError("no poses: give a POSES file (or @datasets/moveit/pose_samples.json) or --demo")
    opts = _options(args)
    truth = None
    if args.demo:
        demo = synthetic_poses(DEMO["n_poses"], DEMO["sigma_r"], DEMO["sigma_t"], args.seed, args.setup)
        hand, eye, source, truth = demo.hand, demo.eye, "demo", demo.X_true
    else:
        ps = load_poses(args.poses, args.format)
        hand, eye, source = ps.hand, ps.eye, ps.path
    motions = motions_from_poses(hand, eye, args.setup, args.pairs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            est = estimate(motions, args.method, opts, min_kappa=args.min_kappa)
        except DegenerateMotionError as exc:  # name the data the motions came from
            raise DegenerateMotionError(f"{source}: {exc}", kappa=exc.kappa, n_motions=exc.n_motions) from None
        residuals = _residuals(est, motions) if est.ok else []
    notes = list(dict.fromkeys(str(w.message) for w in caught))  # each warning once
    for n in notes:
        print(f"handeye-bench: warning: {n}", file=sys.stderr)
    if not est.ok:
        msg = est.info.get("message", "") if est.info else ""
        print(f"handeye-bench: error: {args.method} on {est.solver} failed: {est.status}"
              f"{': ' + str(msg) if msg else ''}", file=sys.stderr)
        return 1
    X_user = invert_transform(est.X)  # X = C_T_E; users get cam2gripper, or base_T_cam for eye-to-hand
    out: dict[str, object] = {
        "X": X_user.tolist(),
        "method": est.method,
        "solver": est.solver,
        "status": est.status,
        "n_motions": motions.n,
        "objective": None if not np.isfinite(est.objective) else float(est.objective),
        "residuals": residuals,
        "kappa": motions.kappa,
        "setup": args.setup,
        "pairs": args.pairs,
        "profile": args.profile,
        "source": source,
        "X_meaning": ("pose of the camera in the end-effector frame (cam2gripper)" if args.setup == "eye-in-hand"
                      else "pose of the camera in the robot base frame"),
        "timings": {"build_s": est.build_s, "solve_s": est.solve_s, "total_s": est.total_s},
        "iterations": est.iterations,
        "warnings": notes,
    }
    if args.setup == "eye-to-hand":
        # ee_T_target = (base_T_ee)⁻¹ base_T_cam cam_T_target, one per sample, averaged.
        out["target_in_hand"] = _mean_transform(invert_transform(hand) @ X_user @ eye).tolist()
    for key in ("kept", "removed", "rounds", "lower_bound", "upper_bound", "working_set_size", "cache_hit"):
        if est.info and key in est.info:
            out[key] = est.info[key]
    if truth is not None:
        out["demo_truth"] = truth.tolist()
        out["demo_error"] = {"rotation_deg": float(geodesic_deg(X_user[:3, :3], truth[:3, :3])),
                             "translation_m": float(np.linalg.norm(X_user[:3, 3] - truth[:3, 3]))}
    if args.json:
        print(json.dumps(out, indent=2, default=_jsonable))
    else:
        _print_human(out)
    return 0


def _jsonable(o: object) -> object:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    return str(o)


def _print_human(out: dict) -> None:
    X = np.asarray(out["X"])
    t = out["timings"]
    lines = [
        f"method {out['method']} on {out['solver']}, profile {out['profile']}: {out['status']}, "
        f"{out['n_motions']} motions from {out['source']} ({out['setup']}, {out['pairs']} pairs)",
        f"X = {out['X_meaning']} [m]:",
        *("  " + " ".join(f"{v: .6f}" for v in row) for row in X),
        ("" if out["objective"] is None else f"objective {out['objective']:.6g}, ")
        + f"max residual {max(out['residuals']):.3g}, kappa_t {out['kappa']:.3f}",
        f"time: build {t['build_s'] * 1e3:.2f} ms, solve {t['solve_s'] * 1e3:.2f} ms, "
        f"total {t['total_s'] * 1e3:.2f} ms",
    ]
    if "target_in_hand" in out:
        lines.append("target in end-effector frame [m]: t = " + " ".join(
            f"{v: .5f}" for v in np.asarray(out["target_in_hand"])[:3, 3]))
    if "removed" in out:
        lines.append(f"Algorithm 1 kept {len(out['kept'])} motions, removed {out['removed']}")
    if "demo_error" in out:
        e = out["demo_error"]
        lines.append(f"demo: error vs the true X: {e['rotation_deg']:.4f} deg, {e['translation_m'] * 1e3:.3f} mm")
    print("\n".join(lines))
