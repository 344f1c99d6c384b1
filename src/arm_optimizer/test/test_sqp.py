"""The local SQP solver (thesis section 3.6.1, Lagrange-Newton / SQP) on small problems."""
import numpy as np
import pytest

from arm_optimizer.sqp import sqp_minimize
from arm_optimizer.problems.schaffer import SchafferF6


class Quadratic:
    """min (y0 - 2)^2 + (y1 - 1)^2 on [-1, 1.5]^2 subject to c(y) <= 0."""

    def __init__(self, constraint="linear"):
        self.n_vars = 2
        self.lower = np.array([-1.0, -1.0])
        self.upper = np.array([1.5, 1.5])
        self.resolution = np.array([0.01, 0.01])
        self.constraint = constraint
        self.calls = {"cost": 0, "grad": 0}
        self.points = []

    def cost(self, y):
        self.calls["cost"] += 1
        self.points.append(np.array(y))
        return float((y[0] - 2) ** 2 + (y[1] - 1) ** 2)

    def cost_and_gradient(self, y):
        self.calls["grad"] += 1
        self.points.append(np.array(y))
        return (float((y[0] - 2) ** 2 + (y[1] - 1) ** 2),
                np.array([2 * (y[0] - 2), 2 * (y[1] - 1)]))

    def penalised_cost(self, Y):
        Y = np.atleast_2d(Y)
        c = np.array([max(self.inequality(y).max(initial=0), 0) for y in Y])
        return (Y[:, 0] - 2) ** 2 + (Y[:, 1] - 1) ** 2 + 1e3 * c ** 2

    def inequality(self, y):
        if self.constraint == "linear":
            return np.array([y[0] + y[1] - 1.5])
        if self.constraint == "disc":
            return np.array([y[0] ** 2 + y[1] ** 2 - 1.0])
        return np.zeros(0)

    def inequality_jacobian(self, y):
        if self.constraint == "linear":
            return np.array([[1.0, 1.0]])
        if self.constraint == "disc":
            return np.array([[2 * y[0], 2 * y[1]]])
        return np.zeros((0, 2))


def test_linear_inequality_and_bounds_to_completion():
    p = Quadratic("linear")
    r = sqp_minimize(p, np.array([-0.9, -0.9]), max_iterations=100, ftol=1e-12)
    assert r.success, r.message
    assert np.allclose(r.x, [1.25, 0.25], atol=1e-6)
    assert r.max_violation <= 1e-8
    assert r.cost == pytest.approx(2 * 0.75 ** 2, rel=1e-6)
    assert np.all(r.x >= p.lower) and np.all(r.x <= p.upper)
    # every point the solver asked for was inside the bounds
    pts = np.array(p.points)
    assert np.all(pts >= p.lower - 1e-15) and np.all(pts <= p.upper + 1e-15)
    assert r.n_cost_evals >= r.iterations and r.n_grad_evals >= 1


def test_nonlinear_inequality_active_and_bound_active():
    r = sqp_minimize(Quadratic("disc"), np.array([0.0, 0.0]), max_iterations=100, ftol=1e-12)
    assert np.allclose(r.x, np.array([2.0, 1.0]) / np.sqrt(5.0), atol=1e-5)
    assert r.max_violation <= 1e-8
    r = sqp_minimize(Quadratic("none"), np.array([0.0, 0.0]), max_iterations=100, ftol=1e-12)
    assert np.allclose(r.x, [1.5, 1.0], atol=1e-7)   # the bound y0 <= 1.5 is active


def test_start_outside_the_bounds_is_clipped():
    p = Quadratic("linear")
    r = sqp_minimize(p, np.array([10.0, -10.0]), max_iterations=100, ftol=1e-12)
    assert np.allclose(p.points[0], [1.5, -1.0])
    assert np.allclose(r.x, [1.25, 0.25], atol=1e-6)


def test_step_limit_is_the_life_of_an_individual():
    p = SchafferF6(2)
    y0 = np.array([37.0, -52.0])
    for n in (1, 2, 5):
        r = sqp_minimize(p, y0, max_iterations=n, ftol=1e-12)
        assert r.iterations <= n
        assert r.cost <= p.cost(y0)
        assert r.n_cost_evals >= r.iterations + 1 and r.n_grad_evals >= r.iterations
    full = sqp_minimize(p, np.array([0.9, -0.7]), max_iterations=200, ftol=1e-14)
    assert full.success and full.cost < 1e-10


def test_counts_without_a_cost_method():
    class GradOnly(Quadratic):
        cost = None

    p = GradOnly("linear")
    r = sqp_minimize(p, np.array([0.0, 0.0]), max_iterations=50, ftol=1e-12)
    assert np.allclose(r.x, [1.25, 0.25], atol=1e-6)
    assert r.n_cost_evals == r.n_grad_evals == p.calls["grad"]


def test_model_failure_returns_the_best_point_seen():
    class Fails(Quadratic):
        def cost_and_gradient(self, y):
            if self.calls["grad"] >= 3:
                raise RuntimeError("simulation blew up")
            return super().cost_and_gradient(y)

    p = Fails("linear")
    y0 = np.array([-0.9, -0.9])
    r = sqp_minimize(p, y0, max_iterations=50)
    assert not r.success and "failed" in r.message and "blew up" in r.message
    assert np.isfinite(r.cost) and r.cost < p.cost(y0)
    assert r.max_violation <= 1e-8


def test_non_finite_cost_stops_with_the_best_point():
    class NaNs(Quadratic):
        def cost(self, y):
            c = super().cost(y)
            return float("nan") if self.calls["cost"] > 2 else c

    p = NaNs("none")
    y0 = np.array([-1.0, -1.0])
    r = sqp_minimize(p, y0, max_iterations=50)
    assert not r.success and "non-finite" in r.message
    assert np.isfinite(r.cost) and r.cost <= Quadratic("none").cost(y0)


def test_callback_can_stop_the_run():
    p = SchafferF6(2)
    its = []

    def cb(x, f, it):
        its.append(it)
        return False if it == 2 else None

    r = sqp_minimize(p, np.array([0.9, -0.7]), max_iterations=200, ftol=1e-14, callback=cb)
    assert r.stopped and its == [1, 2] and r.iterations == 2
    assert r.cost <= p.cost(np.array([0.9, -0.7]))
