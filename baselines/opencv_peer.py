"""OpenCV's ``cv2.calibrateHandEye`` as a peer (optional extra ``[opencv]``).

Mapping. OpenCV takes absolute poses: gripper2base ``Hg_i`` and target2cam ``Hc_i``, forms the motions
``Hg_j⁻¹ Hg_i`` and ``Hc_j Hc_i⁻¹`` for **every pair i < j**, and returns cam2gripper ``Y`` solving
``(Hg_j⁻¹ Hg_i) Y = Y (Hc_j Hc_i⁻¹)``. Our motions are ``A_k = A^abs_j (A^abs_i)⁻¹`` and
``B_k = (B^abs_j)⁻¹ B^abs_i`` with ``A_k X = X B_k`` (see :mod:`formulations.motions`), so passing
``Hg = B^abs`` and ``Hc = A^abs`` (from :meth:`Motions.absolute_poses`) gives ``Y = X⁻¹``, and we return
X = C_T_E. For eye-to-hand, ``B^abs`` is already the inverted hand pose (OpenCV's eye-to-hand recipe).

Note: OpenCV always uses all pose pairs of the poses it gets. When the motions were built from poses,
those recorded poses are passed (so with ``pairs="consecutive"`` OpenCV sees more motions than our
methods); otherwise a pose chain whose consecutive motions are exactly the given motions.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from functools import cache
from typing import Any

import numpy as np
from handeye_bench.formulations.motions import Motions
from handeye_bench.formulations.result import Estimate, failed

METHODS = ("tsai", "park", "horaud", "andreff", "daniilidis")


@cache
def available() -> bool:
    try:
        import cv2  # noqa: F401
    except ImportError:
        return False
    return True


def version() -> str | None:
    if not available():
        return None
    import cv2

    return str(cv2.__version__)


def _flag(name: str) -> int:
    import cv2

    return getattr(cv2, f"CALIB_HAND_EYE_{name.upper()}")


def run(name: str, motions: Motions, options: Mapping[str, Any] | None = None) -> Estimate:
    """X = C_T_E from ``cv2.calibrateHandEye(method=name)`` on the motions' absolute poses."""
    method = f"opencv-{name}"
    if not available():
        return failed(method, "opencv", "error", "OpenCV (cv2) is not installed: install the [opencv] extra")
    import cv2

    t0 = time.perf_counter()
    A_abs, B_abs = motions.absolute_poses()
    try:
        Ry, ty = cv2.calibrateHandEye(list(B_abs[:, :3, :3]), list(B_abs[:, :3, 3]),
                                      list(A_abs[:, :3, :3]), list(A_abs[:, :3, 3]), method=_flag(name))
    except cv2.error as exc:
        return failed(method, "opencv", "error", f"cv2.error: {exc}".splitlines()[0],
                      total_s=time.perf_counter() - t0)
    dt = time.perf_counter() - t0
    Ry = np.asarray(Ry, dtype=float)
    ty = np.asarray(ty, dtype=float).reshape(3)
    R, t = Ry.T, -Ry.T @ ty
    ok = bool(np.all(np.isfinite(R)) and np.all(np.isfinite(t)))
    return Estimate(R, t, method, "opencv", "optimal" if ok else "error", solve_s=dt, total_s=dt)
