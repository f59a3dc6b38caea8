"""Baselines: closed forms, CasADi/Ipopt nonlinear L2 fits, the OpenCV peer adapter.

``registry()`` returns the baseline methods as :class:`bench.methods`-compatible entries; the
dependency points one way (baselines → formulations), so this package never imports ``bench``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial


@dataclass(frozen=True)
class BaselineMethod:
    """One baseline: ``run(motions, options) -> Estimate`` where options is a dict of method options
    (``start``, ``seed``, ``max_iter``, ``time_limit``, ...). ``available()`` is False when an optional
    dependency (OpenCV) is missing; such methods are listed as unavailable, not errors."""

    name: str
    family: str  # "closed-form" | "nonlinear" | "nlp" | "opencv"
    solver: str  # "closed-form" | "ipopt" | "opencv"
    run: Callable
    available: Callable[[], bool]
    formulation: str | None = None
    description: str = ""


def _always() -> bool:
    return True


def _casadi_available() -> bool:
    try:
        import casadi  # noqa: F401
    except ImportError:
        return False
    return True


def registry() -> dict[str, BaselineMethod]:
    """All baseline methods by name: closed forms, hd/zs and nlp-* (CasADi/Ipopt), opencv-* (cv2)."""
    from . import casadi_nlp, closed_forms, formulation_nlp, opencv_peer

    methods: dict[str, BaselineMethod] = {}
    for name in closed_forms.ALGORITHMS:
        methods[name] = BaselineMethod(name, "closed-form", "closed-form", partial(closed_forms.run, name),
                                       _always, None, closed_forms.DESCRIPTIONS[name])
    methods["hd"] = BaselineMethod(
        "hd", "nonlinear", "ipopt", casadi_nlp.run_hd, _casadi_available, None,
        "Horaud-Dornaika nonlinear L2 (paper eq. 5), unit quaternion, from Daniilidis")
    methods["zs"] = BaselineMethod("zs", "nonlinear", "ipopt", casadi_nlp.run_zs, _casadi_available, None,
                                   "Zhuang-Shiu one-stage nonlinear L2, ZYX Euler angles, from identity")
    for name, formulation in formulation_nlp.NAMES.items():
        methods[name] = BaselineMethod(
            name, "nlp", "ipopt", partial(formulation_nlp.run, name), _casadi_available, formulation,
            f"least squares over the {formulation} blocks under the exact manifold constraints (Ipopt)")
    for name in opencv_peer.METHODS:
        methods[f"opencv-{name}"] = BaselineMethod(
            f"opencv-{name}", "opencv", "opencv", partial(opencv_peer.run, name), opencv_peer.available, None,
            f"OpenCV calibrateHandEye ({name}) on the same absolute poses")
    return methods
