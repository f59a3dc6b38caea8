"""Benchmarks: the cost of the default certificate of the local L2 methods at N = 10, side by side.

Group ``certificate N=10``: for each of hd, zs and nlp-*, ``local[m]`` is the local solve alone
(:func:`bench.methods.estimate`, no certificate), ``local+certificate[m]`` the local solve and the default
certificate (the Lagrange-multiplier test, the SDP only when that is inconclusive), ``local+sdp[m]`` the
local solve and the SDP certificate that ``--certify`` used to run. No speed is asserted.
"""

from __future__ import annotations

from functools import cache

import pytest
from handeye_bench.bench.synthetic import synthetic_motions

from handeye_bench.certify import certifiable, certify
from handeye_bench.methods import estimate, parse

N, SIGMA = 10, 0.01
LOCAL = [m for m in certifiable() if not m.startswith("sdp-")]


@cache
def motions():
    return synthetic_motions(N, SIGMA, SIGMA, 0).motions


@pytest.mark.parametrize("method", LOCAL)
@pytest.mark.parametrize("kind", ["local", "local+certificate", "local+sdp"])
def test_certificate_cost(benchmark, method, kind):
    benchmark.group = f"certificate N={N}"
    benchmark.name = f"{kind}[{method}]"
    opts = parse(method)
    m = motions()
    estimate(m, method, opts)  # the CasADi build is cached per structure: time the solve, not the build

    def run():
        est = estimate(m, method, opts)
        if kind == "local":
            return est, None
        return est, certify(est, m, method, opts.formulation, opts.params.get("lam"), settings=opts.settings,
                            fast=kind == "local+certificate")

    est, cert = benchmark(run)
    assert est.ok
    if cert is not None:
        benchmark.extra_info.update(via=cert.via, is_global=cert.is_global)


def test_certificate_cost_table_has_a_row_per_local_method_from_real_calls():
    """``bench.certificate_cost`` (the README's cost table): one row per local method, from real solves and
    certificates (no speed asserted); ZS from its default start needs no SDP on these data."""
    from handeye_bench.bench.certificate_cost import measure

    rows = measure(seeds=1, rounds=1)
    assert [r["method"] for r in rows] == LOCAL
    assert all(r["datasets"] == 3 and r["local_ms"] > 0 and 0 <= r["sdp_needed"] <= 3 for r in rows)
