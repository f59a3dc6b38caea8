"""Hand-eye formulations as abstract cone data: geometry, motions, the three formulations (M, Q, S).

:data:`REGISTRY` is the list of :class:`~formulations.declaration.Formulation` declarations; every
method over a formulation (``linf-*``, ``l2-*``, ``nlp-*``) and the validation of its options are
generated from it. Adding a formulation: one module declaring a ``Formulation``, one line here. Nothing
here imports a solver.
"""

from __future__ import annotations

from . import dualquat, kron, screw
from .blocks import Blocks
from .cone import HandEyeProblem, l2_qp, linf_socp
from .conic import Cones, ConicProblem
from .declaration import Formulation
from .errors import DegenerateMotionError, HandEyeError, ProblemClassError
from .motions import Motions, motions_from_poses

REGISTRY: list[Formulation] = [
    kron.FORMULATION,
    dualquat.FORMULATION,
    screw.FORMULATION,
]


def formulation(name: str) -> Formulation:
    """The registered formulation ``name``; raises HandEyeError naming the known ones."""
    for f in REGISTRY:
        if f.name == name:
            return f
    raise HandEyeError(f"unknown formulation {name!r} (known: {', '.join(f.name for f in REGISTRY)})")


__all__ = [
    "REGISTRY", "Formulation", "formulation", "Blocks", "ConicProblem", "Cones", "HandEyeProblem", "Motions",
    "motions_from_poses", "linf_socp", "l2_qp", "HandEyeError", "DegenerateMotionError", "ProblemClassError",
]
