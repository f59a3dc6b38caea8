"""Formulation S (screw motion; derived from screw theory, docs/mathematics.md §4; Zhao & Liu 2009 could not be
checked).

Screw axes map by X as Plücker lines: ``l_A = R_X l_B`` and ``m_A = R_X m_B + t_X × R_X l_B``, i.e.
``L_A Q = Q L_B`` with ``L = l + ε m``. With ``x = [q; q']`` this gives the same 6×8 shape as Q:

    C_i^S = [[l_A−l_B, [l_A+l_B]×, 0, 0], [m_A−m_B, [m_A+m_B]×, l_A−l_B, [l_A+l_B]×]].

S weights every motion equally whatever its angle (Q down-weights small rotations by sin(θ/2)); it is
undefined as θ → 0, so motions with θ_A or θ_B below ``theta_min`` (rad) are dropped. Normalisation and
recovery are those of Q.
"""

from __future__ import annotations

import numpy as np

from . import dualquat
from .blocks import Blocks
from .declaration import Formulation
from .errors import DegenerateMotionError
from .fast_residuals import ResidualModel
from .geometry import cross3, t_from_dq
from .motions import Motions
from .options import OptionSpec

NAME = "screw"
#: Motions rotating less than this (rad, ≈ 2.9°) are dropped: cot(θ/2) amplifies noise in the moment.
DEFAULT_THETA_MIN = 0.05


def build(motions: Motions, theta_min: float = DEFAULT_THETA_MIN,
          normalisation: dualquat.Normalisation = "equality", gauge: bool = True,
          prior: np.ndarray | None = None) -> Blocks:
    la, ma, lb, mb, kept = screws(motions, theta_min)
    C = dualquat.screw_blocks(la[kept], ma[kept], lb[kept], mb[kept])
    return dualquat.finish(NAME, C, kept, normalisation, gauge, prior)


def screws(motions: Motions, theta_min: float) -> tuple[np.ndarray, ...]:
    """(l_A, m_A, l_B, m_B, kept): the paired screws of every motion (:func:`plucker`) and the indices of
    the motions whose θ_A and θ_B are both ≥ ``theta_min`` (rad); raises DegenerateMotionError when fewer
    than 2 are kept (the one refusal of :func:`build` and :func:`screw_model`)."""
    a, ad, b, bd = motions.dual_quaternions
    la, ma, tha = plucker(a, ad)
    lb, mb, thb = plucker(b, bd)
    kept = np.flatnonzero((tha >= theta_min) & (thb >= theta_min))
    if len(kept) < 2:
        raise DegenerateMotionError(
            f"formulation S needs at least 2 motions rotating by >= {theta_min:g} rad; "
            f"only {len(kept)} of {motions.n} do", n_motions=int(len(kept)))
    return la, ma, lb, mb, kept


def plucker(q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(l, m, θ) of the screw of the dual quaternions ``q + ε q'`` as given, sign included.

    Flipping a dual quaternion as a whole flips (l, m), so sign-paired inputs give paired screws.
    """
    s = np.linalg.norm(q[:, 1:], axis=1)
    theta = 2.0 * np.arctan2(s, np.abs(q[:, 0]))
    sign = np.where(q[:, 0] < 0, -1.0, 1.0)
    l = sign[:, None] * q[:, 1:] / np.where(s > 0, s, 1.0)[:, None]
    t = t_from_dq(q, qd)  # (R is not needed: the screw's axis is l)
    txl = cross3(t, l)
    cot = 1.0 / np.tan(np.where(s > 0, theta, 1.0) / 2)
    m = 0.5 * (txl + cot[:, None] * cross3(l, txl))
    return sign[:, None] * l, sign[:, None] * m, theta


def screw_model(motions: Motions, theta_min: float = DEFAULT_THETA_MIN,
                normalisation: dualquat.Normalisation = "equality", gauge: bool = True,
                prior: np.ndarray | None = None) -> ResidualModel:
    """Formulation S (same options and the same dropped motions as the monolithic :func:`build`)."""
    la, ma, lb, mb, kept = screws(motions, theta_min)
    groups = tuple(_pad(g[kept]) for g in (la, lb, ma, mb))
    return dualquat.screw_like_model(NAME, groups, kept, normalisation, gauge, prior)


def _pad(v: np.ndarray) -> np.ndarray:
    """(N, 3) → (N, 4) with a zero first column (the layout :func:`formulations.dualquat.screw_like_model` takes)."""
    out = np.zeros((len(v), 4))
    out[:, 1:] = v
    return out


FORMULATION = Formulation(
    name=NAME, build=build, encode=dualquat.encode, residual_model=screw_model,
    options=(OptionSpec("theta_min", "float", DEFAULT_THETA_MIN,
                        "motions rotating less than this (rad) are dropped", lo=0.0),) + dualquat.OPTIONS,
    description="screw motion (Plücker lines), x = [q; q'] (8); drops motions rotating < theta_min")
