"""Formulation M (orthonormal matrix + Kronecker product; the paper's OUR1, eqs. 9–12; docs/mathematics.md §2).

Unknown ``x = [vec_r(R_X); t_X] ∈ R¹²`` with row-major vec (numpy ``R.reshape(-1)``); per motion

    C_i = [[I9 − R_Ai ⊗ R_Bi, 0], [I3 ⊗ t_Biᵀ, I3 − R_Ai]],   d_i = [0_9; t_Ai].

Rotation rows are unitless and translation rows carry the length unit, so the L∞ weighting (and OUR1's
accuracy) depends on the unit (docs/mathematics.md §2.4): state it with any benchmark.
"""

from __future__ import annotations

import dataclasses
from functools import partial

import numpy as np

from .blocks import Blocks, LinearRows, unit_scale
from .declaration import Formulation
from .fast_residuals import ResidualModel
from .geometry import CHUNK, project_so3
from .motions import Motions
from .options import OptionSpec

NAME = "kron"

_PATTERN = np.ones((12, 12), dtype=bool)
_PATTERN[:9, 9:] = False
_PATTERN[9:, :9] = np.kron(np.eye(3), np.ones((1, 3))).astype(bool)


def build(motions: Motions, refit_t: bool = False) -> Blocks:
    """Blocks of formulation M. ``refit_t`` (not in the paper; off by default, docs/mathematics.md §2.4): after
    projecting R̃ onto SO(3), re-solve t by least squares on ``(I − R_Ai) t = t_Ai − R_X t_Bi``."""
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
    """R_X = SVD projection (det fixed) of the row-major reshape of x[0:9]; t_X = x[9:12] (docs/mathematics.md §2.3)."""
    R = project_so3(x[:9].reshape(3, 3))
    if refit is None:
        return R, x[9:12].copy()
    RA, tA, tB = refit
    M = (np.eye(3) - RA).reshape(-1, 3)
    rhs = (tA - tB @ R.T).reshape(-1)
    return R, np.linalg.lstsq(M, rhs, rcond=None)[0]


def kron_model(motions: Motions, refit_t: bool = False) -> ResidualModel:
    """Formulation M (same options as :func:`formulations.build`; ``refit_t`` uses all motions)."""
    RA, tA, RB, tB = motions.RA, motions.tA, motions.RB, motions.tB

    def raw_residuals(x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        Xt, t = x[:9].reshape(3, 3), x[9:12]
        out = np.empty(motions.n)
        # row blocks (one for a few motions): at 10⁶ motions 405 ms and 9.6 MiB peak per evaluation, against
        # 917 ms and 145 MiB for whole-array temporaries (thread CPU, load 3)
        for lo in range(0, motions.n, CHUNK):
            sl = slice(lo, lo + CHUNK)
            ra = RA[sl]
            m = len(ra)
            rot = Xt - np.matmul((ra.reshape(-1, 3) @ Xt).reshape(m, 3, 3), np.swapaxes(RB[sl], 1, 2))
            tr = tB[sl] @ Xt.T + t - (ra.reshape(-1, 3) @ t).reshape(m, 3) - tA[sl]
            out[sl] = np.einsum("nij,nij->n", rot, rot) + np.einsum("ni,ni->n", tr, tr)
        return np.sqrt(out, out=out)

    refit = (RA, tA, tB) if refit_t else None

    def recover_x(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return recover(np.asarray(x, dtype=float)[:12], refit=refit)

    def blocks(idx: np.ndarray) -> Blocks:
        return dataclasses.replace(build(motions.subset(idx)), kept=np.asarray(idx))

    return ResidualModel(NAME, motions.n, 12, np.arange(motions.n), raw_residuals, blocks, recover_x,
                         unit_scale, None, {"refit_t": refit_t})


FORMULATION = Formulation(
    name=NAME, build=build, encode=encode, residual_model=kron_model,
    options=(OptionSpec("refit_t", "bool", False,
                        "after projecting R onto SO(3), re-solve t by least squares (not in the paper)"),),
    description="the paper's OUR1: orthonormal matrix + Kronecker product, x = [vec_r(R); t] (12)")
