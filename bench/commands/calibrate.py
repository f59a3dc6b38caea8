"""``handeye-bench calibrate``: estimate the hand-eye transform from one pose file (or a built-in demo)."""

from __future__ import annotations

import argparse
import json
import sys
import warnings

import numpy as np
from handeye_bench.bench.commands.argtypes import add_option_argument, declared_options, seed
from handeye_bench.bench.commands.doctor import add_fix_arguments, fixes_of
from handeye_bench.bench.synthetic import synthetic_poses
from handeye_bench.formulations.errors import DegenerateMotionError, HandEyeError
from handeye_bench.formulations.geometry import geodesic_deg
from handeye_bench.formulations.motions import DEFAULT_MIN_KAPPA
from handeye_bench.solvers.base import PROFILES

from handeye_bench.calibration import Calibration, request
from handeye_bench.calibration import run as calibrate_poses
from handeye_bench.methods import METHODS
from handeye_bench.pose_files import FORMATS, load_poses
from handeye_bench.uncertainty import DEFAULT_BOOTSTRAP, DEFAULT_BOOTSTRAP_SEED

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
    p.add_argument("--select", default=None, metavar="MODE",
                   help="Algorithm 1 motion selection, batch or support (L-infinity methods; needs --threshold)")
    p.add_argument("--threshold", type=float, default=None, metavar="E",
                   help="Algorithm 1 threshold on the per-motion residual (units of the formulation)")
    p.add_argument("--strategy", default=None, metavar="S",
                   help="conic methods: monolithic (default) or active-set (L-infinity; with --select it "
                        "solves every round)")
    p.add_argument("--start", default=None, metavar="START",
                   help="starting point of the local methods: daniilidis | identity | random (hd, zs), "
                        "l2 | identity (nlp-*)")
    p.add_argument("--seed", type=seed, default=None,
                   help="seed of the demo data (default 0) and of --start random")
    p.add_argument("--min-kappa", type=float, default=DEFAULT_MIN_KAPPA,
                   help="refuse data whose kappa_t (axis spread, 0 = all rotation axes parallel) is below "
                        "this (default %(default)s)")
    p.add_argument("--refit-t", action="store_true",
                   help="linf-kron/l2-kron/nlp-kron: re-solve t after projecting R (not in the paper)")
    add_option_argument(p)
    p.add_argument("--certify", action=argparse.BooleanOptionalAction, default=None,
                   help="hd, zs, nlp-*: certify the answer (default on): the Lagrange-multiplier test, and the "
                        "SDP relaxation of the same cost when that test is inconclusive; --no-certify turns "
                        "it off (the answer is then not trusted); sdp-* methods always certify")
    p.add_argument("--bootstrap", type=_count, default=DEFAULT_BOOTSTRAP, metavar="N",
                   help="resamples of the bootstrap over motions for the 95%% intervals of X (0 = off; "
                        "default %(default)s)")
    p.add_argument("--bootstrap-seed", type=_count, default=DEFAULT_BOOTSTRAP_SEED, metavar="S",
                   help="seed of the bootstrap's resampling (default %(default)s)")
    p.add_argument("--allow-untrusted", action="store_true",
                   help=f"exit 0 for an answer that is not trusted (default: exit {EXIT_UNTRUSTED}); the "
                        "reason is still printed")
    add_fix_arguments(p)
    p.add_argument("--ignore-doctor", action="store_true",
                   help="calibrate even when the data doctor finds a mistake (see 'handeye-bench doctor')")
    p.add_argument("--json", action="store_true", help="print one JSON object")


#: Exit code of an answer that came back but cannot be vouched for (README: exit codes).
EXIT_UNTRUSTED = 3


def _count(text: str) -> int:
    """A whole number >= 0 (argparse type of --bootstrap and --bootstrap-seed)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 0, got {text!r}")
    return value


def _request(args: argparse.Namespace):
    """The validated request of the command line (the same validation as ``handeye_bench.calibrate``)."""
    options: dict[str, object] = {"time_limit": args.time_limit, "strategy": args.strategy, "select": args.select,
                                  "threshold": args.threshold, "start": args.start}
    options = {k: v for k, v in options.items() if v is not None}
    if args.seed is not None and args.start == "random":
        options["seed"] = args.seed
    elif args.seed is not None and not args.demo:
        raise HandEyeError("seed (--seed) applies to --demo data and to start 'random' only")
    if args.refit_t:
        options["refit_t"] = True
    options.update(declared_options(args.method, args.option))
    if args.certify is not None:
        options["certify"] = args.certify
    options.update(bootstrap=args.bootstrap, bootstrap_seed=args.bootstrap_seed)
    return request(setup=args.setup, method=args.method, solver=args.solver, profile=args.profile,
                   pairs=args.pairs, min_kappa=args.min_kappa, **options)


def run(args: argparse.Namespace) -> int:
    if args.demo and args.poses is not None:
        raise HandEyeError("give a POSES file or --demo, not both")
    if not args.demo and args.poses is None:
        raise HandEyeError("no poses: give a POSES file (or @datasets/moveit/pose_samples.json) or --demo")
    req = _request(args)
    truth = None
    if args.demo:
        seed = DEMO["seed"] if args.seed is None else args.seed
        demo = synthetic_poses(DEMO["n_poses"], DEMO["sigma_r"], DEMO["sigma_t"], seed, args.setup)
        hand, eye, source, truth = demo.hand, demo.eye, "demo", demo.X_true
        fmt = "demo"
    else:
        ps = load_poses(args.poses, args.format)
        hand, eye, source, fmt = ps.hand, ps.eye, ps.path, ps.format
    hand, eye = fixes_of(args, fmt).apply(hand, eye)  # the doctor's suggested corrections, when given
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            cal = calibrate_poses(req, hand, eye, doctor=not args.ignore_doctor, quaternions=fmt == "csv")
        except DegenerateMotionError as exc:  # name the data the motions came from
            raise DegenerateMotionError(f"{source}: {exc}", kappa=exc.kappa, n_motions=exc.n_motions) from None
    notes = list(dict.fromkeys(str(w.message) for w in caught))  # each warning once
    for n in notes:
        print(f"handeye-bench: warning: {n}", file=sys.stderr)
    if not cal.ok:
        print(f"handeye-bench: error: {args.method} on {cal.solver} failed: {cal.status}"
              f"{': ' + cal.message if cal.message else ''}", file=sys.stderr)
        return 1
    out = output(cal)
    out.update(pairs=args.pairs, profile=args.profile, source=source, warnings=notes)
    if truth is not None:
        X_user = cal.X
        out["demo_truth"] = truth.tolist()
        out["demo_error"] = {"rotation_deg": float(geodesic_deg(X_user[:3, :3], truth[:3, :3])),
                             "translation_m": float(np.linalg.norm(X_user[:3, 3] - truth[:3, 3]))}
    if args.json:
        print(json.dumps(out, indent=2, default=_jsonable))
    else:
        _print_human(out)
    if not cal.trusted:
        print(f"handeye-bench: {'warning' if args.allow_untrusted else 'error'}: answer not trusted: "
              f"{cal.verdict.reason}", file=sys.stderr)
        return 0 if args.allow_untrusted else EXIT_UNTRUSTED
    return 0


def output(cal: Calibration) -> dict[str, object]:
    """The ``calibrate --json`` fields of one :class:`~handeye_bench.calibration.Calibration`."""
    out: dict[str, object] = {
        "X": cal.X.tolist(),
        "method": cal.method,
        "solver": cal.solver,
        "status": cal.status,
        "n_motions": cal.n_motions,
        "objective": cal.objective,
        "residuals": [float(r) for r in cal.residuals],
        "kappa": cal.kappa,
        "setup": cal.setup,
        "X_meaning": ("pose of the camera in the end-effector frame (cam2gripper)" if cal.setup == "eye-in-hand"
                      else "pose of the camera in the robot base frame"),
        "timings": cal.timings.as_dict(),
        "iterations": cal.iterations,
    }
    if cal.target_in_hand is not None:
        out["target_in_hand"] = cal.target_in_hand.tolist()
    est = cal.estimate
    if cal.kept is not None:
        out["kept"] = [int(i) for i in cal.kept]
    if cal.removed is not None:
        out["removed"] = [int(i) for i in cal.removed]
        out["rounds"] = [{"motions": r.n_motions, "delta": r.delta, "removed": list(r.removed)}
                         for r in est.selection_rounds]
    if cal.lower_bound is not None:
        out.update(lower_bound=cal.lower_bound, upper_bound=cal.upper_bound, rounds=est.rounds)
    if est.active_set is not None:
        out["working_set_size"] = est.active_set.working_set_size
    if est.cache_hit is not None:
        out["cache_hit"] = est.cache_hit
    if cal.certificate is not None:
        out["certificate"] = cal.certificate.as_dict()
    if cal.verdict is not None:
        out["verdict"] = cal.verdict.as_dict()
        out["trusted"] = cal.verdict.trusted
    if cal.motion_errors is not None:
        out["motion_residuals"] = cal.motion_errors.as_dict()
    if cal.uncertainty is not None:
        out["uncertainty"] = cal.uncertainty.as_dict()
    return out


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
    if "motion_residuals" in out:
        r = out["motion_residuals"]
        rot, trans = np.asarray(r["rotation_deg"]), np.asarray(r["translation_mm"])
        worst = int(np.argmax(trans)) if len(trans) else 0
        lines.append(f"motion residuals (A_i against X B_i X^-1): rotation median {np.median(rot):.3g} deg, max "
                     f"{rot.max():.3g} deg; translation median {np.median(trans):.3g} mm, max {trans.max():.3g} "
                     f"mm (motion {worst})")
    if "uncertainty" in out:
        u = out["uncertainty"]
        tiv = u["translation_interval_mm"]
        lines.append(f"uncertainty (95%, bootstrap of {u['used']}/{u['resamples']} resamples, seed {u['seed']}): "
                     f"rotation within {u['rotation_deg']:.3g} deg, translation within {u['translation_mm']:.3g} "
                     f"mm; t [mm] x {tiv[0][0]:.2f}..{tiv[0][1]:.2f}, y {tiv[1][0]:.2f}..{tiv[1][1]:.2f}, "
                     f"z {tiv[2][0]:.2f}..{tiv[2][1]:.2f}"
                     + (f" (L-inf answer: the wild bootstrap of {u['companion']}, enlarged by the distance to its "
                        f"answer, {u['offset_deg']:.3g} deg / {u['offset_mm']:.3g} mm)" if u.get("companion") else ""))
    if "certificate" in out:
        c = out["certificate"]
        verdict = "global optimum (certified)" if c["global"] else "NOT certified global"
        num = lambda v: "n/a" if v is None else f"{v:.6g}"  # noqa: E731 — NaN (a failed relaxation) is None
        how = "Lagrange-multiplier test" if c["via"] == "kkt" else f"SDP on {c['solver']}"
        lines.append(f"certificate: {verdict}: cost {num(c['cost'])}, lower bound {num(c['lower_bound'])}, "
                     f"gap {num(c['gap'])} (tolerance {c['tolerance']:.3g}; {how}"
                     f"{'' if c['relaxation_verified'] else ', relaxation failed the check'})")
    if "verdict" in out:
        v = out["verdict"]
        chk = v["check"]
        check = chk["state"] + (f" ({chk['reason']})" if chk["reason"] else "")
        lines.append(f"check: {check}; certificate: {v['certificate']}; "
                     f"{'TRUSTED' if v['trusted'] else 'NOT TRUSTED'}: {v['reason']}")
    if "demo_error" in out:
        e = out["demo_error"]
        lines.append(f"demo: error vs the true X: {e['rotation_deg']:.4f} deg, {e['translation_m'] * 1e3:.3f} mm")
    print("\n".join(lines))
