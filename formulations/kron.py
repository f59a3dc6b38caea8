"""Formulation M (orthonormal matrix + Kronecker product; the paper's OUR1, eqs. 9–12; spec §2).

Unknown ``x = [vec_r(R_X); t_X] ∈ R¹²`` with row-major vec (numpy ``R.reshape(-1)``); per motion

    C_i = [[I9 − R_Ai ⊗ R_Bi, 0], [I3 ⊗ t_Biᵀ, I3 − R_Ai]],   d_i = [0_9; t_Ai].

Rotation rows are unitless and translation rows carry the length unit, so the L∞ weighting (and OUR1's
accuracy) depends on the unit (spec §2.4): state it with any benchmark.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from .blocks import Blocks, LinearRows, unit_scale
from .declaration import Formulation
from .geometry import project_so3
from .motions import Motions
from .options import OptionSpec

NAME = "kron"

_PATTERN = np.ones((12, 12), dtype=bool)
_PATTERN[:9, 9:] = False
_PATTERN[9:, :9] = np.kron(np.eye(3), np.ones((1, 3))).astype(bool)


def build(motions: Motions, refit_t: bool = False) -> Blocks:
    """Blocks of formulation M. ``refit_t`` (not in the paper; off by default, spec §2.4): after projecting
    R̃ onto SO(3), re-solve t by least squares on ``(I − R_Ai) t = t_Ai − R_X t_Bi``."""
    RA, RB, tA, tB = motions.RA, motions.RB, motions.tA, motions.tB
    n = motions.n
    C = np.zeros((n, 12, 12))
    C[:, :9, :9] = np.eye(9) - np.einsum("nij,nkl->nikjl", RA, RB).reshape(n, 9, 9)
    C[:, 9:, :9] = np.einsum("ij,nk->nijk", np.eye(3), tB).reshape(n, 3, 9)
    C[:, 9:, 9:] = np.eye(3) - RA
    d = np.zeros((n, 12))
    d[:, 9:] = tA
    refit = (RA, tA, tB) if refit_t else None
    return Blocks(NAME, C, d, LinearRows.empty(12), LinearRows.empty(12), _PATTERN, "orthonormal",
                  np.arange(n), partial(recover, refit=refit), unit_scale)


def encode(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """x of a known X (for tests and starting points)."""
    return np.concatenate([np.asarray(R, dtype=float).reshape(-1), np.asarray(t, dtype=float)])


def recover(x: np.ndarray, refit: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
            ) -> tuple[np.ndarray, np.ndarray]:
    """R_X = SVD projection (det fixed) of the row-major reshape of x[0:9]; t_X = x[9:12] (spec §2.3)."""
    R = project_so3(x[:9].reshape(3, 3))
    if refit is None:
        return R, x[9:12].copy()
    RA, tA, tB = refit
    M = (np.eye(3) - RA).reshape(-1, 3)
    rhs = (tA - tB @ R.T).reshape(-1)
    return R, np.linalg.lstsq(M, rhs, rcond=None)[0]


def residual_model(motions: Motions, **options):
    """The hand-written residual model (:func:`formulations.fast_residuals.kron_model`)."""
    from .fast_residuals import kron_model

    return kron_model(motions, **options)


FORMULATION = Formulation(
    name=NAME, build=build, encode=encode, residual_model=residual_model,
    options=(OptionSpec("refit_t", "bool", False,
                        "after projecting R onto SO(3), re-solve t by least squares (not in the paper)"),),
    description="the paper's OUR1: orthonormal matrix + Kronecker product, x = [vec_r(R); t] (12)")
