"""Solver reuse gives the bits of a fresh solve, or is not done (``Settings.reuse``, each backend's
:class:`~solvers.declaration.ReusePolicy`, :func:`solvers.cache.borrow`).

The check: solve problem P fresh, then solve P on a solver that solved another problem Q of the same
structure first (reuse on), and compare x, y, s and the iteration count bit for bit — over real windows
(15 consecutive poses of the shipped camodocal recording, as in the ``real`` test set) and seeded problems,
linf-kron / dq / screw, at the three profiles. QOCO's update is not bit-identical (measured below on its
public API), so QOCO never reuses; Clarabel's is, with equilibration off, and reuses only then.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.formulations import ConicProblem, HandEyeProblem, formulation, l2_qp, linf_socp, motions_from_poses
from handeye_bench.solvers import clarabel_solver, declaration
from handeye_bench.solvers.base import Settings

from handeye_bench import solvers
from handeye_bench.pose_files import load_poses
from tests.conftest import dataset

FORMS = ("kron", "dq", "screw")
PROFILES = ("default", "high", "low")
#: Window starts whose solve leaves QOCO 0.3.2 in a state that changes the next solve (linf-kron, high),
#: and a window whose solve after them differed from its fresh solve (x by 2.6e-6, 13 → 12 iterations).
QOCO_TAINTING, QOCO_VICTIM = (20, 25, 27), 6


@cache
def window(form: str, lo: int) -> ConicProblem:
    ps = load_poses(dataset("camodocal", "TransformPairsInput.yml"), "opencv-yaml")
    m = motions_from_poses(ps.hand[lo:lo + 15], ps.eye[lo:lo + 15], "eye-to-hand", "consecutive")
    return linf_socp(formulation(form).build(m)).conic


@cache
def seeded(form: str, sigma: float, seed: int) -> ConicProblem:
    return linf_socp(formulation(form).build(synthetic_motions(14, sigma, sigma, seed=seed).motions)).conic


def same_bits(a, b) -> bool:
    return (a.status == b.status and np.array_equal(a.z, b.z) and np.array_equal(a.y, b.y)
            and np.array_equal(a.s, b.s) and a.iterations == b.iterations)


def sweep(name: str, problems: list[ConicProblem], options: dict, profiles=PROFILES, seed: int = 0) -> int:
    """Every problem solved fresh, then in two random orders with reuse on; asserts the bits agree and
    returns how many solves really reused a solver."""
    reused = 0
    rng = np.random.default_rng(seed)
    for profile in profiles:
        fresh = [solvers.solve(p, name, Settings(profile, reuse=False, options=options)) for p in problems]
        clarabel_solver.CACHE.clear()
        for i in [*rng.permutation(len(problems)), *rng.permutation(len(problems))]:
            sol = solvers.solve(problems[i], name, Settings(profile, options=options))
            reused += "reused" in sol.message
            assert same_bits(sol, fresh[i]), (name, profile, i, sol.iterations, fresh[i].iterations,
                                              np.abs(sol.z - fresh[i].z).max())
    return reused


def problems_of(form: str, windows) -> list[ConicProblem]:
    return [window(form, lo) for lo in windows] + [seeded(form, s, seed) for s in (0.001, 0.1) for seed in (0, 1)]


@pytest.mark.skipif("qoco" not in solvers.available_solvers, reason="qoco is not installed")
@pytest.mark.slow
def test_qoco_update_is_not_bit_identical() -> None:
    """The measurement behind QOCO's policy, on QOCO's public API: a solver that solved window 20 and is
    updated to window 6 does not return the bits of a fresh solve of window 6 (linf-kron, ``high``). If a
    QOCO release fixes this, this test fails: re-measure and allow reuse again in solvers/qoco_solver.py."""
    import qoco
    import scipy.sparse as sp
    from handeye_bench.solvers.row_split import split_plan

    def parts(p: ConicProblem):
        k = p.cones.zero
        plan, (Ap, Ai), (Gp, Gi) = split_plan(p, k, np.int32)
        vals = p.A.data.take(plan[0])
        m, n = p.A.shape[0] - k, p.A.shape[1]
        A = sp.csc_matrix((vals[:plan[1]], Ai, Ap), shape=(k, n)) if k else None
        G = sp.csc_matrix((vals[plan[1]:], Gi, Gp), shape=(m, n))
        return n, m, k, A, G

    def setup(p: ConicProblem):
        n, m, k, A, G = parts(p)
        s = qoco.QOCO()
        s.setup(n, m, k, None, p.c.copy(), A, p.b[:k].copy() if k else None, G, p.b[k:].copy(),
                p.cones.nonneg, len(p.cones.soc), np.asarray(p.cones.soc, dtype=np.int32), verbose=False,
                abstol=1e-9, reltol=0.0)  # the ``high`` profile's options (solvers/profiles.py)
        return s

    victim = window("kron", QOCO_VICTIM)
    fresh = setup(victim).solve()
    differs = 0
    for lo in QOCO_TAINTING:
        s = setup(window("kron", lo))
        assert s.solve().status == "QOCO_SOLVED"
        _, _, k, A, G = parts(victim)
        s.update_matrix_data(None, A.data if k else None, G.data)
        s.update_vector_data(victim.c.copy(), victim.b[:k].copy() if k else None, victim.b[k:].copy())
        upd = s.solve()
        differs += not (np.array_equal(upd.x, fresh.x) and np.array_equal(upd.z, fresh.z)
                        and upd.iters == fresh.iters)
    assert differs >= 2, differs


@pytest.mark.skipif("qoco" not in solvers.available_solvers, reason="qoco is not installed")
@pytest.mark.slow
def test_qoco_never_reuses_so_order_does_not_matter() -> None:
    """QOCO builds its solver on every solve: window 6 after each tainting window gives the bits of a fresh
    solve (the sequence that differed when QOCO reused), and no solve reports a reused solver."""
    from handeye_bench.solvers import qoco_solver

    assert not qoco_solver.REUSE.classes and "not bit-identical" in qoco_solver.REUSE.why
    hi = Settings("high")
    fresh = solvers.solve(window("kron", QOCO_VICTIM), "qoco", Settings("high", reuse=False))
    for lo in QOCO_TAINTING:
        assert solvers.solve(window("kron", lo), "qoco", hi).status == "optimal"
        sol = solvers.solve(window("kron", QOCO_VICTIM), "qoco", hi)
        assert "reused" not in sol.message
        assert same_bits(sol, fresh), lo
    assert sweep("qoco", problems_of("dq", (0, 20, 27)), {}, profiles=("high",)) == 0


@pytest.mark.parametrize("form", FORMS)
@pytest.mark.slow
def test_clarabel_reuse_without_equilibration_is_bit_identical(form: str) -> None:
    """Clarabel with ``equilibrate_enable = False`` updates its solver (and does reuse it), and every
    updated solve gives the bits of a fresh one, in any order, at every profile — including window 6
    after the windows that taint QOCO."""
    probs = problems_of(form, (*QOCO_TAINTING, QOCO_VICTIM, 0, 13))
    reused = sweep("clarabel", probs, {"equilibrate_enable": False})
    # a solve that ends other than optimal drops its solver (the screw windows have a few inaccurate ones)
    assert reused >= len(PROFILES) * len(probs)


@pytest.mark.slow
@pytest.mark.parametrize("form", FORMS)
def test_clarabel_reuse_sweep_over_every_camodocal_window(form: str) -> None:
    """The bigger sweep: all 28 camodocal windows and 8 seeded problems per formulation and profile."""
    probs = [window(form, lo) for lo in range(28)] + [seeded(form, s, seed) for s in (0.0, 0.001, 0.01, 0.1)
                                                      for seed in (0, 1)]
    assert sweep("clarabel", probs, {"equilibrate_enable": False}, seed=1) > 0


# ------------------------------------------------------------------------- Clarabel's reuse, small problems


@cache
def small_socp(form: str, seed: int) -> HandEyeProblem:
    """10 motions, σ_r = 0.01 rad, σ_t = 0.001 m (the backend battery's instances)."""
    return linf_socp(formulation(form).build(synthetic_motions(10, 0.01, 0.001, seed=seed).motions))


@cache
def small_qp(form: str, seed: int) -> HandEyeProblem:
    return l2_qp(formulation(form).build(synthetic_motions(10, 0.01, 0.001, seed=seed).motions))


def test_clarabel_reuse_keys_on_options_and_drops_failures() -> None:
    """A kept solver serves only the same options; a failed solve is not kept (QOCO, which used to be the
    reusing backend here, never reuses: above)."""
    data = small_socp("dq", 0)
    off = {"equilibrate_enable": False}
    clarabel_solver.CACHE.clear()
    solvers.solve(data.conic, "clarabel", Settings("high", options=off))
    assert "reused" not in solvers.solve(data.conic, "clarabel", Settings("low", options=off)).message
    assert "reused" in solvers.solve(data.conic, "clarabel", Settings("high", options=off)).message
    capped = solvers.solve(data.conic, "clarabel", Settings("high", max_iter=1, options=off))
    assert capped.status == "max_iter"
    again = solvers.solve(data.conic, "clarabel", Settings("high", max_iter=1, options=off))
    assert "reused" not in again.message  # a failed solve is not kept


def test_clarabel_reuses_only_without_equilibration() -> None:
    """Clarabel's update keeps the first data's equilibration: no reuse by default; with equilibration off
    the updated solver is reused and gives the bits of a fresh one, in any order."""
    items = [small_socp(form, seed) for form in ("dq", "kron") for seed in (0, 1, 2)]
    items += [small_qp("dq", s) for s in (0, 1, 2)]
    clarabel_solver.CACHE.clear()
    for d in items[:3]:
        assert "reused" not in solvers.solve(d.conic, "clarabel", Settings()).message
    assert len(clarabel_solver.CACHE) == 0
    off = Settings(options={"equilibrate_enable": False})
    fresh = [solvers.solve(d.conic, "clarabel", Settings(options=off.options, reuse=False)) for d in items]
    reused = 0
    for i in [*np.random.default_rng(3).permutation(len(items)), *range(len(items))]:
        sol = solvers.solve(items[i].conic, "clarabel", off)
        reused += "reused" in sol.message
        assert np.array_equal(sol.z, fresh[i].z), i
        assert np.array_equal(sol.y, fresh[i].y), i
        assert sol.iterations == fresh[i].iterations, i
    assert reused >= 2 * len(items) - 3  # one fresh solver per structure (dq, kron, QP)


def test_large_problems_are_not_kept(monkeypatch) -> None:
    data = small_socp("dq", 1)
    monkeypatch.setattr(declaration, "MAX_NNZ", data.conic.A.nnz - 1)
    clarabel_solver.CACHE.clear()
    off = Settings(options={"equilibrate_enable": False})
    for _ in range(2):
        assert "reused" not in solvers.solve(data.conic, "clarabel", off).message
    assert len(clarabel_solver.CACHE) == 0
