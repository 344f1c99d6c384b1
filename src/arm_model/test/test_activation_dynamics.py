"""First-order activation dynamics (arm_model.mechanics.activation) as extra states.

Ground truth: the closed-form step responses of the law without its smoothing (De Groote et
al. 2016 with a sharp switch between the time constants), integrated here by hand:
  rise (e = 1, a(0) = 0):  da/dt = (1 - a) / (tau_a (0.5 + 1.5 a))
                           -> t(a) = tau_a (-1.5 a - 2 ln(1 - a));
  fall (e = 0, a(0) = 1):  da/dt = -a (0.5 + 1.5 a) / tau_d
                           -> t(a) = 2 tau_d ln((0.5 + 1.5 a) / (2 a)).
The model is integrated by scipy's adaptive RK45 with the smoothing made sharp (b = 2000).
"""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from arm_model.errors import ModelError
from arm_model.model import load_builtin
from arm_model.simulate import simulate


@pytest.fixture(scope="module")
def models():
    return load_builtin("bio_arm_3pt", activation_dynamics=True), load_builtin("bio_arm_3pt")


def _rise(a, tau_a):
    return tau_a * (-1.5 * a - 2.0 * np.log(1.0 - a))


def _fall(a, tau_d):
    return 2.0 * tau_d * np.log((0.5 + 1.5 * a) / (2.0 * a))


def test_states_names_and_parameters(models):
    dyn, plain = models
    assert dyn.n_x == plain.n_x + 5 == 9 and dyn.n_u == plain.n_u == 5
    assert dyn.activation_states == [f"u{i}_activation" for i in range(1, 6)]
    values = dyn.parameter_values()
    assert (values["activation_time"], values["deactivation_time"],
            values["activation_smoothing"]) == (0.015, 0.060, 10.0)
    assert plain.activation_states == [] and "activation_time" not in plain.parameter_names


def test_step_responses_equal_the_closed_form(models):
    dyn, _ = models
    params = {"activation_smoothing": 2000.0, "activation_time": 0.012,
              "deactivation_time": 0.05}
    e = np.array([1.0, 1.0, 0.0, 0.0, 1.0])
    x0 = np.concatenate([[-1.5, 0.5, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0, 0.0]])
    sol = solve_ivp(lambda t, x: dyn.state_derivative(x[None], e[None], params)[0],
                    (0.0, 0.3), x0, method="RK45", rtol=1e-10, atol=1e-12, dense_output=True)
    assert sol.success
    t = np.linspace(0.0, 0.3, 30001)
    a = sol.sol(t)[4:]
    assert a.min() >= -1e-9 and a.max() <= 1 + 1e-9
    for level in (0.3, 0.6, 0.9):
        for i in (0, 1, 4):
            t_sim = np.interp(level, a[i], t)
            assert t_sim == pytest.approx(_rise(level, 0.012), rel=2e-3), (i, level)
    for level in (0.7, 0.4, 0.1):
        for i in (2, 3):
            t_sim = np.interp(level, a[i][::-1], t[::-1])
            assert t_sim == pytest.approx(_fall(level, 0.05), rel=2e-3), (i, level)


def test_mechanics_take_the_activation_states(models):
    dyn, plain = models
    rng = np.random.default_rng(5)
    q = rng.uniform([-1.7, 0.0], [1.3, 2.5], (40, 2))
    qd = rng.uniform(-3.0, 3.0, (40, 2))
    a, e = rng.uniform(0.0, 1.0, (40, 5)), rng.uniform(0.0, 1.0, (40, 5))
    x = np.hstack([q, qd, a])
    xdot = dyn.state_derivative(x, e)
    np.testing.assert_array_equal(xdot[:, :4], plain.state_derivative(x[:, :4], a))
    np.testing.assert_array_equal(dyn.muscle_state(x, e)["forces"],
                                  plain.muscle_state(x[:, :4], a)["forces"])
    np.testing.assert_array_equal(dyn.joint_reactions(x, e), plain.joint_reactions(x[:, :4], a))
    # rest where e = a, and the rates do not depend on the mechanics
    still = dyn.state_derivative(x, a)[:, 4:]
    assert np.abs(still).max() == 0.0
    moved = dyn.state_derivative(np.hstack([q[::-1], qd, a]), e)[:, 4:]
    np.testing.assert_array_equal(moved, xdot[:, 4:])


def test_exact_jacobians_against_central_differences(models):
    dyn, _ = models
    rng = np.random.default_rng(6)
    B = 30
    x = np.hstack([rng.uniform([-1.7, 0.0], [1.3, 2.5], (B, 2)), rng.uniform(-3, 3, (B, 2)),
                   rng.uniform(0.0, 1.0, (B, 5))])
    e = rng.uniform(0.0, 1.0, (B, 5))
    h = 1e-6
    f, A, Bu = dyn.jacobians(x, e)
    np.testing.assert_array_equal(f, dyn.state_derivative(x, e))
    I9, I5 = np.eye(9), np.eye(5)
    A_fd = np.stack([(dyn.state_derivative(x + h * I9[i], e)
                      - dyn.state_derivative(x - h * I9[i], e)) / (2 * h) for i in range(9)], 2)
    B_fd = np.stack([(dyn.state_derivative(x, e + h * I5[i])
                      - dyn.state_derivative(x, e - h * I5[i])) / (2 * h) for i in range(5)], 2)
    assert np.abs(A - A_fd).max() < 1e-6 * np.abs(A).max()
    assert np.abs(Bu - B_fd).max() < 1e-6 * np.abs(Bu).max()
    assert np.abs(Bu[:, :4, :]).max() == 0.0      # excitations act through a only
    R, dRdx, dRdu = dyn.joint_reaction_jacobians(x, e)
    R_fd = np.stack([(dyn.joint_reactions(x + h * I9[i], e)
                      - dyn.joint_reactions(x - h * I9[i], e)) / (2 * h) for i in range(9)], 3)
    assert np.abs(dRdx - R_fd).max() < 1e-6 * np.abs(dRdx).max()
    assert np.abs(dRdu).max() == 0.0
    pos, vel, dpos, dvel = dyn.end_effector_state(x)
    assert dpos.shape == dvel.shape == (B, 3, 9) and np.abs(dpos[:, :, 4:]).max() == 0.0


def test_simulate_carries_the_activations(models):
    dyn, _ = models
    x0 = np.concatenate([[-1.57, 0.3, 0.0, 0.0], np.zeros(5)])
    controls = np.tile([0.0, 1.0, 1.0, 0.0, 0.0], (11, 1))
    traj = simulate(dyn, x0, 0.2, controls, samples=41)
    assert traj.x.shape == (41, 9)
    a = traj.x[:, 4:]
    assert a[-1, 1] > 0.9 and a[-1, 2] > 0.9 and np.abs(a[:, [0, 3, 4]]).max() < 1e-12
    assert np.all(np.diff(a[:, 1]) >= 0)
    with pytest.raises(ModelError, match="x0 must have 9 values"):
        simulate(dyn, x0[:4], 0.2, controls)


def test_bad_activation_dynamics_are_named():
    with pytest.raises(ModelError, match="activation_dynamics: unknown keys \\['tau'\\]"):
        load_builtin("bio_arm_3pt", activation_dynamics={"tau": 0.01})
    with pytest.raises(ModelError, match="no muscles whose activation is a control"):
        load_builtin("planar_manipulator", activation_dynamics=True)
    with pytest.raises(ModelError, match="must be true or a mapping"):
        load_builtin("bio_arm", activation_dynamics="yes")


def test_casadi_backend_equals_numpy(models):
    """The CasADi functions of the model with activation dynamics (x = [q, q', a], the
    controls excitations) give the numpy code's state derivative, joint reactions and hand
    velocity, at random states with non-default time constants; the dynamics' Jacobian
    equals the numpy model's exact one."""
    import casadi as ca

    from arm_model.casadi_backend import casadi_model

    dyn, _ = models
    params = {"activation_time": 0.02, "deactivation_time": 0.07, "activation_smoothing": 25.0}
    p = dyn._pvec(params)
    cm = casadi_model(dyn)
    assert cm.n_x == dyn.n_x == 9
    rng = np.random.default_rng(12)
    B = 200
    x = np.hstack([rng.uniform(-1.5, 1.3, (B, 1)), rng.uniform(0.1, 2.5, (B, 1)),
                   rng.uniform(-3, 3, (B, 2)), rng.uniform(0, 1, (B, 5))])
    e = rng.uniform(0, 1, (B, 5))
    got = np.array(cm.dynamics.map(B)(x.T, e.T, p)).T
    np.testing.assert_allclose(got, dyn.state_derivative(x, e, params), rtol=1e-10, atol=1e-9)
    reactions = np.array(cm.reactions.map(B)(x.T, e.T, p)).T
    expected = dyn.joint_reactions(x, e, params).reshape(B, -1)
    np.testing.assert_allclose(reactions, expected, rtol=1e-9, atol=1e-7)
    _, vel = cm.end_effector.map(B)(x.T, p)
    np.testing.assert_allclose(np.array(vel).T, dyn.end_effector_state(x, params)[1],
                               rtol=1e-10, atol=1e-12)
    xs, us = ca.SX.sym("x", 9), ca.SX.sym("u", 5)
    J = ca.Function("J", [xs, us], [ca.jacobian(cm.dynamics(xs, us, p), xs),
                                    ca.jacobian(cm.dynamics(xs, us, p), us)])
    f, dfdx, dfdu = dyn.jacobians(x[:5], e[:5], params)
    for i in range(5):
        jx, ju = (np.array(v) for v in J(x[i], e[i]))
        np.testing.assert_allclose(jx, dfdx[i], rtol=1e-8, atol=1e-7)
        np.testing.assert_allclose(ju, dfdu[i], rtol=1e-8, atol=1e-7)
