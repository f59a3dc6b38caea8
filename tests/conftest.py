"""Shared test fixtures: the real recordings shipped inside the package (handeye_bench/data), never ../shared;
and the tiny benchmark configs the runner, store and CLI tests write (:func:`tiny_config`)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

import pytest
from handeye_bench.bench.config import load_config
from handeye_bench.bench.runner import run

from handeye_bench.pose_files import shipped_root

REPO = Path(__file__).resolve().parents[1]
DATASETS = shipped_root()
#: Where the shipped copies come from (present on the project's machines only; see tests/library/test_datasets.py).
SHARED_DATASETS = REPO.parent / "shared" / "datasets"


def dataset(*parts: str) -> Path:
    """Path of a shipped recording (part of the package: its absence is a packaging error, not a skip)."""
    p = DATASETS.joinpath(*parts)
    assert p.is_file(), f"shipped recording missing from the package: {p}"
    return p


@pytest.fixture
def moveit_file() -> Path:
    return dataset("moveit", "pose_samples.json")


@pytest.fixture
def camodocal_file() -> Path:
    return dataset("camodocal", "TransformPairsInput.yml")


#: The one scenario of a tiny config unless a test gives its own: 10 synthetic motions, σ = 0.01, one trial.
TINY_SCENARIO: dict[str, object] = {"name": "s", "kind": "synthetic", "sigma": [0.01], "sigma_t_factor": 0.1,
                                    "n_motions": 10, "trials": 1}


def _toml(value: object) -> str:
    """One TOML value: a bool, number, string, list of values or inline table (all a tiny config needs)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string for the plain strings used here
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{ " + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"no TOML for {value!r}")


def tiny_config(study: Mapping[str, object], *, run: Mapping[str, object] | None = None,
                scenario: Mapping[str, object] | None = None, debug: bool = False,
                scenarios: tuple[Mapping[str, object], ...] | list = (),
                studies: tuple[Mapping[str, object], ...] | list = (), **scenario_keys: object) -> str:
    """The TOML text of a tiny benchmark config: ``[run]`` (when given), ``[debug]`` enabled (the test hooks,
    when ``debug``), one ``[[scenario]]`` (``scenario``, or :data:`TINY_SCENARIO` with ``scenario_keys`` over
    it) and the further ``scenarios``, then one ``[[study]]`` and the further ``studies``."""
    parts = []
    if run is not None:
        parts += ["[run]", *(f"{k} = {_toml(v)}" for k, v in run.items()), ""]
    if debug:
        parts += ["[debug]", "enabled = true", ""]
    scen = dict(scenario) if scenario is not None else {**TINY_SCENARIO, **scenario_keys}
    for table, rows in (("scenario", [scen, *scenarios]), ("study", [study, *studies])):
        for row in rows:
            parts += [f"[[{table}]]", *(f"{k} = {_toml(v)}" for k, v in row.items()), ""]
    return "\n".join(parts)


def write_config(folder: Path, text: str, name: str = "c.toml") -> Path:
    """``text`` written to ``folder/name``; the path."""
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def stored_run(folder: Path, text: str, workers: int = 1) -> Path:
    """The config ``text`` run (real solvers, no progress) into ``folder/s.sqlite``; the store's path."""
    path = folder / "s.sqlite"
    run(load_config(write_config(folder, text)), path, workers=workers, progress=False, command="test")
    return path
