"""``calibrate`` parses its arguments once per distinct argument set (handeye_bench/calibration.py ``request``):
the cache never hands back a request for arguments that would be refused, follows the registries, and a
request built by hand is still validated."""

from __future__ import annotations

import numpy as np
import pytest
from handeye_bench.bench.synthetic import synthetic_motions
from handeye_bench.formulations import REGISTRY
from handeye_bench.formulations.errors import HandEyeError

from handeye_bench import calibration
from handeye_bench.calibration import Request, request, run
from handeye_bench.options import MethodOptions, ValidOptions
from tests.formulations.test_declaration import DQW


def poses():
    eye, hand = synthetic_motions(10, 0.01, 0.01, 3).motions.absolute_poses()
    return hand, eye


def test_same_arguments_same_request_and_same_answer() -> None:
    a = request(method="linf-dq", solver="clarabel", check=False, gauge=True, bootstrap=0)
    assert request(method="linf-dq", solver="clarabel", check=False, gauge=True, bootstrap=0) is a
    assert isinstance(a.options, ValidOptions) and a.options.method == "linf-dq"
    assert request(method="linf-dq", solver="clarabel", check=True, gauge=True, bootstrap=0) is not a
    assert request(method="linf-dq", solver="clarabel", check=False, gauge=True) is not a  # bootstrap on
    hand, eye = poses()
    fresh = calibration._request("eye-in-hand", "linf-dq", "clarabel", "default", False, "consecutive",
                                 calibration.DEFAULT_MIN_KAPPA, {"gauge": True, "bootstrap": 0})
    assert np.array_equal(run(a, hand, eye).X, run(fresh, hand, eye).X)


def test_values_equal_to_cached_ones_but_of_another_type_are_still_refused() -> None:
    request(method="linf-dq", check=True, gauge=True)
    with pytest.raises(HandEyeError, match="check must be True or False"):
        request(method="linf-dq", check=1, gauge=True)
    with pytest.raises(HandEyeError, match="must be true or false"):
        request(method="linf-dq", check=True, gauge=1)


def test_the_cache_follows_the_formulation_registry() -> None:
    with pytest.raises(HandEyeError, match="unknown method 'linf-dqw'"):
        request(method="linf-dqw")
    REGISTRY.append(DQW)
    try:
        assert request(method="linf-dqw").method == "linf-dqw"
    finally:
        REGISTRY.remove(DQW)
    with pytest.raises(HandEyeError, match="unknown method 'linf-dqw'"):
        request(method="linf-dqw")


def test_unhashable_options_and_hand_built_requests_are_validated() -> None:
    prior = np.array([1.0, 0.0, 0.0, 0.0])
    assert request(method="linf-dq", prior=prior) is not request(method="linf-dq", prior=prior)
    hand, eye = poses()
    bad = Request("linf-dq", MethodOptions(formulation={"bogus": 1}))
    with pytest.raises(HandEyeError, match="'bogus' does not apply"):
        run(bad, hand, eye)
