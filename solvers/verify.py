"""Independent check of a backend's answer: one set of formulas for every backend, recomputed from the data.

For the canonical problem ``min ½zᵀPz + cᵀz  s.t.  A z + s = b,  s ∈ K`` with the dual ``y ∈ K* = K``
(every cone here is self-dual; the zero cone's dual is the free cone) and the Lagrangian convention
``P z + Aᵀ y + c = 0`` (Clarabel's and SCS's), the check uses only ``z`` and ``y``, never the solver's own
slack or residuals:

- primal residual ``r_p = ‖ŝ − Π_K(ŝ)‖∞`` with ``ŝ := b − A z`` — the distance of the implied slack to K
  (per cone block; for a SOC block the Euclidean distance vector, taken in the ∞-norm over entries; for
  a PSD block the svec of the negative-eigenvalue part of the matrix, i.e. eigenvalues ≥ −tol),
  scale ``σ_p = max(‖b‖∞, ‖A z‖∞)``;
- dual residual ``r_d = ‖P z + Aᵀ y + c‖∞``, scale ``σ_d = max(‖c‖∞, ‖P z‖∞, ‖Aᵀ y‖∞)``;
- dual cone residual ``r_k = ‖y_K − Π_K(y_K)‖∞`` over the non-zero-cone rows (y on zero rows is free),
  same scale as r_d;
- duality gap ``g = |p − d|`` with ``p = ½zᵀPz + cᵀz`` and ``d = −½zᵀPz − bᵀy`` (so g = |zᵀPz + cᵀz + bᵀy|),
  scale ``σ_g = max(|p|, |d|)``.

All quantities are in the units of the data (the objective δ is a residual norm of the formulation).
A run is a **success** when every one of them is at most ``10 · (tol.abs + tol.rel · σ)`` for the
settings' check tolerance (``Settings.check_tolerance``: the profile's, or 1e-7/1e-7 for ``default``),
whatever status the solver reported. For a backend that returns **no dual**, optimality cannot be
certified: success then means primal feasibility only (``r_p`` within tolerance), and ``certified`` is
False so callers can tell the two apart.
"""

from __future__ import annotations

import numpy as np
from handeye_bench.formulations.conic import Cones, ConicProblem
from handeye_bench.formulations.psd import psd_distance, tri_size

from .base import Check, Settings, Solution
from .cache import BoundedCache, memo

#: Residuals may exceed the profile tolerance by this factor (solvers scale their own stopping rules).
SLACK = 10.0

_COLUMNS: BoundedCache = BoundedCache("check_columns")


def _columns(data: ConicProblem) -> np.ndarray:
    """The column of each stored entry of A in CSC order (read-only; cached per sparsity structure)."""
    def build() -> np.ndarray:
        col = np.repeat(np.arange(data.n), np.diff(data.A.indptr))
        col.flags.writeable = False
        return col

    return _COLUMNS.get_or_build(data.structure, build)


def matvec(data: ConicProblem, z: np.ndarray) -> np.ndarray:
    """``A z`` as one gather and one ``np.bincount`` over A's stored entries: each row's products are added
    from 0 in CSC order, as scipy's CSC mat-vec adds them (the same bits, tests/solvers/test_verify.py), without
    the operator's dispatch."""
    A = data.A
    return np.bincount(A.indices, weights=A.data * z[_columns(data)], minlength=data.m)


def rmatvec(data: ConicProblem, y: np.ndarray) -> np.ndarray:
    """``Aᵀ y`` the same way (``A.T @ y`` first builds and checks a transposed matrix, the larger cost)."""
    A = data.A
    return np.bincount(_columns(data), weights=A.data * y[A.indices], minlength=data.n)


@memo("soc_runs")
def _soc_runs(cones: Cones) -> tuple[tuple[int, int, int], ...]:
    """Runs of consecutive equal-sized SOCs as (first row within the SOC part, size k, count), cached per
    cone structure: each run is one contiguous (count, k) block, so no index arrays are needed."""
    runs: list[list[int]] = []
    row = 0
    for k in cones.soc:
        if runs and runs[-1][1] == k:
            runs[-1][2] += 1
        else:
            runs.append([row, k, 1])
        row += k
    return tuple(tuple(r) for r in runs)


def _soc_distance(blk: np.ndarray) -> np.ndarray:
    """Row-wise ``v − Π_SOC(v)`` of a (count, k) block of SOC vectors (t first)."""
    t, x = blk[:, 0], blk[:, 1:]
    nx = np.sqrt(np.einsum("ij,ij->i", x, x))
    inside = nx <= t
    if inside.all():  # the usual case for a good answer: nothing to project
        return np.zeros_like(blk)
    polar = nx <= -t  # in −K*: projection 0; neither: onto the boundary
    a = 0.5 * (t + nx)
    proj_t = np.where(inside, t, np.where(polar, 0.0, a))
    with np.errstate(invalid="ignore"):  # inf/inf from a diverged solver: the check fails on it anyway
        ratio = np.divide(a, nx, out=np.zeros_like(a), where=nx > 0)
    scale = np.where(inside, 1.0, np.where(polar, 0.0, ratio))
    out = np.empty_like(blk)
    out[:, 0] = t - proj_t
    out[:, 1:] = x * (1.0 - scale)[:, None]
    return out


def cone_distance(v: np.ndarray, cones: Cones, dual: bool = False) -> np.ndarray:
    """``v − Π(v)`` per row for K (or K* when ``dual``: the zero cone's dual is free, so those rows are 0)."""
    out = np.empty_like(v)
    k0, k1 = cones.zero, cones.zero + cones.nonneg
    out[:k0] = 0.0 if dual else v[:k0]
    out[k0:k1] = np.minimum(v[k0:k1], 0.0)
    for first, k, count in _soc_runs(cones):
        lo = k1 + first
        out[lo:lo + k * count] = _soc_distance(v[lo:lo + k * count].reshape(count, k)).reshape(-1)
    lo = cones.psd_start
    for n in cones.psd:  # self-dual: the same projection for K and K*
        out[lo:lo + tri_size(n)] = psd_distance(v[lo:lo + tri_size(n)])
        lo += tri_size(n)
    return out


def _soc_residual(blk: np.ndarray) -> float:
    """``‖v − Π_SOC(v)‖∞`` over a (count, k) block: the entries of :func:`_soc_distance` computed only for
    the rows outside the cone (inside ones are 0), so the same value, bit for bit, at a fraction of the
    work when most cones are satisfied. Blocks with an infinite or NaN entry or a polar (or zero) row, the
    rare case, take :func:`_soc_distance` itself (where ∞ − ∞ makes even inside rows NaN)."""
    t, x = blk[:, 0], blk[:, 1:]
    nx = np.sqrt(np.einsum("ij,ij->i", x, x))
    inside = nx <= t
    if inside.all():
        return 0.0
    a = 0.5 * (t + nx)
    # ∞ or NaN anywhere makes some a non-finite (t = ±∞ does too); a polar row, or a zero row, is the rare case
    if not np.isfinite(a).all() or (nx <= -t).any():  # (rare: the reference formula, quietly for ∞ − ∞)
        with np.errstate(invalid="ignore"):
            return _norm_inf(_soc_distance(blk))
    # The usual case after a solve (slacks on the boundary up to rounding): every row outside is neither
    # polar nor ∞/NaN, so its entries are a − t = |t − a| ≥ 0 and |x̄ (1 − a/‖x̄‖)|, those of _soc_distance;
    # a row inside has a ≤ t (rounding is monotone), so it cannot raise the first maximum, and its second
    # factor is masked to 0 (its ‖x̄‖ may be 0). Maxima are exact: the same float as over the rows outside.
    r0 = (a - t).max()
    scale = np.where(inside, 0.0, 1.0 - a / np.where(inside, 1.0, nx))
    r1 = np.abs(x * scale[:, None]).max(initial=0.0)
    return float(np.maximum(r0, r1))


def cone_residual(v: np.ndarray, cones: Cones, dual: bool = False) -> float:
    """``‖cone_distance(v, cones, dual)‖∞`` (the same float, NaN included) without building the vector."""
    k0, k1 = cones.zero, cones.zero + cones.nonneg
    r = 0.0
    if k0 and not dual:
        r = np.maximum(r, np.abs(v[:k0]).max())
    if k1 > k0:
        r = np.maximum(r, np.abs(np.minimum(v[k0:k1], 0.0)).max())
    for first, k, count in _soc_runs(cones):
        lo = k1 + first
        r = np.maximum(r, _soc_residual(v[lo:lo + k * count].reshape(count, k)))
    if cones.psd:  # (psd_start sums the SOC sizes: only where there are PSD blocks)
        lo = cones.psd_start
        for n in cones.psd:
            r = np.maximum(r, _norm_inf(psd_distance(v[lo:lo + tri_size(n)])))
            lo += tri_size(n)
    return float(r)


def _norm_inf(v: np.ndarray) -> float:
    return float(np.abs(v).max(initial=0.0))


def residual_check(data: ConicProblem, z: np.ndarray | None, y: np.ndarray | None, settings: Settings) -> Check:
    """Recompute residuals of (z, y) on ``data`` and judge them against ``settings.check_tolerance``."""
    tol = settings.check_tolerance
    nan = float("nan")
    if z is None or len(z) != data.n or not np.isfinite(z).all():
        return Check(nan, nan, None, None, None, None, None, nan, tol, False, False, "no finite primal z")
    z = np.asarray(z, dtype=float)
    Az = matvec(data, z)
    s_hat = data.b - Az
    r_p = cone_residual(s_hat, data.cones)
    sig_p = max(data.b_norm_inf, _norm_inf(Az))
    # LP/SOCP (no P): no P z to form (the same values: its norm would be 0, and zᵀPz = 0 moves no sum but
    # the sign of a zero that only reaches |p − d| and p + offset)
    Pz = data.P @ z if data.P is not None else None
    quad = float(z @ Pz) if Pz is not None else 0.0
    p_obj = 0.5 * quad + float(data.c @ z)

    def bound(scale: float) -> float:
        return SLACK * (tol.abs + tol.rel * scale)

    reason = "" if r_p <= bound(sig_p) else f"primal residual {r_p:.2e} > {bound(sig_p):.2e}"
    if y is None or len(y) != data.m or not np.isfinite(y).all():
        return Check(r_p, sig_p, None, None, None, None, None, p_obj + data.offset, tol, not reason, False,
                     reason)
    y = np.asarray(y, dtype=float)
    Aty = rmatvec(data, y)
    r_d = _norm_inf(Aty + data.c if Pz is None else Pz + Aty + data.c)
    sig_d = max(data.c_norm_inf, _norm_inf(Pz) if Pz is not None else 0.0, _norm_inf(Aty))
    d_obj = -0.5 * quad - float(data.b @ y)
    r_k = cone_residual(y, data.cones, dual=True)
    gap = abs(p_obj - d_obj)
    sig_g = max(abs(p_obj), abs(d_obj))
    for name, val, scale in (("dual residual", r_d, sig_d), ("dual cone residual", r_k, sig_d),
                             ("duality gap", gap, sig_g)):
        if not reason and not val <= bound(scale):
            reason = f"{name} {val:.2e} > {bound(scale):.2e}"
    return Check(r_p, sig_p, r_d, r_k, sig_d, gap, sig_g, p_obj + data.offset, tol, not reason, True, reason)


def verify(data: ConicProblem, sol: Solution, settings: Settings) -> Check:
    """The :class:`Check` of a backend's :class:`Solution`."""
    return residual_check(data, sol.z, sol.y, settings)
