"""What the default certificate adds to a local solve, measured side by side (``python -m
handeye_bench.bench.certificate_cost``).

For each local method (hd, zs, nlp-*) and each data set (``seeds`` seeds × σ ∈ {0, 0.01, 0.05} at N = 10
motions; the translation noise equals σ in metres): the local solve alone (:func:`handeye_bench.methods.estimate`)
and the local solve followed by the default certificate (:func:`handeye_bench.certify.certify` with
``fast=True``: the Lagrange-multiplier test, the SDP only when that test is inconclusive), each ``rounds``
times in a random order per round, the calling thread's CPU time. Per method: the median local solve, the
median of the paired per-data-set differences, their ratio, and on how many data sets the SDP was still
needed; with ``--sdp`` also the SDP certificate alone (``fast=False``, what ``--certify`` ran before).
The load average is printed beside the table: the machine is shared, so absolute times are indicative.
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

import numpy as np
from handeye_bench.bench.synthetic import synthetic_motions

from handeye_bench.certify import certifiable, certify
from handeye_bench.methods import estimate, parse

SIGMAS = (0.0, 0.01, 0.05)


def _cpu(f) -> float:
    t0 = time.thread_time()
    f()
    return time.thread_time() - t0


def _one(m, method: str, opts, rounds: int, sdp: bool, rng: np.random.Generator) -> tuple[dict[str, float], str]:
    """Median CPU time (s) of each kind of call on the motions ``m``, and the default certificate's ``via``."""
    lam = opts.params.get("lam")
    estimate(m, method, opts)  # the CasADi build is cached per structure: time the solve, not the build

    def certified(fast: bool = True):
        return certify(estimate(m, method, opts), m, method, opts.formulation, lam, settings=opts.settings,
                       fast=fast)

    calls = {"local": lambda: estimate(m, method, opts), "cert": certified}
    if sdp:
        calls["sdp"] = lambda: certified(False)
    times: dict[str, list[float]] = {k: [] for k in calls}
    for _ in range(rounds):
        for k in rng.permutation(list(calls)):
            times[str(k)].append(_cpu(calls[str(k)]))
    return {k: float(np.median(v)) for k, v in times.items()}, certified().via


def measure(seeds: int = 10, rounds: int = 3, sdp: bool = False, seed: int = 0) -> list[dict[str, object]]:
    """One row per local method: ``local_ms`` (median local solve), ``added_ms`` (median paired difference
    local + certificate − local), ``added`` (added_ms / local_ms), ``sdp_needed`` (data sets whose default
    certificate fell back to the SDP), ``datasets``, and with ``sdp`` ``sdp_added_ms``."""
    rng = np.random.default_rng(seed)
    rows = []
    for method in (m for m in certifiable() if not m.startswith("sdp-")):
        opts = parse(method)
        local, added, sdp_added, needed = [], [], [], 0
        for sigma in SIGMAS:
            for s in range(seeds):
                t, via = _one(synthetic_motions(10, sigma, sigma, s).motions, method, opts, rounds, sdp, rng)
                local.append(t["local"])
                added.append(t["cert"] - t["local"])
                if sdp:
                    sdp_added.append(t["sdp"] - t["local"])
                needed += via != "kkt"
        row: dict[str, object] = {"method": method, "datasets": len(local), "local_ms": 1e3 * float(np.median(local)),
                                  "added_ms": 1e3 * float(np.median(added)), "sdp_needed": needed}
        row["added"] = row["added_ms"] / row["local_ms"]
        if sdp:
            row["sdp_added_ms"] = 1e3 * float(np.median(sdp_added))
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m handeye_bench.bench.certificate_cost", description=__doc__)
    p.add_argument("--seeds", type=int, default=10, help="data sets per noise level")
    p.add_argument("--rounds", type=int, default=3, help="timed calls of each kind per data set")
    p.add_argument("--sdp", action="store_true", help="also time the SDP certificate alone (slow)")
    a = p.parse_args(argv)
    load = os.getloadavg()[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rows = measure(a.seeds, a.rounds, a.sdp)
    print(f"load average {load:.2f} before, {os.getloadavg()[0]:.2f} after (1 min); thread CPU time, N = 10")
    print("| method | data sets | local solve | + default certificate | SDP still needed |"
          + (" + SDP certificate |" if a.sdp else "") + "\n|---|---|---|---|---|" + ("---|" if a.sdp else ""))
    for r in rows:
        print(f"| `{r['method']}` | {r['datasets']} | {r['local_ms']:.1f} ms | +{r['added_ms']:.2f} ms "
              f"({100 * r['added']:.1f} %) | {r['sdp_needed']} / {r['datasets']} |"
              + (f" +{r['sdp_added_ms']:.0f} ms |" if a.sdp else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
