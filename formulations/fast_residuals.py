"""The residual model the active-set strategy uses: residuals of all N motions without materialising every block.

A :class:`ResidualModel` is what the active-set strategy (:mod:`formulations.active_set`) needs of a
formulation: the residuals ``‖C_i x − d_i‖`` of every motion for one x (vectorised, O(N) memory of the
inputs' size), and the :class:`~formulations.blocks.Blocks` of any subset of motions, built with the *same*
prior and normalisation rows as the blocks of all motions, so that the subset problem is a relaxation of
the full one.

* Q and S (``dq``, ``screw``): each block is linear in 12 features per motion, ``f_i = [u, v, u', v']``
  (vector parts of the paired dual quaternions for Q, the Plücker lines ``l_A, l_B, m_A, m_B`` for S):
  ``C_i = Σ_k f_ik E_k`` with fixed 6×8 basis blocks ``E_k``. So ``C_i x = f_i K(x)`` with the 12×6 matrix
  ``K(x)_k = E_k x``; the residuals of all N motions are written out element-wise on the feature columns
  (:func:`formulations.dualquat.screw_residuals`: 27 products per motion, in row blocks; a (N×12)(12×6) BLAS
  product is this narrow shape OpenBLAS runs slowest, and its bits could depend on the block). The Gram matrix of the
  stacked rotation rows, whose null vector is the prior q̂ (:func:`formulations.dualquat.rotation_prior`),
  is ``Σ_kl S_kl E_kᵀE_l`` with the 12×12 feature Gram ``S = FᵀF``: one more product, no blocks.
* M (``kron``): ``C_i x − d_i = [vec_r(X̃ − R_Ai X̃ R_Biᵀ); X̃ t_Bi + (I − R_Ai) t − t_Ai]`` with
  ``X̃ = reshape_r(x[0:9])``, evaluated in row blocks.

Residual convention: :meth:`ResidualModel.residuals` equals :meth:`Blocks.residuals` (divided by ‖q‖ for Q
and S); :meth:`ResidualModel.raw_residuals` is the undivided ``‖C_i x − d_i‖`` whose maximum is the SOCP
objective. The hand-written models live beside their formulations (``dualquat.dq_model``, ``screw.screw_model``,
``kron.kron_model``); this module holds what they share and the model derived from any formulation's blocks
(:func:`blocks_model`), and imports no formulation. Nothing here imports a solver.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .blocks import Blocks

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
