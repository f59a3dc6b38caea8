"""``handeye-bench time``: in-process timing of one method on seeded synthetic data (see :mod:`bench.timing`).

Prints median and p10/p90 of the wall time data → X (assembly, solve, recovery; data generation excluded)
and of the solver-reported time, plus the assembly time: one JSON object with ``--json``, a short table
otherwise. Example: ``handeye-bench time --method linf-dq --solver ecos --motions 10 --repeats 200 --json``
next to ``handeye-bench time --method opencv-daniilidis --motions 10 --repeats 200 --json``.
"""

from __future__ import annotations

import argparse
import json

from handeye_bench.bench.commands.argtypes import (
    add_option_argument,
    declared_options,
    formulation_and_method_options,
    seed,
)
from handeye_bench.bench.timing import DEFAULT_SIGMA_R, DEFAULT_SIGMA_T, time_method
from handeye_bench.formulations.errors import HandEyeError
from handeye_bench.solvers.base import PROFILES, Settings

from handeye_bench.methods import get_method


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--method", required=True, metavar="M", help="method name (see 'handeye-bench calibrate')")
    p.add_argument("--solver", default=None, metavar="S", help="backend for conic methods (default clarabel)")
    p.add_argument("--strategy", default=None, metavar="S",
                   help="L-infinity methods: monolithic (one SOCP over all motions, the default) or "
                        "active-set (constraint generation)")
    p.add_argument("--motions", type=int, default=10, metavar="N", help="number of motions (default 10)")
    p.add_argument("--repeats", type=int, default=20, metavar="K", help="timed repeats (default 20)")
    p.add_argument("--warmup", type=int, default=1, metavar="W", help="untimed runs first (default 1)")
    p.add_argument("--seed", type=seed, default=0)
    p.add_argument("--sigma", type=float, default=None, metavar="S",
                   help="set both noise levels (rad and m)")
    p.add_argument("--sigma-r", type=float, default=DEFAULT_SIGMA_R, metavar="RAD",
                   help="rotation noise (default %(default)s rad)")
    p.add_argument("--sigma-t", type=float, default=DEFAULT_SIGMA_T, metavar="M",
                   help="translation noise (default %(default)s m)")
    p.add_argument("--profile", default="default", choices=tuple(PROFILES))
    add_option_argument(p)
    p.add_argument("--memory", action="store_true", help="also measure peak memory (one extra, untimed run)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    get_method(args.method)
    if args.motions < 2:
        raise HandEyeError(f"--motions must be >= 2 (got {args.motions})")
    if args.repeats < 1 or args.warmup < 0:
        raise HandEyeError("--repeats must be >= 1 and --warmup >= 0")
    sr, st = (args.sigma, args.sigma) if args.sigma is not None else (args.sigma_r, args.sigma_t)
    if sr < 0 or st < 0:
        raise HandEyeError("noise levels must be >= 0")
    extra = formulation_and_method_options(args.method, declared_options(args.method, args.option))
    rec = time_method(args.method, solver=args.solver, strategy=args.strategy, motions=args.motions,
                      repeats=args.repeats, warmup=args.warmup, seed=args.seed, sigma_r=sr, sigma_t=st,
                      settings=Settings(args.profile), memory=args.memory,
                      extra=extra)
    if args.json:
        print(json.dumps(rec, default=_jsonable))
        return 0
    ms = 1e3
    lines = [f"{rec['method']} on {rec['solver']} ({rec['strategy'] or 'n/a'}), N = {rec['motions']}, "
             f"{rec['repeats']} repeats, status {rec['status']}",
             f"  {'':<8}{'median':>10}{'p10':>10}{'p90':>10}  (ms)",
             f"  {'wall':<8}{rec['wall_median_s'] * ms:>10.3f}{rec['wall_p10_s'] * ms:>10.3f}"
             f"{rec['wall_p90_s'] * ms:>10.3f}",
             f"  {'solver':<8}{rec['solver_median_s'] * ms:>10.3f}{rec['solver_p10_s'] * ms:>10.3f}"
             f"{rec['solver_p90_s'] * ms:>10.3f}",
             f"  {'build':<8}{rec['build_median_s'] * ms:>10.3f}"]
    if "rounds" in rec:
        lines.append(f"  active set: {rec['rounds']} rounds, working set {rec['working_set_size']}, "
                     f"bounds [{rec['lower_bound']:.6g}, {rec['upper_bound']:.6g}]")
    if "peak_mem_mib" in rec:
        lines.append(f"  peak memory {rec['peak_mem_mib']:.1f} MiB (tracemalloc)")
    print("\n".join(lines))
    return 0


def _jsonable(o):
    try:
        return o.item()
    except AttributeError:
        return str(o)
