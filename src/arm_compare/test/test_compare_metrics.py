"""Numbers of the comparison on constructed cases (no bags): normalised-time metrics,
performance time, counter-movement, controls against EMG, actuator-muscle mapping."""
import math

import numpy as np
import pytest

from arm_compare import synthetic as syn
from arm_compare.counter_movement import compare_counter_movements, detect_counter_movement
from arm_compare.emg import (actuator_mapping, match_channel, model_muscles, normalised_xcorr,
                             onset_time, parse_mapping)
from arm_compare.errors import CompareError
from arm_compare.metrics import (joint_metrics, mean_band, normalised_grid, performance_times,
                                 resample_normalised)

TAU = normalised_grid(101)


def test_prediction_equal_to_mean_gives_zero_error():
    mean = np.sin(3 * TAU)
    sd = 0.1 + 0 * TAU
    m = joint_metrics(TAU, mean.copy(), mean, sd)
    assert m["rms_error"] == 0.0 and m["max_error"] == 0.0 and m["mean_error"] == 0.0
    assert m["correlation"] == pytest.approx(1.0, abs=1e-12)
    assert m["fraction_in_band"] == 1.0


def test_known_offset():
    mean = np.sin(3 * TAU)
    sd = np.where(TAU < 0.3, 0.2, 0.05)   # 30 % of the grid wide enough for a 0.1 offset
    m = joint_metrics(TAU, mean + 0.1, mean, sd)
    assert m["rms_error"] == pytest.approx(0.1, abs=1e-12)
    assert m["max_error"] == pytest.approx(0.1, abs=1e-12)
    assert m["mean_error"] == pytest.approx(0.1, abs=1e-12)
    assert m["correlation"] == pytest.approx(1.0, abs=1e-12)
    assert m["fraction_in_band"] == pytest.approx(np.mean(TAU < 0.3))


def test_max_error_and_its_time():
    mean = 0 * TAU
    pred = np.exp(-((TAU - 0.7) / 0.05) ** 2) * 0.3
    m = joint_metrics(TAU, pred, mean, 0 * TAU)
    assert m["max_error"] == pytest.approx(0.3) and m["max_error_time"] == pytest.approx(0.7)
    assert m["rms_error"] == pytest.approx(np.sqrt(np.mean(pred ** 2)))


def test_anticorrelated_and_constant():
    assert joint_metrics(TAU, -TAU, TAU, 0 * TAU)["correlation"] == pytest.approx(-1.0)
    assert math.isnan(joint_metrics(TAU, 0 * TAU + 1, TAU, 0 * TAU)["correlation"])


def test_time_scaling_disappears_in_normalised_time():
    # the same motion performed in half the time: identical in normalised time, ratio 0.5
    def g(tau):
        return np.column_stack([np.sin(2 * tau), tau ** 2])
    t_slow = np.linspace(0, 1.2, 97)
    t_fast = np.linspace(0, 0.6, 53)
    slow = resample_normalised(t_slow, g(t_slow / 1.2), 0, 1.2, TAU)
    fast = resample_normalised(t_fast, g(t_fast / 0.6), 0, 0.6, TAU)
    assert np.max(np.abs(slow - fast)) < 2e-4
    assert performance_times(0.6, [1.2])["ratio"] == pytest.approx(0.5)


def test_resample_clips_between_start_and_end():
    t = np.linspace(0, 3, 301)
    y = np.where(t < 1, 0.0, np.where(t > 2, 1.0, t - 1))   # rest, ramp 1..2 s, rest
    r = resample_normalised(t, y, 1.0, 2.0, TAU)
    np.testing.assert_allclose(r, TAU, atol=1e-12)


def test_band_uses_sample_sd():
    curves = np.array([TAU + 0.1, TAU - 0.1])
    mean, sd = mean_band(curves)
    np.testing.assert_allclose(mean, TAU, atol=1e-15)
    np.testing.assert_allclose(sd, 0.1 * math.sqrt(2), rtol=1e-12)
    _, sd1 = mean_band(curves[:1])
    assert np.all(sd1 == 0)


def test_performance_times():
    p = performance_times(0.328, [1.1, 1.16])
    assert p["observed_mean"] == pytest.approx(1.13)
    assert p["observed_sd"] == pytest.approx(np.std([1.1, 1.16], ddof=1))
    assert p["ratio"] == pytest.approx(0.328 / 1.13)
    assert p["ratio_per_trial"] == pytest.approx([0.328 / 1.1, 0.328 / 1.16])


# ----------------------------------------------------------------------------- counter-movement
def test_counter_movement_amplitude_and_timing():
    fine = normalised_grid(1001)
    q = syn.reach_angles(fine, cm_amplitude=0.08, cm_time=0.12)
    c = detect_counter_movement(fine, q[:, 0], q[:, 1])
    assert c.present
    assert c.amplitude == pytest.approx(0.08, abs=1e-9)
    assert c.time == pytest.approx(0.12, abs=1e-9)
    assert 0.12 < c.end_time < 0.5
    assert q[0, 0] == pytest.approx(np.interp(c.end_time, fine, q[:, 0]), abs=1e-6)
    assert c.elbow_flexion > 0    # the elbow flexes during the counter-movement (6.1)


def test_no_counter_movement():
    fine = normalised_grid(1001)
    q = syn.reach_angles(fine, cm_amplitude=0.0, cm_time=0.12)
    c = detect_counter_movement(fine, q[:, 0], q[:, 1])
    assert not c.present and c.amplitude < 1e-9 and math.isnan(c.time)
    # below the noise threshold it is not a counter-movement either
    q = syn.reach_angles(fine, cm_amplitude=math.radians(0.2), cm_time=0.12)
    assert not detect_counter_movement(fine, q[:, 0]).present


def test_counter_movement_comparison():
    fine = normalised_grid(1001)
    pred = detect_counter_movement(fine, syn.reach_angles(fine, cm_amplitude=0.03,
                                                          cm_time=0.2)[:, 0])
    trials = [detect_counter_movement(fine, syn.reach_angles(fine, cm_amplitude=a,
                                                             cm_time=t)[:, 0])
              for a, t in ((0.07, 0.1), (0.09, 0.14), (0.0, 0.1))]
    c = compare_counter_movements(pred, trials)
    assert c["observed_count"] == 2 and c["observed_present"]
    assert c["observed_amplitude_mean"] == pytest.approx(0.08, abs=1e-9)
    assert c["observed_amplitude_sd"] == pytest.approx(np.std([0.07, 0.09], ddof=1), abs=1e-9)
    assert c["observed_time_mean"] == pytest.approx(0.12, abs=1e-9)
    assert c["amplitude_difference"] == pytest.approx(-0.05, abs=1e-9)
    assert c["time_difference"] == pytest.approx(0.08, abs=1e-9)


# ----------------------------------------------------------------------------- EMG
def test_xcorr_lag_sign_and_value():
    tau = normalised_grid(1001)
    emg = np.exp(-0.5 * ((tau - 0.4) / 0.05) ** 2)
    ctrl = np.exp(-0.5 * ((tau - 0.5) / 0.05) ** 2)   # the control 0.1 later
    r0, rpk, lag = normalised_xcorr(ctrl, emg, tau[1] - tau[0])
    assert lag == pytest.approx(0.1, abs=1.5e-3)   # one grid step (means removed)
    assert rpk > 0.95 and r0 < 0.3 and rpk - r0 > 0.7
    r0, rpk, lag = normalised_xcorr(emg, emg * 3 + 7, tau[1] - tau[0])   # gain, offset
    assert r0 == pytest.approx(1.0) and lag == 0.0
    assert all(math.isnan(x) for x in normalised_xcorr(0 * tau, emg, 0.001))


def test_onset_time():
    tau = normalised_grid(1001, -0.25, 1.25)
    y = np.clip((tau - 0.2) / 0.4, 0, 1)      # rises from 0.2 to 0.6
    assert onset_time(tau, y, 0.25) == pytest.approx(0.3, abs=1e-9)
    assert onset_time(tau, y, 0.5) == pytest.approx(0.4, abs=1e-9)
    assert math.isnan(onset_time(tau, 0 * tau))


def test_model_muscles_from_the_model_file():
    thesis = {"u1": "deltoid", "u2": "biceps", "u3": "brachioradialis", "u4": "triceps",
              "u5": "teres_major"}
    assert model_muscles("bio_arm") == thesis
    # bio_arm_3pt names its muscles through extends: bio_arm (it was {} before)
    assert model_muscles("bio_arm_3pt") == thesis
    # arm26 (imported .osim): its model file's emg_muscles, arm26_wrapped through extends
    arm26 = model_muscles("arm26")
    assert arm26 == model_muscles("arm26_wrapped")
    m = actuator_mapping(list(arm26), arm26, THESIS_CHANNELS)
    assert m == {"TRIlong": "triceps_brachii", "TRIlat": "triceps_brachii",
                 "TRImed": "triceps_brachii", "BIClong": "biceps_brachii",
                 "BICshort": "biceps_brachii", "BRA": None}     # no brachialis channel


THESIS_CHANNELS = ["teres_major", "deltoid_anterior", "deltoid_middle", "deltoid_posterior",
                   "pectoralis_major", "biceps_brachii", "triceps_brachii", "brachioradialis"]


def test_default_mapping_by_name():
    m = actuator_mapping(["u1", "u2", "u3", "u4", "u5"], model_muscles("bio_arm"),
                         THESIS_CHANNELS)
    assert m == {"u1": "deltoid_anterior", "u2": "biceps_brachii", "u3": "brachioradialis",
                 "u4": "triceps_brachii", "u5": "teres_major"}
    # other spellings
    assert match_channel("deltoid", ["deltoid_medial", "anterior_deltoid"]) == "anterior_deltoid"
    assert match_channel("biceps", ["EMG 3 Biceps", "triceps"]) == "EMG 3 Biceps"
    assert match_channel("teres_major", ["pectoralis_major", "teres_minor"]) is None
    assert match_channel("deltoid", ["deltoid_medial", "deltoid_posterior"]) == "deltoid_medial"


def test_mapping_override():
    muscles = model_muscles("bio_arm")
    acts = list(muscles)
    m = actuator_mapping(acts, muscles, THESIS_CHANNELS,
                         "u1=deltoid_middle, teres_major=none")
    assert m["u1"] == "deltoid_middle" and m["u5"] is None and m["u2"] == "biceps_brachii"
    assert parse_mapping(["u1:a", "u2=b"]) == {"u1": "a", "u2": "b"}
    with pytest.raises(CompareError, match="no EMG channel 'deltoid_front'"):
        actuator_mapping(acts, muscles, THESIS_CHANNELS, {"u1": "deltoid_front"})
    with pytest.raises(CompareError, match="neither a predicted control"):
        actuator_mapping(acts, muscles, THESIS_CHANNELS, {"u9": "biceps_brachii"})
    with pytest.raises(CompareError, match="not ACTUATOR=CHANNEL"):
        parse_mapping("u1")


def test_the_main_jobs_difference_of_two_metrics_names_where_it_is():
    """arm-suite's live-vs-bags check: the largest difference and its place; a list of
    numbers or records shorter on one path is a difference (inf), text is not; NaN in both
    is equal."""
    from arm_compare.main_job import max_difference

    a = {"joints": {"q1": {"rms": 0.30}, "q2": {"rms": 0.5}}, "n": 1601, "w": ["x"],
         "t": [0.1, float("nan")]}
    b = {"joints": {"q1": {"rms": 0.25}, "q2": {"rms": 0.5}}, "n": 1601, "w": ["x", "y"],
         "t": [0.1, float("nan")]}
    d, where = max_difference(a, b)
    assert d == pytest.approx(0.05) and where == "joints.q1.rms"
    assert max_difference({**a, "n": 1581}, b) == (20.0, "n")
    assert max_difference({"t": [1.0, 2.0]}, {"t": [1.0]}) == (math.inf, "t (lengths 2 and 1)")
    assert max_difference(a, a)[0] == 0.0
