"""The costate (discrete adjoint) gradients are exact for the discretised problem."""
import numpy as np
import pytest

from arm_optimizer.batch_sqp import batch_sqp
from arm_optimizer.definitions import load_definition
from arm_optimizer.problem import ProblemError


def _central(f, y, h):
    return np.array([(f(y + h * e) - f(y - h * e)) / (2 * h) for e in np.eye(len(y))])


@pytest.fixture(scope="module")
def planar():
    return load_definition("planar_min_time", nodes=6).problem


@pytest.fixture(scope="module")
def bio():
    return load_definition("bio_reach", nodes=5).problem


def test_planar_gradient_matches_finite_differences(planar):
    rng = np.random.default_rng(0)
    y = rng.uniform(planar.lower, planar.upper)
    y[-1] = 1.1
    J, g = planar.cost_and_gradient(y)
    fd = _central(planar.cost, y, 1e-6)
    assert J > 0
    np.testing.assert_allclose(g, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


def test_bio_gradient_with_reaction_cost_and_elbow_limit(bio):
    """Terminal penalty, joint-reaction stress (eq. 4.26, listing form) and the elbow-limit
    path penalty (eq. 4.22) all contribute, and the gradient is right for all of them."""
    rng = np.random.default_rng(1)
    y = rng.uniform(0.0, 0.6, bio.n_vars)
    y[-1] = 0.45
    ev = bio.evaluate(y)
    assert ev.terms["joint_reaction"] > 0 and ev.path_violation > 0 and ev.terminal_violation > 0
    J, g = bio.cost_and_gradient(y)
    fd = _central(bio.cost, y, 1e-6)
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())


def test_batched_gradient_equals_one_by_one(planar):
    rng = np.random.default_rng(2)
    Y = rng.uniform(planar.lower, planar.upper, (5, planar.n_vars))
    J, G = planar.cost_and_gradient_batch(Y)
    for i in range(5):
        Ji, gi = planar.cost_and_gradient(Y[i])
        assert J[i] == pytest.approx(Ji, rel=1e-12)
        np.testing.assert_allclose(G[i], gi, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(planar.penalised_cost(Y), J, rtol=1e-12)


def test_terminal_jacobian_matches_finite_differences(planar):
    rng = np.random.default_rng(3)
    y = rng.uniform(planar.lower, planar.upper)
    S, dS = planar.terminal_and_jacobian(y)
    assert S.shape == (4,) and dS.shape == (4, planar.n_vars)
    fd = np.stack([(planar.terminal_and_jacobian(y + 1e-6 * e)[0]
                    - planar.terminal_and_jacobian(y - 1e-6 * e)[0]) / 2e-6
                   for e in np.eye(planar.n_vars)], axis=1)
    np.testing.assert_allclose(dS, fd, rtol=1e-6, atol=1e-7 * np.abs(fd).max())


def test_batch_sqp_decreases_every_individual_and_keeps_bounds(planar):
    rng = np.random.default_rng(4)
    Y = rng.uniform(planar.lower, planar.upper, (6, planar.n_vars))
    Y[:, -1] = rng.uniform(0.9, 1.3, 6)
    before = planar.penalised_cost(Y)
    assert np.all(before < 1e12)
    res = batch_sqp(planar, Y, max_iterations=5)
    assert np.all(res.cost <= before) and (res.cost < 0.5 * before).sum() >= 4
    assert np.all(res.Y >= planar.lower) and np.all(res.Y <= planar.upper)
    np.testing.assert_allclose(planar.penalised_cost(res.Y), res.cost, rtol=1e-12)
    assert res.gradient_evaluations >= 6


@pytest.mark.parametrize("kwargs, message", [
    ({"problem": "tripod"}, "unknown problem 'tripod'"),
    ({"problem_yaml": "name: x\nmodel: [unclosed"}, "bad problem YAML"),
    ({"problem": "planar_min_time", "population": 1}, "ga.population: must be >= 2, got 1"),
    ({"problem": "planar_min_time", "nodes": 1}, "nodes: must be >= 2"),
    ({"problem_yaml": "name: r\nmodel: planar_manipulator\ncontrols: {lower: 5, upper: -5}\n"
                      "terminal: {kind: end_effector, target: [0, 0.65]}"},
     r"controls \(line 3\): lower \(5\) must be below upper"),
    ({"problem": "planar_min_time", "weights": {"comfort": 1.0}}, "unknown objective weights"),
])
def test_bad_problems_are_problem_errors(kwargs, message):
    with pytest.raises(ProblemError, match=message):
        load_definition(**kwargs)


def test_gradient_with_activation_dynamics_matches_finite_differences():
    """bio_arm_3pt with activation dynamics: the state carries the activations, the
    controls are excitations; the costates run through da/dt's partials."""
    import yaml

    from arm_optimizer.definitions import PROBLEMS_DIR, build_problem

    spec = yaml.safe_load((PROBLEMS_DIR / "bio_reach.yaml").read_text())
    spec.update(name="bio_reach_3pt_activation", model="bio_arm_3pt", activation_dynamics=True,
                nodes=5, x0=list(spec["x0"]) + [0.0] * 5,
                controls={"lower": 0.0, "upper": 1.0, "resolution": 0.1})
    spec.pop("muscle_law")
    problem = build_problem(spec)
    assert problem.n_x == 9 and problem.n_u == 5
    rng = np.random.default_rng(7)
    y = rng.uniform(0.0, 1.0, problem.n_vars)
    y[-1] = 0.4
    ev = problem.evaluate(y)
    assert ev.terms["joint_reaction"] > 0 and ev.terminal_violation > 0
    J, g = problem.cost_and_gradient(y)
    fd = _central(problem.cost, y, 1e-6)
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())
