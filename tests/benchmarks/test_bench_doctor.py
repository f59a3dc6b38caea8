"""Benchmarks: the data doctor's cost before a calibration (group ``doctor N=10``).

``calibrate[doctor]`` is ``handeye_bench.calibrate`` of linf-dq on 11 poses (10 motions) with the doctor, the
default backend and ``bootstrap=0`` (the bootstrap's 100 re-solves are timed apart: they would hide the doctor);
``calibrate[ignore_doctor]`` the same call without it; ``diagnose`` the doctor alone with the advice (the CLI's
``doctor``). The acceptance figure (doctor ≤ 30 % of the median calibrate time) is measured side by side, per
backend, in thread CPU and paired per round, by ``python -m handeye_bench.bench.doctor_study --timing ROUNDS``;
no speed is asserted here.
"""

from __future__ import annotations

import pytest
from handeye_bench.bench.synthetic import synthetic_poses

import handeye_bench

POSES = synthetic_poses(11, 0.01, 0.001, seed=3)


@pytest.mark.benchmark(group="doctor N=10")
@pytest.mark.parametrize("doctor", [True, False], ids=["doctor", "ignore_doctor"])
def test_calibrate_with_and_without_doctor(benchmark, doctor):
    cal = benchmark(handeye_bench.calibrate, POSES.hand, POSES.eye, method="linf-dq", bootstrap=0,
                    ignore_doctor=not doctor)
    assert cal.ok


@pytest.mark.benchmark(group="doctor N=10")
def test_diagnose(benchmark):
    d = benchmark(handeye_bench.diagnose, POSES.hand, POSES.eye)
    assert d.ok
