"""Fixtures of the arm_compare tests: constructed bags (see compare_cases.py)."""
import numpy as np
import pytest
from compare_cases import OFFSETS, T_OBS, f, observed_pair  # noqa: F401

from arm_compare import synthetic as syn


@pytest.fixture(scope="session")
def bagdir(tmp_path_factory):
    return tmp_path_factory.mktemp("compare_bags")


@pytest.fixture(scope="session")
def exact(bagdir):
    """Observed trials of task 1 around f, and predictions derived from f."""
    d = {"observed": observed_pair(bagdir / "observed_task1")}
    d["equal"] = syn.write_predicted_bag(bagdir / "pred_equal", final_time=T_OBS, nodes=51,
                                         angles=f)
    d["offset"] = syn.write_predicted_bag(bagdir / "pred_offset", final_time=T_OBS, nodes=51,
                                          angles=lambda s: f(s) + np.array([0.1, 0.0]))
    d["fast"] = syn.write_predicted_bag(bagdir / "pred_fast", final_time=T_OBS / 2, nodes=51,
                                        angles=f)
    d["lift"] = syn.write_predicted_bag(bagdir / "pred_lift", final_time=T_OBS, nodes=51,
                                        angles=f, problem="bio_lift")
    d["observed7"] = observed_pair(bagdir / "observed_task7", task=7)
    return d
