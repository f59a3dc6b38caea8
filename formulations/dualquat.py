"""Formulation Q (dual quaternion; the paper's OUR2, eqs. 13–19; spec §3).

Unknown ``x = [q; q'] ∈ R⁸`` (q first, scalar first). Per motion, with paired dual quaternions
``a + ε a'`` of A_i and ``b + ε b'`` of B_i,

    C_i = [[a⃗−b⃗, [a⃗+b⃗]×, 0, 0], [a⃗'−b⃗', [a⃗'+b⃗']×, a⃗−b⃗, [a⃗+b⃗]×]]   (6×8),   d_i = 0.

Row 2, column 1 is ``a⃗' − b⃗'``; the paper's printed eq. 15 has ``a⃗ − b⃗'`` there, a typo (spec §3.1).
Normalisation [choice, spec §3.4]: ``q̂ᵀ q = 1`` (option ``normalisation="equality"``, default) or the
paper's half-space ``q̂ᵀ q ≥ 1`` (``"halfspace"``), with q̂ the least-squares null vector of the stacked
rotation rows of these same blocks (the quaternion part of Daniilidis' closed form); optionally the gauge
row ``q̂ᵀ q' = 0`` (option ``gauge``), which removes the structural ray ``q' + βq`` of spec §3.3.

Gauge default per method (:data:`METHOD_DEFAULTS`): ``linf-dq`` solves the paper's problem (19), which has
no gauge row (``gauge=False``); under noise the row moves the L∞ optimum, it is not a free choice of
representative. ``l2-dq`` and ``nlp-dq`` keep it (``gauge=True``): the L2 KKT system is singular without it
(spec §3.3). ``build`` itself defaults to ``gauge=True`` (the blocks of a direct call are unchanged).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from .blocks import Blocks, LinearRows, quaternion_scale
from .declaration import Formulation
from .geometry import eigh, matrix_from_unit_quat
from .motions import Motions
from .options import OptionSpec

NAME = "dq"
Normalisation = Literal["equality", "halfspace"]

PATTERN = np.ones((6, 8), dtype=bool)
PATTERN[:3, 4:] = False
for _r in range(3):
    PATTERN[_r, 1 + _r] = PATTERN[3 + _r, 1 + _r] = PATTERN[3 + _r, 5 + _r] = False


def screw_blocks(u: np.ndarray, ud: np.ndarray, v: np.ndarray, vd: np.ndarray) -> np.ndarray:
    """The (N, 6, 8) block ``[[u−v, [u+v]×, 0, 0], [u'−v', [u'+v']×, u−v, [u+v]×]]`` shared by Q and S."""
    n = len(u)
    C = np.zeros((n, 6, 8))
    for rows, p, m in ((slice(0, 3), u - v, u + v), (slice(3, 6), ud - vd, ud + vd)):
        C[:, rows, 0] = p
        _put_skew(C[:, rows, 1:4], m)
    C[:, 3:, 4] = u - v
    C[:, 3:, 5:8] = C[:, :3, 1:4]
    return C


def _put_skew(S: np.ndarray, v: np.ndarray) -> None:
    """Write ``[v]×`` into the (n, 3, 3) view S (whose other entries are zero already)."""
    S[:, 0, 1] = -v[:, 2]
    S[:, 0, 2] = v[:, 1]
    S[:, 1, 0] = v[:, 2]
    S[:, 1, 2] = -v[:, 0]
    S[:, 2, 0] = -v[:, 1]
    S[:, 2, 1] = v[:, 0]


def rotation_prior(C: np.ndarray) -> np.ndarray:
    """Unit q̂ minimising Σ‖C_i[:3, :4] q‖²: the null vector of the stacked rotation rows (w ≥ 0)."""
    Cr = C[:, :3, :4].reshape(-1, 4)
    G = Cr.T @ Cr
    q = eigh(G)[1][:, 0]
    return q if q[0] >= 0 else -q


def normalisation_rows(q_hat: np.ndarray, normalisation: Normalisation, gauge: bool
                       ) -> tuple[LinearRows, LinearRows]:
    """(equality rows, inequality rows) for ``q̂ᵀq = 1`` (or ``≥ 1``) and optionally ``q̂ᵀq' = 0``."""
    z = np.zeros(4)
    eq_D, eq_f = [], []
    ineq = LinearRows.empty(8)
    if normalisation == "equality":
        eq_D.append(np.concatenate([q_hat, z]))
        eq_f.append(1.0)
    elif normalisation == "halfspace":
        ineq = LinearRows(np.concatenate([q_hat, z])[None, :], np.ones(1))
    else:
        raise ValueError(f"unknown normalisation {normalisation!r}")
    if gauge:
        eq_D.append(np.concatenate([z, q_hat]))
        eq_f.append(0.0)
    eq = LinearRows(np.array(eq_D).reshape(-1, 8), np.array(eq_f))
    return eq, ineq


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
    return Blocks(name, C, np.zeros(C.shape[:2]), eq, ineq, PATTERN, "unit-dual-quaternion", kept,
                  recover, quaternion_scale, q_hat)


def encode(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """x = [q; q'] of a known X (w ≥ 0)."""
    from .geometry import dq_from_rt

    q, qd = dq_from_rt(np.asarray(R)[None], np.asarray(t)[None])
    return np.concatenate([q[0], qd[0]])


def recover(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Spec §3.5: scale to |q| = 1, project q' ⟂ q, then R = R(q), t = vec(2 q' q*)."""
    x = np.asarray(x, dtype=float)
    n = np.sqrt(x[:4] @ x[:4])
    q, qd = x[:4] / n, x[4:8] / n
    qd = qd - (q @ qd) * q
    # t = vec(2 q' q*) = 2 (w v' − w' v − v' × v), written out for one 4-vector (np.cross costs more here)
    w, v = q[0], q[1:]
    wd, vd = qd[0], qd[1:]
    cross = np.array([vd[1] * v[2] - vd[2] * v[1], vd[2] * v[0] - vd[0] * v[2], vd[0] * v[1] - vd[1] * v[0]])
    return matrix_from_unit_quat(q), 2.0 * (w * vd - wd * v - cross)


#: The build options Q and S share (S adds ``theta_min``).
OPTIONS = (
    OptionSpec("normalisation", "choice", "equality", "q̂ᵀq = 1 (equality) or q̂ᵀq ≥ 1 (halfspace)",
               choices=("equality", "halfspace")),
    OptionSpec("gauge", "bool", True, "also impose q̂ᵀq' = 0 (removes the structural ray q' + βq); on by "
               "default except for linf-dq, which solves the paper's problem (19) without it"),
    OptionSpec("prior", "vector", None, "the quaternion q̂ of the normalisation (default: derived from the "
               "rotation rows)", size=4, none_ok=True),
)


def residual_model(motions: Motions, **options):
    """The hand-written residual model (:func:`formulations.fast_residuals.dq_model`)."""
    from .fast_residuals import dq_model

    return dq_model(motions, **options)


#: linf-dq is the paper's problem (19): no gauge row (module docstring).
METHOD_DEFAULTS = {"linf": {"gauge": False}}

FORMULATION = Formulation(
    name=NAME, build=build, encode=encode, options=OPTIONS, residual_model=residual_model,
    description="the paper's OUR2: dual quaternion, x = [q; q'] (8)", method_defaults=METHOD_DEFAULTS)
