"""Hand-eye formulations as abstract cone data: geometry, motions, the three formulations (M, Q, S).

``FORMULATIONS`` maps a formulation name to its ``build(motions, **options) -> Blocks``. Nothing here
imports a solver.
"""

from __future__ import annotations

from . import dualquat, kron, screw
from .blocks import Blocks
from .cone import HandEyeProblem, l2_qp, linf_socp
from .conic import Cones, ConicProblem
from .errors import DegenerateMotionError, HandEyeError, ProblemClassError
from .motions import Motions, motions_from_poses

FORMULATIONS = {"kron": kron.build, "dq": dualquat.build, "screw": screw.build}
ENCODERS = {"kron": kron.encode, "dq": dualquat.encode, "screw": dualquat.encode}

__all__ = [
    "FORMULATIONS", "ENCODERS", "Blocks", "ConicProblem", "Cones", "HandEyeProblem", "Motions",
    "motions_from_poses", "linf_socp", "l2_qp", "HandEyeError", "DegenerateMotionError", "ProblemClassError",
]
