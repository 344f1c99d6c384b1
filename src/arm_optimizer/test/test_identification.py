"""Inverse optimal control (arm_optimizer.identification): the weights-as-parameters NLP
is the weighted problem's, and weights a motion was generated with are recovered from it.

Ground truth: the generator's weights (the motion is the forward solution at those weights,
on a finer grid than the identification's, with seeded angle noise), not what the
identification says of them."""
import numpy as np
import pytest
import yaml

from arm_optimizer.definitions import builtin_spec, load_definition
from arm_optimizer.errors import ProblemError
from arm_optimizer.identification import (Observations, criteria_problem, fit, forward,
                                          identify, reference_scales, simplex_moves,
                                          weighted_spec)
from arm_optimizer.transcription import transcribe

CRITERIA = ["final_time", "effort", "torque_change"]


def planar_spec():
    """planar_min_time to a target state (the arm stretched along y, at rest) with the
    joints bounded: one motion per criterion, not one per number of turns of a joint."""
    spec = builtin_spec("planar_min_time")
    spec["terminal"] = {"kind": "state", "target": [np.pi / 2, 0.0, 0.0, 0.0],
                        "weight": 1000.0}
    spec["path_constraints"] = [{"coordinate": "q1", "lower": -0.5, "upper": 2.0},
                                {"coordinate": "q2", "lower": -2.5, "upper": 2.5}]
    return spec


@pytest.fixture(scope="module")
def planar():
    spec = planar_spec()
    basis, base = criteria_problem(spec, CRITERIA)
    scales, w_ref = reference_scales(basis, base)
    return spec, basis, scales, w_ref


def test_weights_as_parameters_is_the_weighted_problem(planar):
    spec, basis, scales, w_ref = planar
    theta = np.array([0.2, 0.5, 0.3])
    para = transcribe(basis, weights_as_parameters=True)
    weighted = load_definition(problem_yaml=yaml.safe_dump(
        weighted_spec(spec, CRITERIA, theta, scales))).problem
    plain = transcribe(weighted)
    rng = np.random.default_rng(3)
    for w in (w_ref, w_ref + 0.05 * rng.standard_normal(w_ref.size)):
        a = float(para.objective_function(w, theta / scales))
        b = float(plain.objective_function(w))
        assert a == pytest.approx(b, rel=1e-12)
    # at the base problem's optimum every normalised criterion is 1
    from arm_optimizer.identification import WeightedProblem

    raw = WeightedProblem(basis, scales, compiled=False).terms(w_ref)
    assert [raw[c] / s for c, s in zip(CRITERIA, scales)] == pytest.approx([1, 1, 1])


def test_simplex_moves_stay_on_the_simplex():
    moves = simplex_moves([0.5, 0.5, 0.0], 0.25)
    assert len(moves) == 4          # from 0 and 1 to each other and to 2; none from 2
    for m in moves:
        assert m.min() >= 0 and m.sum() == pytest.approx(1.0)
    assert any(np.allclose(m, [0.25, 0.5, 0.25]) for m in moves)


def test_known_weights_are_recovered(planar):
    spec, basis, scales, _ = planar
    true = np.array([0.5, 0.3, 0.2])
    # the generator: the forward solution at the true weights on a grid twice as fine
    r, _ = forward(spec, CRITERIA, true, scales, steps_per_interval=4, compiled=True)
    assert r.success and r.violation < 1e-8
    tau = np.linspace(0, 1, 101)
    q = np.column_stack([np.interp(tau, r.tau, r.q[:, j]) for j in range(2)])
    rng = np.random.default_rng(7)
    trials = q[None] + np.radians(0.2) * rng.standard_normal((3, 101, 2))
    obs = Observations(tau, trials, [r.final_time] * 3, ["a", "b", "c"], ["q1", "q2"])
    seen = []
    res = identify(spec, obs, CRITERIA, scales=scales, steps_per_interval=2,
                   callback=seen.append)
    err = np.abs(np.array(res.weights) - true).sum()
    assert err <= 0.05, (res.weights, true)
    assert max(res.fit.rms_deg) <= 1.0
    assert abs(res.fit.duration_error) <= 0.01
    assert res.inner_success
    # the search reported every outer iteration, and its loss never rose
    assert len(seen) == res.iterations >= 2
    losses = [s["loss"] for s in seen]
    assert all(b <= a + 1e-12 for a, b in zip(losses, losses[1:]))
    # the identified motion is the forward solution at the identified weights
    again, _ = forward(spec, CRITERIA, res.weights, scales, steps_per_interval=2, w0=res.w)
    assert fit(again.tau, again.q, again.final_time, obs).loss == \
        pytest.approx(res.fit.loss, rel=1e-4)


def test_bad_requests_are_named(planar):
    spec, _, scales, _ = planar
    obs = Observations(np.linspace(0, 1, 5), np.zeros((1, 5, 2)), [1.0], ["a"], ["q1", "q2"])
    with pytest.raises(ProblemError, match="unknown criterion 'speed'"):
        identify(spec, obs, ["final_time", "speed"], scales=scales)
    with pytest.raises(ProblemError, match="two or more"):
        identify(spec, obs, ["final_time"], scales=scales[:1])
    with pytest.raises(ProblemError, match="needs its settings"):
        criteria_problem(spec, ["final_time", "joint_reaction"])
    with pytest.raises(ProblemError, match="start"):
        identify(spec, obs, CRITERIA, scales=scales, start=[0.5, 0.6, 0.1])
    with pytest.raises(ProblemError, match="durations"):
        Observations(np.linspace(0, 1, 5), np.zeros((2, 5, 2)), [1.0], ["a", "b"], ["q"])


def test_the_same_identification_on_a_dask_scheduler(planar):
    """The inner solves on a Dask cluster given by its scheduler address (a loopback
    LocalCluster here, as a real cluster's address would be given): the same weights as on
    one process (the search is deterministic)."""
    from dask.distributed import LocalCluster

    from arm_optimizer.executors import make_executor

    spec, basis, scales, _ = planar
    r, _ = forward(spec, CRITERIA, [0.4, 0.4, 0.2], scales, steps_per_interval=2)
    tau = np.linspace(0, 1, 51)
    q = np.column_stack([np.interp(tau, r.tau, r.q[:, j]) for j in range(2)])
    obs = Observations(tau, q[None], [r.final_time], ["a"], ["q1", "q2"])
    kw = dict(scales=scales, steps_per_interval=2, min_step=0.05, refine=False)
    serial = identify(spec, obs, CRITERIA, **kw)
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           host="127.0.0.1", dashboard_address=None)
    try:
        with make_executor(cluster.scheduler_address) as ex:
            assert ex.parallelism == 2
            on_dask = identify(spec, obs, CRITERIA, executor=ex, **kw)
    finally:
        cluster.close()
    assert on_dask.weights == pytest.approx(serial.weights, abs=1e-12)
    assert on_dask.fit.loss == pytest.approx(serial.fit.loss, rel=1e-9)


def test_bootstrap_gives_the_weights_spread(planar):
    """Resampling the trials (seeded) re-identifies from the result: one weight vector per
    resample on the simplex, their spread per criterion, the same with the same seed."""
    spec, basis, scales, _ = planar
    r, _ = forward(spec, CRITERIA, [0.4, 0.4, 0.2], scales, steps_per_interval=2)
    tau = np.linspace(0, 1, 51)
    q = np.column_stack([np.interp(tau, r.tau, r.q[:, j]) for j in range(2)])
    rng = np.random.default_rng(2)
    trials = q[None] + np.radians(1.0) * rng.standard_normal((4, 51, 2))
    obs = Observations(tau, trials, [r.final_time] * 4, list("abcd"), ["q1", "q2"])
    kw = dict(scales=scales, steps_per_interval=2, min_step=0.05, refine=False,
              bootstrap=2, seed=11)
    a = identify(spec, obs, CRITERIA, **kw)
    assert len(a.bootstrap) == 2
    for w in a.bootstrap:
        assert min(w) >= 0 and sum(w) == pytest.approx(1.0)
    assert len(a.spread()) == 3 and all(np.isfinite(a.spread()))
    b = identify(spec, obs, CRITERIA, **kw)
    assert b.bootstrap == a.bootstrap


def test_trials_predicted_from_their_own_tasks():
    """Trials whose starts and ends differ, each generated at the true weights from its own
    task (on a finer grid): fitted trial by trial (Observations.tasks) the weights come back
    and every trial is refitted within 1 deg, by its own prediction."""
    spec = planar_spec()
    spec["terminal"] = {"kind": "end_effector", "target_posture": [1.2, 0.8],
                        "weight": 1000.0}
    basis, base = criteria_problem(spec, CRITERIA)
    scales, _ = reference_scales(basis, base)
    true = np.array([0.5, 0.3, 0.2])
    tau = np.linspace(0, 1, 101)
    tasks, qs, durations = [], [], []
    for dq0, dq1 in ((-0.1, 0.05), (0.0, 0.0), (0.1, -0.05)):
        own = dict(spec, x0=[dq0, 0.1 + dq0, 0.0, 0.0],
                   terminal=dict(spec["terminal"], target_posture=[1.2 + dq1, 0.8 - dq1]))
        r, _ = forward(own, CRITERIA, true, scales, steps_per_interval=4)
        assert r.success and r.violation < 1e-8
        qs.append(np.column_stack([np.interp(tau, r.tau, r.q[:, j]) for j in range(2)]))
        durations.append(r.final_time)
        tasks.append((own["x0"], own["terminal"]["target_posture"]))
    obs = Observations(tau, np.stack(qs), durations, ["a", "b", "c"], ["q1", "q2"],
                       tasks=tasks)
    res = identify(spec, obs, CRITERIA, scales=scales, steps_per_interval=2, min_step=0.02)
    assert np.abs(np.array(res.weights) - true).sum() <= 0.05, res.weights
    assert [row["trial"] for row in res.trials] == ["a", "b", "c"]
    for row in res.trials:
        assert max(row["rms_deg"]) <= 1.0, row
        assert abs(row["duration"] / row["observed_duration"] - 1) <= 0.01, row
    assert len(res.trial_w) == 3
    # a bad task is named
    with pytest.raises(ProblemError, match="one task"):
        Observations(tau, np.stack(qs), durations, ["a", "b", "c"], ["q1", "q2"],
                     tasks=tasks[:2])


def test_one_compiled_library_serves_every_task():
    """The parametric NLP of two tasks (other start, other target) is the same expression
    graph: the compile cache (local_ipopt.compiled_nlp, keyed by it) builds one library for
    a subject's every trial and leave-one-out fold, not one per task."""
    import casadi as ca

    a = planar_spec()
    a["terminal"] = {"kind": "end_effector", "target_posture": [1.2, 0.8], "weight": 1000.0}
    b = dict(a, x0=[0.1, 0.2, 0.0, 0.0],
             terminal=dict(a["terminal"], target_posture=[1.0, 0.9]))
    graphs = []
    for spec in (a, b):
        basis, _ = criteria_problem(spec, CRITERIA)
        t = transcribe(basis, weights_as_parameters=True)
        graphs.append(ca.Function("k", [t.nlp["x"], t.nlp["p"]],
                                  [t.nlp["f"], t.nlp["g"]]).serialize())
        # the target is the parameter's, not a constant: S at the target's own hand is 0
        assert t.target_values.size == 2
    assert graphs[0] == graphs[1]


def test_a_trained_motion_moved_onto_another_task():
    """WeightedProblem.transplant: a motion of one task as a start for another, its ends
    moved to the other's start and end posture, its shape kept (the change is linear in
    normalised time), its duration the motion's."""
    from arm_optimizer.identification import WeightedProblem

    spec = planar_spec()
    spec["terminal"] = {"kind": "end_effector", "target_posture": [1.2, 0.8],
                        "weight": 1000.0}
    basis, _ = criteria_problem(spec, CRITERIA)
    wp = WeightedProblem(basis, np.ones(3), steps_per_interval=2, compiled=False)
    tau = np.linspace(0, 1, 201)
    q = np.column_stack([0.3 + 0.9 * tau + 0.4 * np.sin(np.pi * tau),
                         0.5 - 0.7 * np.sin(2 * np.pi * tau) ** 2])
    x0, end = np.array([-0.2, 0.4, 0.0, 0.0]), np.array([1.0, 0.6])
    t, _ = wp.nlp()
    for task, (s, e) in (((x0, end), (x0[:2], end)), ((None, None), (basis.x0[:2], [1.2, 0.8]))):
        w = wp.transplant(tau, q, 0.8, *task)
        X, _, T = t.split(w)
        assert T == pytest.approx(0.8)
        assert np.allclose(X[0, :2], s, atol=1e-12) and np.allclose(X[-1, :2], e, atol=1e-12)
        # the change from the motion at the NLP's nodes: a line in tau
        change = X[:, :2] - np.column_stack([np.interp(t.tau, tau, q[:, j]) for j in range(2)])
        line = np.outer(1 - t.tau, change[0]) + np.outer(t.tau, change[-1])
        assert np.allclose(change, line, atol=1e-9)
