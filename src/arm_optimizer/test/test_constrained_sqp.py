"""The SQP with explicit terminal conditions: its QP subproblem, its gradients, the joint-space
restatement of an end-effector target, and convergence on the planar manoeuvre."""
import copy

import numpy as np
import pytest
from scipy.optimize import minimize

from arm_optimizer.constrained_sqp import box_equality_qp, constrained_sqp
from arm_optimizer.definitions import load_definition


def _central(f, y, h):
    return np.array([(f(y + h * e) - f(y - h * e)) / (2 * h) for e in np.eye(len(y))]).T


@pytest.fixture(scope="module")
def planar():
    return load_definition("planar_min_time", nodes=6).problem


def test_box_equality_qp_meets_its_kkt_conditions_with_active_bounds():
    rng = np.random.default_rng(0)
    R, n, k = 6, 12, 3
    M = rng.normal(size=(R, n, n))
    B = np.einsum("rij,rkj->rik", M, M) + 0.1 * np.eye(n)
    g = 5 * rng.normal(size=(R, n))                    # strong pulls: many bounds active
    A = rng.normal(size=(R, k, n))
    lower = -rng.uniform(0, 1, size=(R, n))
    d_feasible = lower + rng.uniform(0.2, 0.8, size=(R, n))
    b = np.einsum("rkn,rn->rk", A, d_feasible)         # a feasible point exists
    d, lam, ok = box_equality_qp(B, g, A, b, lower)
    assert ok.all()
    upper = lower + 1
    assert np.all(d >= lower - 1e-9) and np.all(d <= upper + 1e-9)
    np.testing.assert_allclose(np.einsum("rkn,rn->rk", A, d), b, atol=1e-8)
    # stationarity: the bound multipliers B d + g + A^T lambda are >= 0 at the lower bound,
    # <= 0 at the upper bound and zero in between
    mult = np.einsum("rij,rj->ri", B, d) + g + np.einsum("rk,rkn->rn", lam, A)
    at_lo, at_hi = d <= lower + 1e-7, d >= upper - 1e-7
    assert (at_lo | at_hi).sum() >= R                  # the test exercises active bounds
    assert np.all(mult[at_lo] >= -1e-6) and np.all(mult[at_hi] <= 1e-6)
    assert np.abs(mult[~at_lo & ~at_hi]).max() < 1e-6
    # and it is the minimum: scipy's SLSQP on one of them agrees
    r = 0
    ref = minimize(lambda x: 0.5 * x @ B[r] @ x + g[r] @ x, np.clip(d_feasible[r], lower[r],
                                                                   upper[r]),
                   jac=lambda x: B[r] @ x + g[r], method="SLSQP",
                   bounds=list(zip(lower[r], upper[r])),
                   constraints=[{"type": "eq", "fun": lambda x: A[r] @ x - b[r],
                                 "jac": lambda x: A[r]}], options={"ftol": 1e-14})
    assert 0.5 * d[r] @ B[r] @ d[r] + g[r] @ d[r] <= ref.fun + 1e-7


def test_objective_and_terminal_jacobians_match_finite_differences(planar):
    rng = np.random.default_rng(4)
    y = rng.uniform(planar.lower, planar.upper)
    y[-1] = 1.2
    posture = np.array([[np.pi / 2, -2 * np.pi]])
    for post in (None, posture):
        f, g, S, A = planar.objective_terminal_gradients(y[None], posture=post)

        def fS(v):
            fv, Sv = planar.objective_and_terminal(v[None], posture=post)
            return np.concatenate([fv, Sv[0]])

        fd = _central(fS, y, 1e-6)
        assert f[0] == pytest.approx(fS(y)[0], rel=1e-12)
        np.testing.assert_allclose(g[0], fd[0], rtol=1e-6, atol=1e-7 * np.abs(fd[0]).max())
        np.testing.assert_allclose(A[0], fd[1:], rtol=1e-5, atol=1e-6 * np.abs(fd[1:]).max())
    # the joint-space form is (q - q*, q') at the final state
    U, p = planar.unpack(y[None])
    xf = planar._forward(U, p)[0][0, -1]
    _, S = planar.objective_and_terminal(y[None], posture=posture)
    np.testing.assert_allclose(S[0], np.concatenate([xf[:2] - posture[0], xf[2:]]))


def test_rest_in_joints_is_the_joint_rates_and_the_thesis_form_the_hand_velocity(planar):
    """At the stretched target a zero hand velocity (eq. 4.6) does not stop the arm."""
    rng = np.random.default_rng(5)
    y = rng.uniform(planar.lower, planar.upper)
    U, p = planar.unpack(y[None])
    xf = planar._forward(U, p)[0][:, -1]
    S_joints, _ = planar._terminal(xf)
    np.testing.assert_allclose(S_joints[0, 2:], xf[0, 2:])
    thesis = copy.copy(planar)
    thesis.terminal = copy.copy(planar.terminal)
    thesis.terminal.rest = "end_effector"
    l1, l2 = 0.4, 0.25
    whip = np.array([[np.pi / 2, 0.0, 1.0, -(l1 + l2) / l2]])   # rates along the null space
    S_hand, _ = thesis._terminal(whip)
    S_rest, _ = planar._terminal(whip)
    assert np.abs(S_hand).max() < 1e-12                      # "at rest" by eq. 4.6
    assert np.abs(S_rest[0, 2:]).max() > 1.0                 # but the joints are moving


def test_final_postures_are_the_branches_of_the_stretched_target(planar):
    rng = np.random.default_rng(6)
    Y = rng.uniform(planar.lower, planar.upper, (20, planar.n_vars))
    q = planar.final_postures(Y)
    U, p = planar.unpack(Y)
    xf = planar._forward(U, p)[0][:, -1]
    pos = planar.model.end_effector_state(np.hstack([q, 0 * q]))[0][:, :2]
    np.testing.assert_allclose(pos, np.tile(planar.terminal.target, (20, 1)), atol=1e-9)
    # the stretched arm along y: q1 = pi/2 + 2 pi a, q2 = 2 pi b, near where each design ends
    np.testing.assert_allclose(np.cos(q[:, 0]), 0.0, atol=1e-6)
    np.testing.assert_allclose(np.sin(q[:, 0]), 1.0, atol=1e-9)
    np.testing.assert_allclose(np.cos(q[:, 1]), 1.0, atol=1e-9)
    wrapped = (q[:, 1] - xf[:, 1] + np.pi) % (2 * np.pi) - np.pi
    assert np.all(np.abs(wrapped) <= np.pi + 1e-9)


def test_constrained_sqp_meets_the_terminal_conditions_and_lowers_the_final_time():
    """From designs that miss the target, a batch of SQP runs ends on the target at rest with
    final times no longer than the shortest feasible start it found."""
    problem = load_definition("planar_min_time", nodes=11).problem
    rng = np.random.default_rng(7)
    Y = rng.uniform(problem.lower, problem.upper, (4, problem.n_vars))
    Y[:, -1] = 1.5
    f0, S0 = problem.objective_and_terminal(Y)
    assert np.linalg.norm(S0, axis=1).min() > 1e-2
    r = constrained_sqp(problem, Y, max_iterations=150)
    assert np.all(r.Y >= problem.lower) and np.all(r.Y <= problem.upper)
    _, S = problem.objective_and_terminal(r.Y)
    met = np.linalg.norm(S, axis=1) < 1e-6
    assert met.sum() >= 3, np.linalg.norm(S, axis=1)
    assert r.converged.sum() >= 1
    # a shorter feasible manoeuvre than the slowest start allows
    assert r.Y[met, -1].min() < 1.5


@pytest.mark.parametrize("key, value", [("life", "bogus"), ("finish", "newton")])
def test_unknown_life_or_finish_is_a_problem_error(key, value):
    from arm_optimizer.problem import ProblemError

    with pytest.raises(ProblemError, match=f"sqp.{key}: must be one of"):
        load_definition("planar_min_time", settings={key: value})


def test_the_planar_solve_reaches_the_counter_revolution_optimum_on_few_nodes():
    """The whole solve (GA-SQP with constrained lives, then the finish) on an 11-node planar
    manoeuvre: the terminal conditions met to 1e-8 and the elbow revolved (q2 ends at -2 pi)."""
    from arm_optimizer.solver import solve

    d = load_definition("planar_min_time", nodes=11, seed=3,
                        settings={"population": 16, "max_generations": 4})
    r = solve(d)
    assert r.terminal_violation < 1e-8
    assert r.evaluation.x[-1, 1] == pytest.approx(-2 * np.pi, abs=1e-6)
    assert r.final_time < 1.0
