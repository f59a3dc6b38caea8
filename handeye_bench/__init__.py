"""handeye-bench: solver-comparison benchmark and reproducibility package for hand-eye calibration (AX = XB).

The folders ``formulations/``, ``solvers/``, ``baselines/`` and ``bench/`` of the repository install as
``handeye_bench.formulations``, ``handeye_bench.solvers``, ``handeye_bench.baselines`` and
``handeye_bench.bench``.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("handeye-bench")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["__version__"]
