"""The subject's task from observed trials (arm_compare.subject): start and end postures,
start rates and durations of real trial bags (arm_mocap's writer) whose angles are known, the
problem file it writes, and its refusals."""
import numpy as np
import pytest
import yaml

from arm_compare import synthetic as syn
from arm_compare.bags import read_observed
from arm_compare.errors import CompareError
from arm_compare.subject import observations, subject_task, trial_bags

Q0, QF = np.array([-1.45, 0.25]), np.array([1.2, 0.15])


def _angles(shift, slope=0.0):
    # a known motion from Q0 + shift to QF + shift with a start rate of slope (rad per unit
    # normalised time) in q2 (a sine that vanishes at both ends)
    def f(tau):
        tau = np.asarray(tau, float)[..., None]
        s = tau ** 3 * (10 - 15 * tau + 6 * tau ** 2)
        return Q0 + shift + (QF - Q0) * s + np.array([0.0, slope]) * \
            np.sin(np.pi * tau) / np.pi
    return f


@pytest.fixture(scope="module")
def trials(tmp_path_factory):
    d = tmp_path_factory.mktemp("subject")
    shifts = [np.array([0.02, -0.01]), np.array([-0.02, 0.01]), np.array([0.0, 0.03])]
    times = [0.9, 1.0, 1.1]
    # pre=0: the recording starts with the movement, so its start rates are the motion's
    # (bag angles are held before the movement: a kink a centred fit would halve)
    paths = [syn.write_observed_bag(d, f"t{k}", performance_time=T, angles=_angles(s, 0.3),
                                    emg=False, pre=0.0)
             for k, (s, T) in enumerate(zip(shifts, times))]
    return [read_observed(p) for p in paths], shifts, times, d


def test_start_end_and_duration_are_the_trials(trials):
    obs, shifts, times, _ = trials
    task = subject_task(obs)
    mean_shift = np.mean(shifts, axis=0)
    # the written angles at the movement's start and end (interpolated between 80 Hz frames)
    assert np.allclose(task.start, Q0 + mean_shift, atol=2e-4)
    assert np.allclose(task.end, QF + mean_shift, atol=2e-4)
    assert task.duration == pytest.approx(np.mean(times), abs=1e-9)
    # q2's start rate: 0.3 rad per unit tau -> 0.3 / T rad/s, q1's zero (minimum jerk)
    rates = np.mean([0.3 / T for T in times])
    assert task.start_rate[1] == pytest.approx(rates, rel=0.05)
    assert abs(task.start_rate[0]) < 0.05      # the fit over 3 frames of a rising q1
    assert [t.name for t in task.trials] == ["t0", "t1", "t2"]
    assert task.without("t1").duration == pytest.approx(np.mean([0.9, 1.1]))
    with pytest.raises(CompareError, match="no trial 'nope'"):
        task.without("nope")


def test_problem_file_starts_and_ends_where_the_subject_did(trials):
    from arm_optimizer.definitions import load_definition

    obs, _, _, _ = trials
    task = subject_task(obs)
    spec = task.problem("bio_reach", duration_tolerance=0.05)
    d = load_definition(problem_yaml=yaml.safe_dump(spec), strict_bounds=True)
    prob = d.problem
    assert np.allclose(prob.x0[:2], task.start) and np.allclose(prob.x0[2:], task.start_rate)
    assert np.allclose(prob.terminal.posture, task.end)
    # the target is the hand where the mean end posture puts it, with the problem's body
    hand = prob.model.end_effector(task.end[None], prob.params)[0, :2]
    assert np.allclose(prob.terminal.target, hand)
    assert prob.time_bounds == pytest.approx((task.duration * 0.95, task.duration * 1.05))
    assert d.task == 1 and d.source["subject"]["trials"] == ["t0", "t1", "t2"]
    # bio_reach's other settings stay
    assert d.source["objective"] == load_definition("bio_reach").source["objective"]


def test_refusals(trials, tmp_path):
    obs, _, _, d = trials
    with pytest.raises(CompareError, match="not the trials'"):
        subject_task(obs).problem("arm26_reach")
    with pytest.raises(CompareError, match="no observed trials"):
        subject_task([])
    other = read_observed(syn.write_observed_bag(tmp_path, "lift", task=7, emg=False))
    with pytest.raises(CompareError, match="several tasks"):
        subject_task(obs + [other])
    with pytest.raises(CompareError, match="no such bag"):
        trial_bags([tmp_path / "missing"])


def test_observations_in_normalised_time(trials):
    obs, shifts, times, _ = trials
    o = observations(obs, points=51)
    assert o.q.shape == (3, 51, 2) and np.allclose(o.durations, times)
    f = _angles(shifts[0], 0.3)
    assert np.allclose(o.q[0], f(o.tau), atol=2e-3)


def test_trials_cut_on_the_models_hand(tmp_path):
    """model_cut: a trial's movement cut by the hand-speed rule on the model's hand moved by
    its angles, whatever the session's own cut; checked against the 5 % crossings of the
    hand speed of the written motion, worked on a 2 kHz grid."""
    from dataclasses import replace

    from arm_compare.subject import model_cut
    from arm_optimizer.definitions import builtin_spec
    from arm_optimizer.identification import model_hand

    hand = model_hand(builtin_spec("bio_reach"))
    T, pre = 0.9, 0.4
    f = _angles(np.zeros(2))
    tr = read_observed(syn.write_observed_bag(tmp_path, "m", performance_time=T,
                                              angles=f, emg=False, pre=pre, post=0.4))
    # the written motion's model-hand speed and where it crosses 5 % of its peak
    tau = np.linspace(0.0, 1.0, 2001)
    speed = np.linalg.norm(np.gradient(hand(f(tau)), tau * T, axis=0), axis=1)
    above = tau[speed >= 0.05 * speed.max()]
    t0 = tr.start
    want = (t0 + above[0] * T, t0 + above[-1] * T)
    cut = model_cut(tr, hand)
    assert cut.movement_source == "model_hand" and cut.name == tr.name
    frame = 1.0 / 80.0
    assert abs(cut.start - want[0]) <= 2 * frame and abs(cut.end - want[1]) <= 2 * frame
    # the session's own cut only says where to look: 50 ms either way, the same cut
    for d in (-0.05, 0.05):
        moved = model_cut(replace(tr, start=tr.start + d, end=tr.end - d), hand)
        assert (moved.start, moved.end) == (cut.start, cut.end)
    # a trial whose hand never moves has no movement to cut
    still = read_observed(syn.write_observed_bag(tmp_path, "still", angles=lambda tau: np.zeros(
        np.shape(tau) + (2,)) + Q0, emg=False))
    with pytest.raises(CompareError, match="still: the hand-speed rule finds no movement"):
        model_cut(still, hand)
