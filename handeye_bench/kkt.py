"""A lower bound on a QCQP's global minimum from the Lagrange multipliers of one local answer (no SDP).

For ``min wᵀMw  s.t.  wᵀE_k w = b_k`` (:class:`formulations.qcqp.QCQP`) and *any* multipliers λ, the
certificate matrix ``S(λ) = M − Σ_k λ_k E_k`` gives, for every feasible w (and every feasible Z of the
Shor relaxation), ``wᵀMw = wᵀS(λ)w + λᵀb ≥ λᵀb + λ_min(S) · |w|²`` (weak duality). At a local minimiser ŵ
the KKT conditions ``M ŵ = Σ_k λ_k E_k ŵ`` fix λ (least squares; the minimum-norm solution where
redundant constraints leave it free), and when ``S(λ) ⪰ 0`` the bound λᵀb equals the cost ŵᵀMŵ: ŵ is a
global minimiser. This is the verification of certifiably correct estimators (SE-Sync, Rosen et al. 2019;
Carlone & Dellaert 2015): one eigenvalue problem of size n instead of an SDP solve.

Variables no constraint touches (the translation of HD's, ZS's and the kron costs) are eliminated first
by their Schur complement, ``M̃ = M_cc − M_cu M_uu⁺ M_uc`` (the minimum over them of the cost, for
given constrained variables c; exact because M ⪰ 0). When the constraints fix ``|w_c|²`` — some
combination ``Σ_k α_k E_k`` restricted to c is the identity, so ``|w_c|² = αᵀb`` on the manifold and
``tr Z_cc = αᵀb`` in the relaxation (:func:`fixed_trace`; h² = 1 and ``RᵀR = I`` give 1 + 3 = 4) —
the bound ``λᵀb + min(λ_min(S̃), 0) · αᵀb`` holds for **every** feasible point, however large its t
(rigorous, docs/mathematics.md §11.4). For the dual-quaternion costs every variable is constrained and
nothing fixes ``|w|² = 1 + |q'|² = 1 + |t|²/4``: where λ_min(S) ≥ 0 the bound is λᵀb and rigorous; where
λ_min(S) < 0 the point's own ``|ŵ|²`` is used, so the bound holds over the points with
``|t| ≤ T = 2·sqrt(|ŵ|² − 1)`` = |t̂| only (:attr:`KKTBound.t_max`; the answer satisfies it).

The bound is valid for whatever λ comes out; the least-squares choice only decides whether it is tight.
When it is not (``λ_min(S̃)`` clearly negative: a non-global point, or a λ that redundant constraints
left badly chosen) the caller solves the SDP (``certify``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from handeye_bench.formulations.qcqp import QCQP


@dataclass(frozen=True)
class KKTBound:
    """``value`` = λᵀb + min(λ_min, 0)·W (a lower bound on the QCQP's global minimum, cost units; W =
    :func:`fixed_trace` where the constraints fix |w_c|², else the point's |ŵ|²), ``lambda_min`` = λ_min(S̃),
    ``stationarity`` = ‖M̃ŵ_c − Σλ_k E_k ŵ_c‖∞ (how far ŵ is from a KKT point; a diagnostic),
    ``multipliers`` = λ, ``rigorous`` = whether the bound holds for every feasible point (λ_min ≥ 0 or |w_c|²
    fixed by the constraints); when not, it holds for the points with ``|w|² ≤ W`` only, i.e. (for the
    dual-quaternion costs, |w|² = 1 + |t|²/4) with ``|t| ≤ t_max = 2·sqrt(W − 1)`` (length unit of the data;
    inf when rigorous); ``base`` = λᵀb (the bound before the λ_min correction, cost units)."""

    value: float
    lambda_min: float
    stationarity: float
    multipliers: np.ndarray
    rigorous: bool = True
    t_max: float = float("inf")
    base: float = float("nan")


def constrained(E: np.ndarray) -> np.ndarray:
    """Mask of the variables some constraint touches (the rest, c's complement, is eliminated)."""
    return np.any(E != 0.0, axis=(0, 1))


def fixed_trace(E: np.ndarray, b: np.ndarray, c: np.ndarray) -> float | None:
    """``αᵀb`` when ``Σ_k α_k E_k[c, c] = I`` has a solution α (then ``|w_c|² = αᵀb`` for every feasible w
    and ``tr Z_cc = αᵀb`` for every feasible Z of the relaxation), None when the constraints do not fix it.
    The residual test is relative to 1e-10 (the E_k have entries ±1 and ±½). E, b and c are a cost's
    constraint structure (the same for every data set of a method), so the answer is cached by their bytes:
    the least-squares solve is ~0.1–0.2 ms of a ~1.4 ms certificate at N = 10."""
    E, b, c = np.asarray(E, dtype=float), np.asarray(b, dtype=float), np.asarray(c, dtype=bool)
    return _fixed_trace(E.tobytes(), E.shape, b.tobytes(), c.tobytes())


@lru_cache(maxsize=64)
def _fixed_trace(E_bytes: bytes, shape: tuple[int, ...], b_bytes: bytes, c_bytes: bytes) -> float | None:
    E = np.frombuffer(E_bytes).reshape(shape)
    b = np.frombuffer(b_bytes)
    c = np.frombuffer(c_bytes, dtype=bool)
    Ec = E[:, c][:, :, c]
    A = Ec.reshape(len(b), -1).T
    target = np.eye(int(c.sum())).reshape(-1)
    alpha = np.linalg.lstsq(A, target, rcond=None)[0]
    if np.abs(A @ alpha - target).max(initial=0.0) > 1e-10:
        return None
    return float(alpha @ b)


def schur(S: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``S_cc − S_cu S_uu⁺ S_uc`` (S itself when every variable is constrained). For S = M − Σλ_k E_k the
    u blocks are M's (no E_k touches u), and M ⪰ 0 puts M_uc in the range of M_uu, so for every w
    ``wᵀSw ≥ w_cᵀ S̃ w_c`` and for every Z ⪰ 0 ``tr(SZ) ≥ tr(S̃ Z_cc)``."""
    if c.all():
        return S
    u = ~c
    out = S[np.ix_(c, c)] - S[np.ix_(c, u)] @ np.linalg.pinv(S[np.ix_(u, u)]) @ S[np.ix_(u, c)]
    return 0.5 * (out + out.T)


def kkt_bound(problem: QCQP, w: np.ndarray) -> KKTBound:
    """The multiplier bound of the point ``w`` (module docstring; ``w`` = ``problem.lift(R, t)``)."""
    M, E, b = problem.M, problem.E, problem.b
    c = constrained(E)
    Mt = schur(M, c)
    Ec = E[:, c][:, :, c]
    wc = np.asarray(w, dtype=float)[c]
    G = np.einsum("kij,j->ik", Ec, wc)  # column k: E_k ŵ_c
    rhs = Mt @ wc
    lam = np.linalg.lstsq(G, rhs, rcond=None)[0]
    S = Mt - np.einsum("k,kij->ij", lam, Ec)
    S = 0.5 * (S + S.T)
    lam_min = float(np.linalg.eigvalsh(S)[0])
    fixed = fixed_trace(E, b, c)
    W = float(wc @ wc) if fixed is None else fixed
    base = float(lam @ b)
    value = base + min(lam_min, 0.0) * W
    rigorous = fixed is not None or lam_min >= 0.0
    t_max = float("inf") if rigorous else 2.0 * float(np.sqrt(max(W - 1.0, 0.0)))
    return KKTBound(value, lam_min, float(np.abs(rhs - G @ lam).max(initial=0.0)), lam, rigorous, t_max, base)
