"""Formulation Q (dual quaternion; the paper's OUR2, eqs. 13–19; docs/mathematics.md §3).

Unknown ``x = [q; q'] ∈ R⁸`` (q first, scalar first). Per motion, with paired dual quaternions
``a + ε a'`` of A_i and ``b + ε b'`` of B_i,

    C_i = [[a⃗−b⃗, [a⃗+b⃗]×, 0, 0], [a⃗'−b⃗', [a⃗'+b⃗']×, a⃗−b⃗, [a⃗+b⃗]×]]   (6×8),   d_i = 0.

Row 2, column 1 is ``a⃗' − b⃗'``; the paper's printed eq. 15 has ``a⃗ − b⃗'`` there, a typo (docs/mathematics.md §3.1).
Normalisation [choice, docs/mathematics.md §3.4]: ``q̂ᵀ q = 1`` (option ``normalisation="equality"``, default) or the
paper's half-space ``q̂ᵀ q ≥ 1`` (``"halfspace"``), with q̂ the least-squares null vector of the stacked
rotation rows of these same blocks (the quaternion part of Daniilidis' closed form); optionally the gauge
row ``q̂ᵀ q' = 0`` (option ``gauge``), which removes the structural ray ``q' + βq`` of docs/mathematics.md §3.3.

Gauge default per method (:data:`METHOD_DEFAULTS`): ``linf-dq`` solves the paper's problem (19), which has
no gauge row (``gauge=False``); under noise the row moves the L∞ optimum, it is not a free choice of
representative. ``l2-dq`` and ``nlp-dq`` keep it (``gauge=True``): the L2 KKT system is singular without it
(docs/mathematics.md §3.3). ``build`` itself defaults to ``gauge=True`` (the blocks of a direct call are unchanged).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from .blocks import Blocks, LinearRows, quaternion_scale, zero_rhs
from .declaration import Formulation
from .fast_residuals import RESIDUAL_CHUNK, ResidualModel
from .geometry import dq_from_rt, skew
from .motions import Motions
from .options import OptionSpec

NAME = "dq"
Normalisation = Literal["equality", "halfspace"]

PATTERN = np.ones((6, 8), dtype=bool)
PATTERN[:3, 4:] = False
for _r in range(3):
    PATTERN[_r, 1 + _r] = PATTERN[3 + _r, 1 + _r] = PATTERN[3 + _r, 5 + _r] = False


def screw_blocks(u: np.ndarray, ud: np.ndarray, v: np.ndarray, vd: np.ndarray) -> np.ndarray:
    """The (N, 6, 8) block ``[[u−v, [u+v]×, 0, 0], [u'−v', [u'+v']×, u−v, [u+v]×]]`` shared by Q and S.

    Every entry is one of the 19 columns of :func:`_sources` (u−v, u+v, u'−v', u'+v', their negations, 0):
    one gather (:data:`_SCREW_TAKE`) instead of two dozen slice assignments."""
    return _sources(u, ud, v, vd).take(_SCREW_TAKE, axis=1).reshape(len(u), 6, 8)


def _sources(u: np.ndarray, ud: np.ndarray, v: np.ndarray, vd: np.ndarray) -> np.ndarray:
    m, md = u + v, ud + vd
    return np.concatenate([u - v, m, ud - vd, md, -m, -md, np.zeros((len(u), 1))], axis=1)


def _screw_take() -> np.ndarray:
    """(48,): the column of :func:`_sources` of each entry of the row-major 6×8 block, read off the block
    written out by slices on the 12 unit features (each entry's coefficients match one column's)."""
    u, ud, v, vd = np.eye(12).reshape(12, 4, 3).transpose(1, 0, 2)
    C = np.zeros((12, 6, 8))
    C[:, :3, 0] = C[:, 3:, 4] = u - v
    C[:, 3:, 0] = ud - vd
    C[:, :3, 1:4] = C[:, 3:, 5:8] = skew(u + v)
    C[:, 3:, 1:4] = skew(ud + vd)
    match = C.reshape(12, 48, 1) == _sources(u, ud, v, vd)[:, None, :]  # (feature, entry, column)
    take = match.all(axis=0).argmax(axis=1)
    take.flags.writeable = False
    return take


_SCREW_TAKE = _screw_take()


def rotation_prior(C: np.ndarray) -> np.ndarray:
    """Unit q̂ minimising Σ‖C_i[:3, :4] q‖²: the null vector of the stacked rotation rows (w ≥ 0)."""
    Cr = C[:, :3, :4].reshape(-1, 4)
    G = Cr.T @ Cr
    q = np.linalg.eigh(G)[1][:, 0]
    return q if q[0] >= 0 else -q


def normalisation_rows(q_hat: np.ndarray, normalisation: Normalisation, gauge: bool
                       ) -> tuple[LinearRows, LinearRows]:
    """(equality rows, inequality rows) for ``q̂ᵀq = 1`` (or ``≥ 1``) and optionally ``q̂ᵀq' = 0``."""
    if normalisation not in ("equality", "halfspace"):
        raise ValueError(f"unknown normalisation {normalisation!r}")
    equality = normalisation == "equality"
    k = int(equality) + int(bool(gauge))
    D, f = np.zeros((k, 8)), np.zeros(k)
    if gauge:
        D[k - 1, 4:] = q_hat
    if not equality:  # the half-space row q̂ᵀq ≥ 1
        row = np.zeros((1, 8))
        row[0, :4] = q_hat
        return LinearRows(D, f), LinearRows(row, np.ones(1))
    D[0, :4], f[0] = q_hat, 1.0
    return LinearRows(D, f), LinearRows.empty(8)


def build(motions: Motions, normalisation: Normalisation = "equality", gauge: bool = True,
          prior: np.ndarray | None = None) -> Blocks:
    """Blocks of formulation Q on the sign-paired dual quaternions of ``motions``."""
    a, ad, b, bd = motions.dual_quaternions
    C = screw_blocks(a[:, 1:], ad[:, 1:], b[:, 1:], bd[:, 1:])
    return finish(NAME, C, np.arange(motions.n), normalisation, gauge, prior)


def finish(name: str, C: np.ndarray, kept: np.ndarray, normalisation: Normalisation, gauge: bool,
           prior: np.ndarray | None) -> Blocks:
    """Common tail of Q and S: prior, normalisation rows, recovery."""
    q_hat = rotation_prior(C) if prior is None else np.asarray(prior, dtype=float) / np.linalg.norm(prior)
    eq, ineq = normalisation_rows(q_hat, normalisation, gauge)
    return Blocks(name, C, zero_rhs(*C.shape[:2]), eq, ineq, PATTERN, "unit-dual-quaternion", kept,
                  recover, quaternion_scale, q_hat)


def encode(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """x = [q; q'] of a known X (w ≥ 0)."""
    q, qd = dq_from_rt(np.asarray(R)[None], np.asarray(t)[None])
    return np.concatenate([q[0], qd[0]])


def recover(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """docs/mathematics.md §3.5: scale to |q| = 1, project q' ⟂ q, then R = R(q), t = vec(2 q' q*)."""
    x = np.asarray(x, dtype=float)
    n = math.sqrt(x[:4] @ x[:4])
    y = x[:8] / n  # q = x[:4] / n and q' = x[4:8] / n in one division
    s = float(y[:4] @ y[4:])  # the two dot products stay array calls (BLAS sums them in its own order)
    # The rest on Python floats: one 4-vector, so a dozen array calls would cost more than the arithmetic;
    # each step is the same IEEE operation as its array form (q' − (q·q') q, matrix_from_unit_quat, and
    # t = vec(2 q' q*) = 2 (w v' − w' v − v' × v)), so the bits are those of the array code.
    w, a, b, c = y[:4].tolist()
    wd, ad, bd, cd = (u - s * v for u, v in zip(y[4:].tolist(), (w, a, b, c), strict=True))
    t = [2.0 * (w * ad - wd * a - (bd * c - cd * b)), 2.0 * (w * bd - wd * b - (cd * a - ad * c)),
         2.0 * (w * cd - wd * c - (ad * b - bd * a))]
    aa, bb, cc = a * a, b * b, c * c
    ab, ac, bc, wa, wb, wc = a * b, a * c, b * c, w * a, w * b, w * c
    R = [[1.0 - 2.0 * (bb + cc), 2.0 * (ab - wc), 2.0 * (ac + wb)],
         [2.0 * (ab + wc), 1.0 - 2.0 * (aa + cc), 2.0 * (bc - wa)],
         [2.0 * (ac - wb), 2.0 * (bc + wa), 1.0 - 2.0 * (aa + bb)]]
    return np.array(R), np.array(t)


#: The build options Q and S share (S adds ``theta_min``).
OPTIONS = (
    OptionSpec("normalisation", "choice", "equality", "q̂ᵀq = 1 (equality) or q̂ᵀq ≥ 1 (halfspace)",
               choices=("equality", "halfspace")),
    OptionSpec("gauge", "bool", True, "also impose q̂ᵀq' = 0 (removes the structural ray q' + βq); on by "
               "default except for linf-dq, which solves the paper's problem (19) without it"),
    OptionSpec("prior", "vector", None, "the quaternion q̂ of the normalisation (default: derived from the "
               "rotation rows)", size=4, none_ok=True),
)


# ---------------------------------------------------------------------------------------------------------
# The residual model (formulations.fast_residuals): blocks linear in 12 features per motion (shared with S)

def _blocks_of(F: np.ndarray) -> np.ndarray:
    """The (n, 6, 8) blocks of features F = [u, v, u', v'] (columns 0:3, 3:6, 6:9, 9:12)."""
    return screw_blocks(F[:, 0:3], F[:, 6:9], F[:, 3:6], F[:, 9:12])


#: E (12, 6, 8): the block of each unit feature vector; column k of F multiplies E[k].
_E = _blocks_of(np.eye(12))


def _padded_basis(E: np.ndarray) -> np.ndarray:
    """(4, 4, 6, 8): per feature group g (u, v, u', v') the basis of a full quaternion (w, x, y, z) whose
    scalar w does not enter (zero block), so that contiguous (N, 4) quaternion arrays multiply it."""
    P = np.zeros((4, 4, 6, 8))
    P[:, 1:] = E.reshape(4, 3, 6, 8)
    return P


_E4 = _padded_basis(_E)


def prior_from_quaternions(u4: np.ndarray, v4: np.ndarray) -> np.ndarray:
    """q̂ of :func:`formulations.dualquat.rotation_prior` straight from the (N, 4) arrays whose vector parts
    are the features u, v: the Gram matrix of the stacked rotation rows ``C_i[:3, :4]`` is
    ``Σ_kl S_kl E_k[:3,:4]ᵀ E_l[:3,:4]`` with the feature Gram ``S`` (three (4×N)(N×4) products)."""
    S = np.zeros((8, 8))  # Gram of [u4, v4], accumulated in row blocks (see RESIDUAL_CHUNK)
    for lo in range(0, len(u4), RESIDUAL_CHUNK):
        uc, vc = u4[lo:lo + RESIDUAL_CHUNK], v4[lo:lo + RESIDUAL_CHUNK]
        S[:4, :4] += uc.T @ uc
        S[:4, 4:] += uc.T @ vc
        S[4:, 4:] += vc.T @ vc
    S[4:, :4] = S[:4, 4:].T
    Er = _E4[:2, :, :3, :4].reshape(8, 3, 4)
    G = np.einsum("kl,kri,lrj->ij", S, Er, Er)
    q = np.linalg.eigh(G)[1][:, 0]
    return q if q[0] >= 0 else -q


def screw_residuals(u4: np.ndarray, v4: np.ndarray, ud4: np.ndarray, vd4: np.ndarray,
                    x: np.ndarray) -> np.ndarray:
    """``‖C_i x‖`` of every motion for the blocks of :func:`screw_blocks` on the (N, 4) arrays whose columns
    1:4 are u, v, u', v' (column 0 is not read), without forming any block.

    With p = u − v, m = u + v (and p', m' of u', v'), x = [q0, q⃗, q'0, q⃗'] the block rows are
    ``p q0 + m × q⃗`` and ``p' q0 + m' × q⃗ + p q'0 + m × q⃗'``: 27 products per motion, written out on the
    columns of a row block of :data:`RESIDUAL_CHUNK` motions (temporaries stay in cache). Element-wise on
    purpose: each motion's residual is the same IEEE operations whatever the block it is in, and it is ~2×
    faster than the (chunk × 4)(4 × 6) BLAS products it replaces, whose narrow shape OpenBLAS handles poorly.
    """
    q0, q1, q2, q3, e0, e1, e2, e3 = (float(v) for v in np.asarray(x, dtype=float)[:8])
    n = len(u4)
    out = np.empty(n)
    for lo in range(0, n, RESIDUAL_CHUNK):
        sl = slice(lo, lo + RESIDUAL_CHUNK)
        u, v, ud, vd = u4[sl], v4[sl], ud4[sl], vd4[sl]
        p0, p1, p2 = u[:, 1] - v[:, 1], u[:, 2] - v[:, 2], u[:, 3] - v[:, 3]
        m0, m1, m2 = u[:, 1] + v[:, 1], u[:, 2] + v[:, 2], u[:, 3] + v[:, 3]
        P0, P1, P2 = ud[:, 1] - vd[:, 1], ud[:, 2] - vd[:, 2], ud[:, 3] - vd[:, 3]
        M0, M1, M2 = ud[:, 1] + vd[:, 1], ud[:, 2] + vd[:, 2], ud[:, 3] + vd[:, 3]
        r = p0 * q0 + (m1 * q3 - m2 * q2)
        acc = r * r
        r = p1 * q0 + (m2 * q1 - m0 * q3)
        acc += r * r
        r = p2 * q0 + (m0 * q2 - m1 * q1)
        acc += r * r
        r = P0 * q0 + (M1 * q3 - M2 * q2) + (p0 * e0 + (m1 * e3 - m2 * e2))
        acc += r * r
        r = P1 * q0 + (M2 * q1 - M0 * q3) + (p1 * e0 + (m2 * e1 - m0 * e3))
        acc += r * r
        r = P2 * q0 + (M0 * q2 - M1 * q1) + (p2 * e0 + (m0 * e2 - m1 * e1))
        acc += r * r
        np.sqrt(acc, out=out[sl])
    return out


def screw_like_model(name: str, groups: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                      kept: np.ndarray, normalisation: Normalisation, gauge: bool,
                      prior: np.ndarray | None) -> ResidualModel:
    """Q or S from the four (N, 4) arrays (u, v, u', v') whose columns 1:4 are the features (column 0 is
    ignored): kept as given, without copying them into one feature matrix."""
    u4, v4, ud4, vd4 = groups
    n = len(u4)
    q_hat = (prior_from_quaternions(u4, v4) if prior is None
             else np.asarray(prior, dtype=float) / np.linalg.norm(prior))

    def raw_residuals(x: np.ndarray) -> np.ndarray:
        return screw_residuals(u4, v4, ud4, vd4, x)

    def blocks(idx: np.ndarray) -> Blocks:
        C = screw_blocks(u4[idx, 1:], ud4[idx, 1:], v4[idx, 1:], vd4[idx, 1:])
        return finish(name, C, kept[idx], normalisation, gauge, q_hat)

    return ResidualModel(name, n, 8, kept, raw_residuals, blocks, recover, quaternion_scale,
                         q_hat, {"normalisation": normalisation, "gauge": gauge})


def dq_model(motions: Motions, normalisation: Normalisation = "equality", gauge: bool = True,
             prior: np.ndarray | None = None) -> ResidualModel:
    """Formulation Q (same options as :func:`build`)."""
    a, ad, b, bd = motions.dual_quaternions
    return screw_like_model(NAME, (a, b, ad, bd), np.arange(motions.n), normalisation,
                             gauge, prior)


#: linf-dq is the paper's problem (19): no gauge row (module docstring).
METHOD_DEFAULTS = {"linf": {"gauge": False}}

FORMULATION = Formulation(
    name=NAME, build=build, encode=encode, options=OPTIONS, residual_model=dq_model,
    description="the paper's OUR2: dual quaternion, x = [q; q'] (8)", method_defaults=METHOD_DEFAULTS)
