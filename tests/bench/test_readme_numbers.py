"""Numbers of the README that describe the code: the paper matrix's task counts come from its expansion."""

from __future__ import annotations

import re

import pytest
from handeye_bench.bench.config import load_config
from handeye_bench.bench.coverage import spec_of
from handeye_bench.bench.tasks import expand

from handeye_bench.methods import METHODS
from tests.conftest import REPO


def _count(text: str) -> int:
    return int(text.replace(",", ""))


@pytest.mark.slow
def test_the_paper_matrix_task_counts_in_the_readme_are_the_expansions() -> None:
    if not METHODS["opencv-daniilidis"].available():
        pytest.skip("OpenCV is not installed: the count with the [opencv] extra cannot be expanded here")
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    m = re.search(r"the paper matrix — ([\d,]+) tasks on a plain install, ([\d,]+) with the `\[opencv\]` extra",
                  readme)
    assert m, "the README no longer states the paper matrix's task counts in the checked form"
    # the expansion holds the tasks of the installed backends: leave out those of the optional extras'
    # backends (a plain install has none of them; the [test] extra installs OpenCV but not these)
    tasks = [t for t in expand(load_config("paper")) if t.inputs.get("solver") not in EXTRA_BACKENDS]
    methods = [t.inputs["method"] for t in tasks]
    plain = sum(1 for x in methods if not x.startswith("opencv-"))
    assert (_count(m.group(1)), _count(m.group(2))) == (plain, len(tasks))


#: Backends that only an optional extra installs ([sedumi], [sdpa], [moreau], [mosek]).
EXTRA_BACKENDS = {"sedumi", "sdpa", "moreau", "mosek", "cvxpy-sdpa", "cvxpy-mosek"}


def _readme_coverage() -> dict[str, tuple[str, str]]:
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| synthetic σ = ([\d.]+) \| (\d+) \| ([^|]+?) \| ([^|]+?) \|", readme, flags=re.M)
    assert len(rows) == 3, "the README no longer has the synthetic coverage rows in the checked form"
    return {s: (rot, trans) for s, n, rot, trans in rows}


@pytest.mark.slow
def test_the_readme_coverage_protocol_is_the_paper_configs_coverage_study() -> None:
    spec = spec_of(load_config("paper"))
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    assert f"{spec.datasets} seeded synthetic datasets per noise level" in readme
    assert f"{spec.n_poses} poses" in readme and f"`{spec.method}`, {spec.resamples} resamples" in readme
    assert f"dataset seeds {spec.seed} + 100000·level + i" in readme
    assert sorted(_readme_coverage()) == sorted(f"{s:g}" for s in spec.sigmas)


def test_the_readme_coverage_numbers_are_the_reference_reports() -> None:
    """The README's synthetic coverage rows against the committed reference report's coverage section
    (rendered by ``reproduce`` from the same study)."""
    report = (REPO / "reports" / "report.md").read_text(encoding="utf-8")
    got = dict((s, (rot, trans)) for s, rot, trans in re.findall(  # source, group, datasets, refused, withheld
        r"^\| synthetic \| σ = ([\d.]+) \| \d+ \| \d+ \| \d+ \| ([^|]+?) \| ([^|]+?) \|", report, flags=re.M))
    assert len(got) == 3, "the reference report's coverage section lacks its three synthetic rows"
    assert "L2 companion" in report  # the README gives the linf-* intervals of docs/mathematics.md §13
    assert _readme_coverage() == got
