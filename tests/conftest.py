"""Shared test fixtures: the real datasets in ../shared/datasets (skipped with a reason when absent)."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DATASETS = REPO.parent / "shared" / "datasets"


def dataset(*parts: str) -> Path:
    """Path of a shared dataset file; skips the test when ../shared/datasets is not present."""
    p = DATASETS.joinpath(*parts)
    if not p.exists():
        pytest.skip(f"real dataset not available: {p} is absent (../shared/datasets is not checked out here)")
    return p


@pytest.fixture
def moveit_file() -> Path:
    return dataset("moveit", "pose_samples.json")


@pytest.fixture
def camodocal_file() -> Path:
    return dataset("camodocal", "TransformPairsInput.yml")
