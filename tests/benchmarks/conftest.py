"""pytest-benchmark suite of the solvers and methods (``tox -e bench``; see bench_*.py here).

Every test here is marked ``bench`` (hook below), which the README's plain ``python -m pytest`` leaves out.
Timed: ``tox -e bench`` (``-m bench --benchmark-enable --benchmark-only --benchmark-json=reports/benchmarks.json``).
Not timed (CI: ``python -m pytest -m bench tests/benchmarks``, whose default options hold
``--benchmark-disable``): each benchmark body runs once, so the suite cannot rot; nothing here asserts on speed.
``--bench-large`` adds the 10⁶-motion active-set case (about 10 s of data generation).

The machine info of the JSON report is extended with the solver versions, threadpoolctl's BLAS view and the
OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE variables (``pytest_benchmark_update_machine_info``). The JSON keeps
each benchmark's statistics but not its raw per-round timings (``stats.data``, most of the file's size):
``pytest_benchmark_update_json`` drops them, so the committed ``reports/benchmarks.json`` stays small.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest


@pytest.hookimpl(tryfirst=True)  # before `-m` deselects: the default run leaves this suite out
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark every test of this folder ``bench`` (the hook sees the whole session's items)."""
    here = Path(__file__).parent
    for item in items:
        if here in item.path.parents:
            item.add_marker(pytest.mark.bench)


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--bench-large", action="store_true", default=False,
                     help="benchmarks: also run the 10^6-motion active-set case")


def pytest_benchmark_update_machine_info(config, machine_info: dict) -> None:
    from handeye_bench.bench import env_info
    from handeye_bench.bench.timing import blas_record

    machine_info["solvers"] = env_info.solver_versions()
    machine_info["packages"] = {p: env_info._version(p) for p in env_info.packages()}
    machine_info["blas"] = env_info.blas_info()
    machine_info["blas_kernel"] = blas_record()
    machine_info["thread_env"] = {k: os.environ.get(k) for k in env_info.THREAD_VARS}
    machine_info["cpu_model"] = env_info.cpu_model()


def pytest_benchmark_update_json(config, benchmarks, output_json: dict) -> None:
    strip_raw_timings(output_json)


def pytest_unconfigure(config) -> None:
    """Rewrite the ``--benchmark-json`` file without indentation (after pytest-benchmark wrote it): the
    committed reference ``reports/benchmarks.json`` is about half the size, with the same content."""
    import json

    opt = config.getoption("benchmark_json", None)
    if opt is not None and hasattr(opt, "close"):  # pytest-benchmark opens the file itself
        opt.close()
    path = getattr(opt, "name", opt)
    if path is not None and Path(path).is_file():
        data = json.loads(Path(path).read_text(encoding="utf-8"))
        Path(path).write_text(json.dumps(data, separators=(",", ":")) + "\n", encoding="utf-8")


def strip_raw_timings(output_json: dict) -> dict:
    """Drop the raw timing array ``stats.data`` of every benchmark (the statistics stay)."""
    for b in output_json.get("benchmarks", []):
        b.get("stats", {}).pop("data", None)
    return output_json


@pytest.fixture(scope="session")
def bench_large(request) -> bool:
    return bool(request.config.getoption("--bench-large"))
