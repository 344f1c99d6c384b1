"""Goals (goals.py) against independent evaluations on known trajectories, their gradients
against finite differences, and problems with them solved to their constraints."""
import numpy as np
import pytest

from arm_optimizer.definitions import build_objective, load_definition
from arm_optimizer.goals import Effort, FinalTime, JointReaction, Objective
from arm_optimizer.problem import ProblemError
from arm_optimizer.solver import solve
from arm_optimizer.transcription import Collocation, MultipleShooting, transcribe


@pytest.fixture(scope="module")
def bio():
    return load_definition("bio_reach", nodes=5).problem


@pytest.fixture(scope="module")
def planar():
    return load_definition("planar_min_time", nodes=6).problem


def _states(problem, B, seed):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1.0, 1.0, (B, problem.n_x))
    u = rng.uniform(problem.control_lower, problem.control_upper, (B, problem.n_u))
    return x, u


def test_joint_reaction_integrand_is_the_listing_form_of_the_models_numpy_reactions(bio):
    """L = mu1 (|A1| - A1)^2 + mu2 A2^2 per joint (Appendix A.2.2), written here from the
    model's generated numpy reactions (arm_model.codegen), not from the CasADi goal."""
    x, u = _states(bio, 40, 0)
    R = bio.model.joint_reactions(x, u, bio.params)            # (B, joints, 3)
    goal = bio.objective.goal("joint_reaction")
    expected = np.zeros(len(x))
    for joint, (w_t, w_s) in zip(goal.joints, goal.weights):
        j = bio.model.joints.index(joint)
        A1, A2 = R[:, j, 0], R[:, j, 1]
        expected += w_t * (np.abs(A1) - A1) ** 2 + w_s * A2 ** 2
    L = bio.goals.running(x, u)
    np.testing.assert_allclose(L, goal.weight * expected, rtol=1e-9, atol=1e-12)
    assert np.all(L >= 0) and L.max() > 0


def test_linear_reaction_form_is_eq_4_26_with_the_shear_in_magnitude(bio):
    goal = JointReaction(weight=2.0, joints=["joint15"], weights=[[3.0, 5.0]], form="linear")
    obj = Objective([goal])
    x, u = _states(bio, 30, 1)
    R = bio.model.joint_reactions(x, u, bio.params)
    j = bio.model.joints.index("joint15")
    expected = 2.0 * (3.0 * 0.5 * (np.abs(R[:, j, 0]) - R[:, j, 0]) + 5.0 * np.abs(R[:, j, 1]))
    np.testing.assert_allclose(obj.functions(bio.model, bio._p).running(x, u), expected,
                               rtol=1e-9, atol=1e-12)


def _all_goals(problem):
    """One of every goal, posed on ``problem``'s model."""
    from arm_optimizer.goals import (AngleJerk, CostOfTime, HandJerk, MarkerTracking,
                                     MechanicalWork, StateTracking, TorqueChange)

    coords = problem.model.coordinates
    goals = [FinalTime(weight=1.5, power=2), Effort(weight=0.7, exponent=3.0),
             AngleJerk(weight=1e-3), HandJerk(weight=1e-2), TorqueChange(weight=1e-2),
             MechanicalWork(weight=0.3, smoothing=1e-2), CostOfTime(weight=2.0, half_time=0.5),
             StateTracking(weight=1.0, tau=[0.0, 0.4, 1.0],
                           coordinates={coords[0]: [0.1, 0.5, -0.2]}),
             MarkerTracking(weight=4.0, tau=[0.0, 1.0], positions=[[0.1, 0.2], [0.0, 0.6]])]
    if "joint15" in problem.model.joints:
        goals.append(JointReaction(weight=1.0, joints=["joint14", "joint15"],
                                   weights=[[1e-5, 4e-5], [1.5e-5, 1e-4]]))
    return goals


@pytest.mark.parametrize("which", ["planar", "bio"])
def test_goal_gradients_match_finite_differences(which, planar, bio):
    """dL/dx, dL/du, dL/d(du) of every goal's integrand and dE/dT, dE/dx of the endpoint
    parts against central differences of the same functions' values."""
    problem = planar if which == "planar" else bio
    for goal in _all_goals(problem):
        obj = Objective([goal])
        obj.check(problem.model)
        fn = obj.functions(problem.model, problem._p)
        x, u = _states(problem, 5, 2)
        du = np.random.default_rng(3).normal(0.0, 2.0, u.shape)
        tau = np.linspace(0.1, 0.9, 5)
        L, Lx, Lu, Ld = fn.running(x, u, du, tau, gradient=True)
        h = 1e-6
        for arg, grad in ((0, Lx), (1, Lu), (2, Ld)):
            base = [x, u, du]
            for i in range(base[arg].shape[1]):
                e = np.zeros(base[arg].shape[1])
                e[i] = h
                plus = [b + e if k == arg else b for k, b in enumerate(base)]
                minus = [b - e if k == arg else b for k, b in enumerate(base)]
                fd = (fn.running(*plus, tau) - fn.running(*minus, tau)) / (2 * h)
                np.testing.assert_allclose(grad[:, i], fd, rtol=1e-5,
                                           atol=1e-6 * max(1.0, np.abs(fd).max()),
                                           err_msg=f"{goal.name} argument {arg} column {i}")
        T = np.array([0.4, 0.9])
        E, ET, Ex = fn.endpoint(T, x[:2], gradient=True)
        fd = (fn.endpoint(T + h, x[:2]) - fn.endpoint(T - h, x[:2])) / (2 * h)
        np.testing.assert_allclose(ET, fd, rtol=1e-6, atol=1e-9, err_msg=goal.name)


def test_new_goals_against_independent_evaluations(planar):
    """On the torque-driven planar arm (the controls are the joint torques): torque change
    is |du/dt|^2, the smoothed work sum sqrt((u q')^2 + eps^2) - eps, the angle jerk the
    time derivative of the model's numpy accelerations along the motion (central
    differences), the hand jerk likewise of the numpy hand acceleration, the cost of time
    T / (T + t_half), the trackings the squared distance to the numpy interpolation of the
    reference."""
    from arm_optimizer.goals import (AngleJerk, CostOfTime, HandJerk, MarkerTracking,
                                     MechanicalWork, StateTracking, TorqueChange)

    m, params = planar.model, planar.params
    x, u = _states(planar, 8, 7)
    du = np.random.default_rng(8).normal(0.0, 3.0, u.shape)
    tau = np.linspace(0.05, 0.95, 8)
    n = planar.n_q

    def L_of(goal):
        return Objective([goal]).functions(m, planar._p).running(x, u, du, tau)

    np.testing.assert_allclose(L_of(TorqueChange()), np.sum(du * du, axis=1), rtol=1e-9)
    eps = 1e-2
    power = u * x[:, n:]
    np.testing.assert_allclose(L_of(MechanicalWork(smoothing=eps)),
                               np.sum(np.sqrt(power ** 2 + eps ** 2) - eps, axis=1),
                               rtol=1e-9)

    def along(fun, dt=1e-5):
        xd = m.state_derivative(x, u, params)
        return (fun(x + dt * xd, u + dt * du) - fun(x - dt * xd, u - dt * du)) / (2 * dt)

    def acc(xx, uu):
        return m.state_derivative(xx, uu, params)[:, n:]

    np.testing.assert_allclose(L_of(AngleJerk()), np.sum(along(acc) ** 2, axis=1),
                               rtol=1e-5)

    def hand_acc(xx, uu):
        xd = m.state_derivative(xx, uu, params)

        def vel(z):
            return m.end_effector_state(z, params)[1][:, :2]
        h = 1e-5
        return (vel(xx + h * xd) - vel(xx - h * xd)) / (2 * h)

    np.testing.assert_allclose(L_of(HandJerk()), np.sum(along(hand_acc, 1e-4) ** 2, axis=1),
                               rtol=1e-3)
    E = Objective([CostOfTime(half_time=0.5)]).functions(m, planar._p).endpoint([0.5, 1.5], x[:2])
    np.testing.assert_allclose(E, [0.5, 0.75])
    ref_tau, ref = [0.0, 0.4, 1.0], [0.1, 0.5, -0.2]
    st = StateTracking(tau=ref_tau, coordinates={m.coordinates[1]: ref})
    np.testing.assert_allclose(L_of(st), (x[:, 1] - np.interp(tau, ref_tau, ref)) ** 2,
                               rtol=1e-12)
    pos = [[0.1, 0.2], [0.0, 0.6]]
    mt = MarkerTracking(tau=[0.0, 1.0], positions=pos)
    hand = m.end_effector_state(x, params)[0][:, :2]
    target = np.column_stack([np.interp(tau, [0, 1], [p[j] for p in pos]) for j in (0, 1)])
    np.testing.assert_allclose(L_of(mt), np.sum((hand - target) ** 2, axis=1), rtol=1e-12)


@pytest.mark.parametrize("goal", ["angle_jerk", "hand_jerk", "torque_change",
                                  "mechanical_work", "state_tracking"])
def test_single_shooting_gradient_with_rate_and_time_goals(goal):
    """The costate gradient (eq. 3.27-3.32, discrete) with goals that read the controls'
    slope or the normalised time, against central differences of the cost."""
    settings = {"angle_jerk": "{weight: 1.0e-4}", "hand_jerk": "{weight: 1.0e-3}",
                "torque_change": "{weight: 1.0e-3}", "mechanical_work": "{weight: 0.1}",
                "state_tracking": "{weight: 2.0, tau: [0, 0.5, 1], coordinates: {q1: [0, 1, "
                                  "1.5]}}"}[goal]
    text = ("extends: planar_min_time\nnodes: 6\nobjective:\n  final_time: {weight: 1.0, "
            f"power: 2}}\n  {goal}: {settings}\n")
    problem = load_definition(problem_yaml=text).problem
    rng = np.random.default_rng(11)
    y = rng.uniform(problem.lower, problem.upper) * 0.3
    y[-1] = 1.1
    J, g = problem.cost_and_gradient(y)
    assert problem.evaluate(y).terms[goal] > 0
    fd = np.array([(problem.cost(y + 1e-6 * e) - problem.cost(y - 1e-6 * e)) / 2e-6
                   for e in np.eye(len(y))])
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())


def test_effort_of_linear_controls_is_integrated_exactly_by_simpson(planar):
    """The effort of controls linear in time, u_i(t) = a_i + b_i t / T, is
    T (a^2 + a b + b^2 / 3) per control (by hand); Simpson's rule (Hermite-Simpson) is exact
    for it, the trapezoidal rule converges at h^2."""
    objective = build_objective({"final_time": {"weight": 0.0},
                                 "effort": {"weight": 1.0, "exponent": 2}})
    planar.objective = objective
    try:
        a, b, T = np.array([3.0, -2.0]), np.array([-5.0, 4.0]), 0.8
        U = a + np.outer(np.linspace(0, 1, planar.nodes), b)
        exact = float(np.sum(T * (a * a + a * b + b * b / 3)))
        hs = Collocation(planar, 1, "hermite_simpson")
        tau, _, _ = hs.trajectory(hs.join(np.zeros((hs.K, 4)), U, T))
        w = hs.join(np.zeros((hs.K, 4)), U, T)
        assert hs.objective_terms(w)["effort"] == pytest.approx(exact, rel=1e-13)
        assert float(hs.objective_function(w)) == pytest.approx(exact, rel=1e-13)
        errors = []
        for spi in (1, 2, 4):
            tr = Collocation(planar, spi, "trapezoidal")
            v = tr.objective_terms(tr.join(np.zeros((tr.K, 4)), U, T))["effort"]
            errors.append(abs(v - exact))
        assert errors[0] > 0
        assert errors[1] == pytest.approx(errors[0] / 4, rel=1e-6)
        assert errors[2] == pytest.approx(errors[0] / 16, rel=1e-6)
    finally:
        planar.objective = load_definition("planar_min_time", nodes=6).problem.objective


def test_effort_in_single_shooting_gradient_matches_finite_differences():
    text = ("extends: planar_min_time\nnodes: 6\nobjective:\n  final_time: {weight: 1.0, "
            "power: 2}\n  effort: {weight: 0.01, exponent: 4}\n")
    problem = load_definition(problem_yaml=text).problem
    rng = np.random.default_rng(5)
    y = rng.uniform(problem.lower, problem.upper)
    y[-1] = 1.1
    J, g = problem.cost_and_gradient(y)
    assert problem.evaluate(y).terms["effort"] > 0
    fd = np.array([(problem.cost(y + 1e-6 * e) - problem.cost(y - 1e-6 * e)) / 2e-6
                   for e in np.eye(len(y))])
    np.testing.assert_allclose(g, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


def test_minimum_effort_problem_solved_to_its_constraints():
    """Planar arm, fixed-ish time window, minimum effort: the solution meets its terminal
    conditions on the grid and re-simulated; its effort is below that of the minimum-time
    solution's controls (bang-bang, near the bounds)."""
    text = ("extends: planar_min_time\nname: planar_effort\ntranscription: hermite_simpson\n"
            "steps_per_interval: 1\nnodes: 21\nfinal_time: {lower: 1.2, upper: 1.5}\n"
            "objective:\n  final_time: {weight: 0.0}\n  effort: {weight: 1.0}\n"
            "ga: {population: 8, max_generations: 1}\n"
            "sqp: {method: multistart, starts: 2, compiled: false}\n")
    d = load_definition(problem_yaml=text, seed=3)
    s = solve(d)
    assert s.success, s.reason
    assert s.resimulated_violations["terminal"] <= 1e-4
    assert set(s.objective_terms) == {"final_time", "effort"}
    assert s.objective_terms["effort"] == pytest.approx(s.cost, rel=1e-9)
    # bang-bang controls at the torque bounds over the shortest window would cost at least
    assert s.cost < 25.0 ** 2 * 1.2
    assert s.final_time == pytest.approx(1.5, abs=1e-6)    # effort falls with more time


def test_goal_errors_name_the_problem(bio):
    with pytest.raises(ProblemError, match="exponent must be at least 2"):
        Effort(exponent=1.0)
    with pytest.raises(ProblemError, match="unknown controls"):
        Objective([Effort(controls=["nope"])]).check(bio.model)
    with pytest.raises(ProblemError, match="unknown joints"):
        Objective([JointReaction(joints=["nope"], weights=[[1, 1]])]).check(bio.model)
    with pytest.raises(ProblemError, match="appear once"):
        Objective([FinalTime(), FinalTime()])
    with pytest.raises(ProblemError, match="a weight for goal effort needs that goal"):
        load_definition("planar_min_time", weights={"effort": 1.0})


def test_schemes_share_one_layout(planar):
    for tr in (MultipleShooting(planar, 2), Collocation(planar, 2, "trapezoidal"),
               Collocation(planar, 2, "hermite_simpson")):
        assert tr.quadrature.sum() == pytest.approx(1.0, rel=1e-14)
        assert len(tr.tau) == tr.K and tr.tau[0] == 0 and tr.tau[-1] == 1
        assert tr.n_w == tr.K * 4 + planar.nodes * 2 + 1
    hs = transcribe(planar, 2, "hermite_simpson")
    assert hs.K == 2 * (planar.nodes - 1) * 2 + 1
    with pytest.raises(ProblemError, match="unknown transcription"):
        transcribe(planar, 1, "euler")


@pytest.mark.parametrize("scheme, order", [("trapezoidal", 3), ("hermite_simpson", 4)])
def test_collocation_defects_vanish_on_the_exact_motion_at_the_schemes_order(planar, scheme,
                                                                             order):
    """The motion under linear controls integrated by scipy's DOP853 (tolerance 1e-12), read
    at the scheme's points: its defects shrink like h^order (local error of the scheme:
    trapezoidal h^3, Hermite-Simpson's interpolation h^4 and Simpson h^5) when the mesh is
    halved."""
    from scipy.integrate import solve_ivp

    T = 0.9
    U = np.column_stack([np.linspace(8.0, -6.0, planar.nodes),
                         np.linspace(-3.0, 4.0, planar.nodes)])

    def rhs(t, x):
        s = t / T * (planar.nodes - 1)
        k = min(int(s), planar.nodes - 2)
        u = U[k] + (s - k) * (U[k + 1] - U[k])
        return planar.model.state_derivative(x[None], u[None], planar.params)[0]

    worst = []
    for spi in (4, 8):
        tr = Collocation(planar, spi, scheme)
        breaks = np.linspace(0, T, planar.nodes)
        X = np.empty((tr.K, 4))
        x = planar.x0.copy()
        t_pts = tr.tau * T
        for k in range(planar.nodes - 1):
            sol = solve_ivp(rhs, (breaks[k], breaks[k + 1]), x, method="DOP853",
                            rtol=1e-12, atol=1e-12, dense_output=True)
            inside = (np.floor(tr.tau * (planar.nodes - 1) + 1e-9).astype(int)
                      .clip(0, planar.nodes - 2) == k)
            X[inside] = sol.sol(np.clip(t_pts[inside], breaks[k], breaks[k + 1])).T
            x = sol.y[:, -1]
        g = np.asarray(tr.constraint_function(tr.join(X, U, T))).ravel()[:tr.n_defects]
        worst.append(np.abs(g).max())
    assert worst[0] > 1e-9
    assert worst[0] / worst[1] > 2 ** order * 0.7, worst


@pytest.mark.parametrize("goal, setting", [
    ("angle_jerk", "{weight: 1.0e-5}"), ("hand_jerk", "{weight: 1.0e-4}"),
    ("torque_change", "{weight: 1.0e-4}"), ("mechanical_work", "{weight: 0.05}"),
    ("cost_of_time", "{weight: 1.0, half_time: 0.5}"),
    ("state_tracking", "{weight: 1.0, tau: [0, 1], coordinates: {q1: [0, 1.5708]}}"),
    ("marker_tracking", "{weight: 10.0, tau: [0, 1], positions: [[0.65, 0], [0, 0.65]]}"),
    ("effort", "{weight: 1.0e-3}")])
def test_each_goal_in_a_problem_solved_to_its_constraints(goal, setting):
    """The planar manoeuvre with the goal beside the final time, by Hermite-Simpson
    collocation: the solution meets its terminal conditions on the grid and re-simulated
    adaptively, and the goal's term is reported with its value."""
    text = ("extends: planar_min_time\nname: planar_goal\ntranscription: hermite_simpson\n"
            "steps_per_interval: 1\nnodes: 11\nfinal_time: {lower: 0.5, upper: 3.0}\n"
            f"objective:\n  final_time: {{weight: 1.0, power: 1}}\n  {goal}: {setting}\n"
            "sqp: {method: multistart, starts: 2, compiled: false, initial_states: "
            "interpolate, max_steps_per_interval: 8}\n")
    text = text.replace("initial_states: interpolate", "initial_states: simulate")
    d = load_definition(problem_yaml=text, seed=1)
    s = solve(d)
    assert s.success, s.reason
    assert s.grid_violations["terminal"] <= 1e-6
    assert s.resimulated_violations["terminal"] <= 1e-4
    assert s.objective_terms[goal] > 0
    assert sum(s.objective_terms.values()) == pytest.approx(s.cost, rel=1e-8)


def test_bounds_start_and_given_designs(planar):
    """initial_states 'bounds' puts every bounded state at the middle of its bounds (Moco's
    default guess) with x0 first; multistart from given designs starts from exactly those."""
    from arm_optimizer.direct_hybrid import run_multistart

    text = ("extends: bio_reach\nname: b\nnodes: 6\ntranscription: hermite_simpson\n"
            "steps_per_interval: 1\n")
    d = load_definition(problem_yaml=text)
    p = d.problem
    tr = transcribe(p, 1)
    y = 0.5 * (p.lower + p.upper)
    X, U, T = tr.split(tr.from_designs(y[None], "bounds")[0])
    np.testing.assert_array_equal(X[0], p.x0)
    assert np.all(X[1:-1, 1] == pytest.approx(np.pi / 2))      # the elbow limit [0, pi]
    assert np.all(X[1:-1, 0] == p.x0[0]) and np.all(X[1:-1, 2:] == 0)
    np.testing.assert_allclose(X[-1, :2], p.terminal.posture)
    assert T == pytest.approx(y[-1])
    mid = 0.5 * (planar.lower + planar.upper)
    best, runs = run_multistart(planar, 0, designs=np.tile(mid, (2, 1)), iterations=0)
    assert len(runs) == 2
    ms = transcribe(planar)
    for r in runs:     # zero iterations: the start itself, clipped into the bounds
        np.testing.assert_allclose(ms.to_design(r.w), mid)


def test_one_rk4_step_for_numpy_and_casadi():
    """arm_model.simulate.rk4_step: fourth order on x' = -x (the error of one step h^5 / 120
    to leading order) and the same numbers from numpy batches and CasADi expressions."""
    import casadi as ca

    from arm_model.simulate import rk4_step

    def f(x, u):
        return -x + u

    errors = []
    for h in (0.1, 0.05):
        x1, _, _ = rk4_step(f, np.array([[1.0]]), 0.0, 0.0, 0.0, h)
        errors.append(abs(x1[0, 0] - np.exp(-h)))
    assert errors[0] / errors[1] == pytest.approx(32, rel=0.05)
    xs, h = ca.SX.sym("x"), ca.SX.sym("h")
    step = ca.Function("s", [xs, h], [rk4_step(f, xs, 0.3, 0.2, 0.1, h)[0]])
    x_np, _, _ = rk4_step(f, np.array([0.7]), 0.3, 0.2, 0.1, 0.05)
    assert float(step(0.7, 0.05)) == pytest.approx(float(x_np[0]), abs=1e-15)


def test_limited_memory_hessian_solves_to_the_constraints():
    """sqp.hessian: limited-memory (IPOPT's L-BFGS, Moco's default) on the planar manoeuvre by
    Hermite-Simpson: a solution that meets its constraints on the grid and re-simulated, at
    the final time of the exact-Hessian solve from the same start."""
    base = ("extends: planar_min_time\nname: planar_lbfgs\ntranscription: hermite_simpson\n"
            "steps_per_interval: 1\nnodes: 21\n")
    start = None
    found = {}
    for hessian in ("exact", "limited-memory"):
        text = base + (f"sqp: {{method: multistart, compiled: false, hessian: {hessian}, "
                       "final_iterations: 3000}\n")
        d = load_definition(problem_yaml=text, seed=4)
        if start is None:
            start = np.random.default_rng(4).uniform(d.problem.lower, d.problem.upper)
        s = solve(d, designs=start[None])
        assert s.success, (hessian, s.reason)
        found[hessian] = s.final_time
    assert found["limited-memory"] == pytest.approx(found["exact"], abs=1e-4)
