"""Residuals of all N motions straight from the motion data, without materialising every block.

A :class:`ResidualModel` is what the active-set strategy (:mod:`formulations.active_set`) needs of a
formulation: the residuals ``‖C_i x − d_i‖`` of every motion for one x (vectorised, O(N) memory of the
inputs' size), and the :class:`~formulations.blocks.Blocks` of any subset of motions, built with the *same*
prior and normalisation rows as the blocks of all motions, so that the subset problem is a relaxation of
the full one.

* Q and S (``dq``, ``screw``): each block is linear in 12 features per motion, ``f_i = [u, v, u', v']``
  (vector parts of the paired dual quaternions for Q, the Plücker lines ``l_A, l_B, m_A, m_B`` for S):
  ``C_i = Σ_k f_ik E_k`` with fixed 6×8 basis blocks ``E_k``. So ``C_i x = f_i K(x)`` with the 12×6 matrix
  ``K(x)_k = E_k x``, and all N residual vectors are one (N×12)·(12×6) product. The Gram matrix of the
  stacked rotation rows, whose null vector is the prior q̂ (:func:`formulations.dualquat.rotation_prior`),
  is ``Σ_kl S_kl E_kᵀE_l`` with the 12×12 feature Gram ``S = FᵀF``: one more product, no blocks.
* M (``kron``): ``C_i x − d_i = [vec_r(X̃ − R_Ai X̃ R_Biᵀ); X̃ t_Bi + (I − R_Ai) t − t_Ai]`` with
  ``X̃ = reshape_r(x[0:9])``, evaluated in row blocks.

Residual convention: :meth:`ResidualModel.residuals` equals :meth:`Blocks.residuals` (divided by ‖q‖ for Q
and S); :meth:`ResidualModel.raw_residuals` is the undivided ``‖C_i x − d_i‖`` whose maximum is the SOCP
objective. Nothing here imports a solver.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from . import dualquat, kron, screw
from .blocks import Blocks, quaternion_scale, unit_scale
from .geometry import CHUNK
from .motions import Motions

#: Rows per block of the residual and Gram products. Small blocks keep the temporaries in cache *and* keep
#: each BLAS call below OpenBLAS's threading threshold: on a loaded 2-core machine a threaded (65536×4)(4×6)
#: product spin-waits for the busy core (measured 1.1 s against 0.14 s for one 10⁶-motion evaluation).
RESIDUAL_CHUNK = 8192


@dataclass(eq=False)
class ResidualModel:
    """One formulation on N motions, as the active-set strategy uses it (see the module docstring).

    ``n`` = motions in the model (formulation S drops near-zero rotations: ``kept`` maps model indices to
    the input motions), ``n_vars`` = length of x, ``prior`` = q̂ of Q/S (None for M).
    """

    name: str
    n: int
    n_vars: int
    kept: np.ndarray
    raw_residuals: Callable[[np.ndarray], np.ndarray]
    blocks: Callable[[np.ndarray], Blocks]
    recover: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
    scale: Callable[[np.ndarray], float]
    prior: np.ndarray | None = None
    options: dict = field(default_factory=dict)

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """Per-motion residuals in the convention of :meth:`Blocks.residuals`."""
        x = np.asarray(x, dtype=float)[: self.n_vars]
        return self.raw_residuals(x) / self.scale(x)


# ---------------------------------------------------------------------------------------------------------
# Q and S: blocks linear in 12 features per motion

def _blocks_of(F: np.ndarray) -> np.ndarray:
    """The (n, 6, 8) blocks of features F = [u, v, u', v'] (columns 0:3, 3:6, 6:9, 9:12)."""
    return dualquat.screw_blocks(F[:, 0:3], F[:, 6:9], F[:, 3:6], F[:, 9:12])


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


def _screw_like_model(name: str, groups: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                      kept: np.ndarray, normalisation: dualquat.Normalisation, gauge: bool,
                      prior: np.ndarray | None) -> ResidualModel:
    """Q or S from the four (N, 4) arrays (u, v, u', v') whose columns 1:4 are the features (column 0 is
    ignored): kept as given, without copying them into one feature matrix."""
    u4, v4, ud4, vd4 = groups
    n = len(u4)
    q_hat = (prior_from_quaternions(u4, v4) if prior is None
             else np.asarray(prior, dtype=float) / np.linalg.norm(prior))

    def raw_residuals(x: np.ndarray) -> np.ndarray:
        K = np.einsum("gkrn,n->gkr", _E4, np.asarray(x, dtype=float)[:8])  # (4 groups, 4, 6)
        out = np.empty(n)
        for lo in range(0, n, RESIDUAL_CHUNK):
            sl = slice(lo, lo + RESIDUAL_CHUNK)
            r = u4[sl] @ K[0]
            r += v4[sl] @ K[1]
            r += ud4[sl] @ K[2]
            r += vd4[sl] @ K[3]
            out[sl] = np.einsum("ij,ij->i", r, r)
        return np.sqrt(out, out=out)

    def blocks(idx: np.ndarray) -> Blocks:
        C = dualquat.screw_blocks(u4[idx, 1:], ud4[idx, 1:], v4[idx, 1:], vd4[idx, 1:])
        return dualquat.finish(name, C, kept[idx], normalisation, gauge, q_hat)

    return ResidualModel(name, n, 8, kept, raw_residuals, blocks, dualquat.recover, quaternion_scale,
                         q_hat, {"normalisation": normalisation, "gauge": gauge})


def dq_model(motions: Motions, normalisation: dualquat.Normalisation = "equality", gauge: bool = True,
             prior: np.ndarray | None = None) -> ResidualModel:
    """Formulation Q (same options as :func:`formulations.dualquat.build`)."""
    a, ad, b, bd = motions.dual_quaternions
    return _screw_like_model(dualquat.NAME, (a, b, ad, bd), np.arange(motions.n), normalisation,
                             gauge, prior)


def screw_model(motions: Motions, theta_min: float = screw.DEFAULT_THETA_MIN,
                normalisation: dualquat.Normalisation = "equality", gauge: bool = True,
                prior: np.ndarray | None = None) -> ResidualModel:
    """Formulation S (same options and the same dropped motions as :func:`formulations.screw.build`)."""
    a, ad, b, bd = motions.dual_quaternions
    la, ma, tha = screw.plucker(a, ad)
    lb, mb, thb = screw.plucker(b, bd)
    kept = np.flatnonzero((tha >= theta_min) & (thb >= theta_min))
    if len(kept) < 2:  # same refusal as the monolithic build
        screw.build(motions.subset(kept), theta_min=theta_min)
    groups = tuple(_pad(g[kept]) for g in (la, lb, ma, mb))
    return _screw_like_model(screw.NAME, groups, kept, normalisation, gauge, prior)


def _pad(v: np.ndarray) -> np.ndarray:
    """(N, 3) → (N, 4) with a zero first column (the layout :func:`_screw_like_model` takes)."""
    out = np.zeros((len(v), 4))
    out[:, 1:] = v
    return out


# ---------------------------------------------------------------------------------------------------------
# M: residuals evaluated from the rotation matrices in row blocks

def kron_model(motions: Motions, refit_t: bool = False) -> ResidualModel:
    """Formulation M (same options as :func:`formulations.kron.build`; ``refit_t`` uses all motions)."""
    RA, tA, RB, tB = motions.RA, motions.tA, motions.RB, motions.tB

    def raw_residuals(x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        Xt, t = x[:9].reshape(3, 3), x[9:12]
        out = np.empty(motions.n)
        for lo in range(0, motions.n, CHUNK):
            sl = slice(lo, lo + CHUNK)
            ra = RA[sl]
            m = len(ra)
            rot = Xt - np.matmul((ra.reshape(-1, 3) @ Xt).reshape(m, 3, 3), np.swapaxes(RB[sl], 1, 2))
            tr = tB[sl] @ Xt.T + t - (ra.reshape(-1, 3) @ t).reshape(m, 3) - tA[sl]
            out[sl] = np.einsum("nij,nij->n", rot, rot) + np.einsum("ni,ni->n", tr, tr)
        return np.sqrt(out, out=out)

    refit = (RA, tA, tB) if refit_t else None

    def recover(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return kron.recover(np.asarray(x, dtype=float)[:12], refit=refit)

    def blocks(idx: np.ndarray) -> Blocks:
        return dataclasses.replace(kron.build(motions.subset(idx)), kept=np.asarray(idx))

    return ResidualModel(kron.NAME, motions.n, 12, np.arange(motions.n), raw_residuals, blocks, recover,
                         unit_scale, None, {"refit_t": refit_t})


# ---------------------------------------------------------------------------------------------------------
# Any formulation: the model derived from its blocks

def blocks_model(blocks: Blocks) -> ResidualModel:
    """The residual model of any formulation, derived from the blocks of all its motions: residuals are
    ``‖C_i x − d_i‖`` over the materialised blocks, and the blocks of a subset are the rows of these blocks
    (same prior and normalisation rows, so the subset problem is a relaxation of the full one). Exact for
    every formulation; the hand-written models above only save the memory of materialising N blocks."""
    C, d = blocks.C, blocks.d
    n_vars = blocks.n_vars

    def raw_residuals(x: np.ndarray) -> np.ndarray:
        r = np.einsum("nij,j->ni", C, np.asarray(x, dtype=float)[:n_vars]) - d
        return np.linalg.norm(r, axis=1)

    def subset(idx: np.ndarray) -> Blocks:
        idx = np.asarray(idx)
        return dataclasses.replace(blocks, C=C[idx], d=d[idx], kept=blocks.kept[idx])

    return ResidualModel(blocks.name, blocks.n_motions, n_vars, np.asarray(blocks.kept), raw_residuals, subset,
                         blocks.recover, blocks.scale_fn, blocks.prior)


def model(formulation: str, motions: Motions, **options) -> ResidualModel:
    """The residual model of the registered formulation ``formulation`` with that formulation's options."""
    from . import formulation as declaration

    return declaration(formulation).model(motions, **options)
