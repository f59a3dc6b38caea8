"""Declared versions and recorded versions agree: pyproject.toml caps no dependency (a newer release of a
solver with a private fast path simply takes the public path), .ci/constraints-oldest.txt (CI's oldest leg)
pins exactly the declared lower bounds, and reports/constraints.txt pins exactly the versions the committed
reference report records in its environment section."""

from __future__ import annotations

import json
import re
import tomllib

from handeye_bench.solvers import fast_paths
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

from .conftest import REPO


def test_no_dependency_has_an_upper_pin() -> None:
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    declared = project["dependencies"] + [d for ds in project["optional-dependencies"].values() for d in ds]
    capped = [d for d in declared if "<" in d or "==" in d or "~=" in d]
    assert not capped, capped
    # every solver with a fast path is declared with a lower bound at (or below) the first validated release
    for dist, (lo, _) in fast_paths.VALIDATED.items():
        spec = next(d for d in declared if re.match(rf"{dist}\b", d))
        assert fast_paths._release(spec.split(">=")[1]) <= fast_paths._release(lo), spec


def test_constraints_file_pins_the_reference_report_versions() -> None:
    report = (REPO / "reports" / "report.md").read_text()
    row = next(line for line in report.splitlines() if line.startswith("| packages |"))
    recorded = {k: v for k, v in json.loads(row.split("|")[2]).items() if v}
    pinned = dict(line.split("==") for line in (REPO / "reports" / "constraints.txt").read_text().splitlines()
                  if line and not line.startswith("#"))
    missing = {k: v for k, v in recorded.items() if pinned.get(k) != v}
    assert not missing, f"reports/constraints.txt differs from the report's record: {missing}"


def _lower_bounds(declared: list[str]) -> dict[str, str]:
    """{canonical name: the version of its one ``>=``} over requirement strings; a requirement without one, or
    two declarations of one name with different bounds, is an error (the oldest leg would not know its pin)."""
    bounds: dict[str, str] = {}
    for text in declared:
        req = Requirement(text)
        lows = [s.version for s in req.specifier if s.operator == ">="]
        assert len(lows) == 1, f"{text}: no single lower bound"
        name = canonicalize_name(req.name)
        assert bounds.setdefault(name, lows[0]) == lows[0], f"{name} declared with two lower bounds"
    return bounds


def _pins(text: str) -> dict[str, str]:
    """{canonical name: version} of a constraints file's ``name==version`` lines (comments ignored)."""
    pins = {}
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, version = line.split("==")
            pins[canonicalize_name(name)] = version.strip()
    return pins


def _differences(bounds: dict[str, str], pins: dict[str, str]) -> dict[str, tuple[str | None, str | None]]:
    """{name: (declared bound, pinned version)} where the two disagree or one is missing."""
    return {n: (bounds.get(n), pins.get(n)) for n in bounds.keys() | pins.keys() if bounds.get(n) != pins.get(n)}


def test_oldest_constraints_pin_exactly_the_declared_lower_bounds() -> None:
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    declared = project["dependencies"] + [d for ds in project["optional-dependencies"].values() for d in ds]
    pins = _pins((REPO / ".ci" / "constraints-oldest.txt").read_text())
    assert not _differences(_lower_bounds(declared), pins), _differences(_lower_bounds(declared), pins)
    # the comparison says no when a pin drifts from its bound, when one is missing, or when one is extra
    bounds = _lower_bounds(["numpy>=2.0.0", "scs>=3.3.1"])
    assert _differences(bounds, _pins("numpy==2.0.0  # why\nscs==3.2.5\n")) == {"scs": ("3.3.1", "3.2.5")}
    assert _differences(bounds, _pins("numpy==2.0.0\n")) == {"scs": ("3.3.1", None)}
    assert _differences(bounds, _pins("numpy==2.0.0\nscs==3.3.1\nrich==13.0.0")) == {"rich": (None, "13.0.0")}
