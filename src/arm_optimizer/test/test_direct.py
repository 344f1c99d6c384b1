"""The multiple-shooting transcription, IPOPT and the adaptive re-simulation (issue 8).

Checks against parts that do not share code with the transcription: the numpy model and
the single-shooting problem's RK4 (problem.py), scipy's adaptive integrator."""
import numpy as np
import pytest

from arm_model.casadi_backend import casadi_model
from arm_model.model import load_builtin
from arm_optimizer.definitions import load_definition
from arm_optimizer.direct_hybrid import transcription_for
from arm_optimizer.local_ipopt import IpoptSettings
from arm_optimizer.resimulate import resimulate
from arm_optimizer.solver import TOL_GRID, TOL_RESIM, solve
from arm_optimizer.transcription import MultipleShooting


@pytest.mark.parametrize("name", ["planar_manipulator", "bio_arm"])
def test_casadi_backend_equals_generated_numpy_code(name):
    model = load_builtin(name)
    cm = casadi_model(model)
    rng = np.random.default_rng(3)
    B = 200
    x = rng.uniform(-2.5, 2.5, (B, model.n_x))
    u = rng.uniform(-1, 2, (B, model.n_u))
    p = model._pvec({})
    f = np.asarray(cm.dynamics.map(B)(x.T, u.T, p)).T
    np.testing.assert_allclose(f, model.state_derivative(x, u), rtol=1e-9, atol=1e-9)
    R = np.asarray(cm.reactions.map(B)(x.T, u.T, p)).T.reshape(B, -1, 3)
    np.testing.assert_allclose(R, model.joint_reactions(x, u), rtol=1e-9, atol=1e-8)
    pos, vel = cm.end_effector.map(B)(x.T, p)
    ref_pos, ref_vel, _, _ = model.end_effector_state(x)
    np.testing.assert_allclose(np.asarray(pos).T, ref_pos, atol=1e-12)
    np.testing.assert_allclose(np.asarray(vel).T, ref_vel, atol=1e-12)


@pytest.mark.parametrize("name", ["planar_min_time", "bio_reach", "activation_dynamics"])
def test_transcription_agrees_with_single_shooting(name):
    """States simulated by problem.py's RK4 satisfy the NLP's continuity constraints, and
    the NLP's objective and terminal conditions equal the single-shooting problem's (also
    with first-order activation dynamics: bio_reach_3pt_act, x = [q, q', a])."""
    if name == "activation_dynamics":
        problem = load_definition("bio_reach_3pt_act", nodes=11).problem
        assert problem.model.n_a == 5 and problem.n_x == 9
    else:
        problem = load_definition(name, nodes=11).problem
    problem.path_constraints = []     # problem.py penalises them; the NLP bounds them
    ms = MultipleShooting(problem)
    rng = np.random.default_rng(0)
    lo, hi = problem.lower.copy(), problem.upper.copy()
    lo[:-1], hi[:-1] = np.maximum(lo[:-1], 0.0), np.minimum(hi[:-1], 0.3)  # tame motions
    Y = rng.uniform(lo, hi, (3, problem.n_vars))
    W = ms.from_designs(Y)
    f_ss, S_ss = problem.objective_and_terminal(Y)
    for w, f, S in zip(W, f_ss, S_ss):
        v = ms.violations(w)
        assert v["defect"] < 1e-9 * max(1.0, np.abs(w).max())
        assert float(ms.objective_function(w)) == pytest.approx(f, rel=1e-9, abs=1e-12)
        np.testing.assert_allclose(np.asarray(ms.terminal_function(w)).ravel(), S,
                                   atol=1e-10)


def test_resimulation_converges_to_the_grid_as_the_grid_is_refined():
    """The RK4 grid's trajectory approaches the adaptive one at RK4's order: halving the
    step divides the difference by about 16 (at least 8 here)."""
    problem = load_definition("planar_min_time").problem
    rng = np.random.default_rng(1)
    y = rng.uniform(problem.lower, problem.upper)
    y[-1] = 1.0
    diffs = []
    for spi in (1, 2, 4):
        ms = MultipleShooting(problem, spi)
        w = ms.from_designs(y[None])[0]
        # from_designs interpolates problem.py's grid; integrate on this grid instead
        X, U, p = ms.split(w)
        x = problem.x0.copy()
        Xs = [x]
        for k in range(ms.K - 1):
            x = np.asarray(ms.step(x, *_interp(ms, U, k), p)).ravel()
            Xs.append(x)
        rs = resimulate(problem, U, p, x_grid=np.array(Xs))
        assert rs.success
        diffs.append(rs.max_state_difference)
    assert diffs[1] < diffs[0] / 8 and diffs[2] < diffs[1] / 8


def _interp(ms, U, k):
    """Controls at the start, middle and end of grid step k (eq. 3.25)."""
    N, K = ms.N, ms.K
    out = []
    for t in (k / (K - 1), (k + 0.5) / (K - 1), (k + 1) / (K - 1)):
        s = min(t, 1.0) * (N - 1)
        i = min(int(np.floor(s)), N - 2)
        out.append((1 - (s - i)) * U[i] + (s - i) * U[i + 1])
    return out


def test_planar_solve_meets_its_constraints_and_is_a_known_optimum():
    d = load_definition("planar_min_time", seed=0, nodes=21,
                        settings={"population": 6, "max_generations": 1, "compiled": False})
    r = solve(d)
    assert r.method == "hybrid"
    assert r.success, r.reason
    assert r.grid_violations["terminal"] <= TOL_GRID
    assert r.grid_violations["defect"] <= TOL_GRID
    assert r.resimulated_violations["terminal"] <= TOL_RESIM
    # the two local optima of the manoeuvre (with and without the elbow's revolution);
    # any final time inside the bounds would not do
    ms, _ = transcription_for(d.problem)
    assert min(abs(r.final_time - 0.917), abs(r.final_time - 1.238)) < 0.01
    # controls inside their bounds, the terminal state at rest
    U = r.evaluation.U
    assert np.all(U >= d.problem.control_lower - 1e-9)
    assert np.all(U <= d.problem.control_upper + 1e-9)
    np.testing.assert_allclose(r.evaluation.x[-1, 2:], 0.0, atol=1e-6)


def test_lives_on_a_coarser_grid_finish_on_the_problems_grid():
    """life_steps_per_interval: the lives run on 1 RK4 step per interval, the finish on the
    problem's 2 (or finer, if the refinement asks for it); the result is a solution of the
    fine grid (its size, its constraints), at one of the manoeuvre's optima."""
    d = load_definition("planar_min_time", seed=0, nodes=21,
                        settings={"population": 6, "max_generations": 1, "compiled": False,
                                  "life_steps_per_interval": 1})
    r = solve(d)
    assert r.success, r.reason
    assert r.steps_per_interval >= d.problem.steps_per_interval == 2
    ms, _ = transcription_for(d.problem, r.steps_per_interval)
    assert r.evaluation.x.shape == (ms.K, 4)
    assert r.grid_violations["defect"] <= TOL_GRID
    assert min(abs(r.final_time - 0.917), abs(r.final_time - 1.238)) < 0.01


def test_fine_restart_cold_solves_one_start_cold_beside_the_best_warm():
    """finish(warm=[...]): each start with its own flag; the same converged coarse point
    solved warm (barrier at WARM_MU_INIT) and cold (IPOPT's default) on the fine grid: both
    converge, and each is the solve that finish gives with that flag for every start.
    solve() with fine_restart: cold runs through it to a solution of the fine grid."""
    from arm_optimizer.direct_hybrid import finish, run_multistart

    d = load_definition("planar_min_time", seed=0, nodes=21, settings={"compiled": False})
    coarse, _ = run_multistart(d.problem, 0, starts=1, steps_per_interval=1)
    assert coarse is not None and coarse.violation <= TOL_GRID
    best, results = finish(d.problem, [coarse.w, coarse.w], 300, steps_per_interval=2,
                           starts_steps_per_interval=1, warm=[True, False])
    warm, cold = results
    assert warm.violation <= TOL_GRID and cold.violation <= TOL_GRID
    assert best.objective == min(warm.objective, cold.objective)
    for flag, mixed in ((True, warm), (False, cold)):
        _, same = finish(d.problem, [coarse.w], 300, steps_per_interval=2,
                         starts_steps_per_interval=1, warm=flag)
        assert same[0].iterations == mixed.iterations
        np.testing.assert_array_equal(same[0].w, mixed.w)
    assert (warm.iterations, warm.objective) != (cold.iterations, cold.objective)

    d = load_definition("planar_min_time", seed=0, nodes=21,
                        settings={"population": 6, "max_generations": 1, "compiled": False,
                                  "life_steps_per_interval": 1, "fine_restart": "cold"})
    r = solve(d)
    assert r.success, r.reason
    assert min(abs(r.final_time - 0.917), abs(r.final_time - 1.238)) < 0.01
    with pytest.raises(Exception, match="fine_restart"):
        load_definition("planar_min_time", settings={"fine_restart": "lukewarm"})


def test_bad_grid_settings_are_refused_by_name():
    from arm_optimizer.problem import ProblemError

    for bad in (0, 2.5, "4", True):
        with pytest.raises(ProblemError, match="life_steps_per_interval"):
            load_definition("planar_min_time", settings={"life_steps_per_interval": bad})


def test_path_constraints_are_constraints_at_every_integration_point():
    """An elbow range that excludes the counter-revolution: the solution keeps q2 inside it
    at every grid point and between them (re-simulated), not just on average."""
    d = load_definition("planar_min_time", seed=2, nodes=21,
                        settings={"population": 4, "max_generations": 0, "compiled": False,
                                  "method": "multistart", "starts": 3})
    from arm_optimizer.problem import PathConstraint

    d.problem.path_constraints = [PathConstraint(1, -1.0, 1.0, "elbow range")]
    r = solve(d)
    assert r.success, r.reason
    q2 = r.evaluation.x[:, 1]
    assert q2.min() >= -1.0 - 1e-8 and q2.max() <= 1.0 + 1e-8
    assert r.resimulated_violations["path"] <= TOL_RESIM
    assert r.final_time > 1.0        # slower than the unconstrained 0.9166 s


def test_unknown_method_is_refused():
    d = load_definition("planar_min_time")
    with pytest.raises(ValueError, match="unknown method"):
        solve(d, method="simplex")


def test_cli_reports_the_checks_and_exits_3_when_constraints_are_missed(capsys):
    """The installed command's entry point: JSON with the grid and re-simulated violations;
    a solve stopped before it meets its constraints is a failure (exit 3), not a result."""
    import json

    from arm_optimizer.cli import main

    base = ["planar_min_time", "--nodes", "11", "--json", "--seed", "1",
            "--set", "compiled=0", "--set", "population=4", "--set", "max_generations=0"]
    assert main(base) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["success"] and out["method"] == "hybrid"
    assert out["grid_violations"]["terminal"] <= 1e-6
    assert out["resimulated_violations"]["terminal"] <= 1e-4
    rc = main(base + ["--set", "n_sqp=1", "--set", "final_iterations=1"])
    captured = capsys.readouterr()
    assert rc == 3
    failed = json.loads(captured.out)
    assert failed["success"] is False
    assert "misses its constraints" in captured.err
    # missed on its own grid: no refinement is tried (a finer grid mends drift only)
    assert failed["grid_violations"]["terminal"] > 1e-6
    grid = load_definition("planar_min_time", nodes=11).problem.steps_per_interval
    assert failed["steps_per_interval"] == grid < out["steps_per_interval"]
    assert "refined" not in failed["reason"]


def test_multistart_on_two_workers_runs_the_serial_starts():
    """The benchmarks' reference on as many processes as the hybrid gets: with a count of
    starts, the same chromosomes are solved whichever the executor (worker k takes starts
    k, k + 2, ...), so the objectives found are the serial ones."""
    from arm_optimizer.direct_hybrid import run_multistart
    from arm_optimizer.executors import make_executor

    problem = load_definition("planar_min_time", nodes=11).problem
    kw = dict(starts=3, iterations=40, ipopt=IpoptSettings(compiled=False))
    _, serial = run_multistart(problem, 5, **kw)
    with make_executor("processes:2") as ex:
        _, parallel = run_multistart(problem, 5, executor=ex, **kw)
    assert len(serial) == len(parallel) == 3
    key = lambda r: (round(r.objective, 9), r.iterations)     # noqa: E731
    assert sorted(map(key, serial)) == sorted(map(key, parallel))


def test_a_problem_file_extends_a_built_in():
    """extends: the base's fields, ga/sqp/params merged key by key, the rest replaced; a
    base that is not a built-in is named."""
    from arm_optimizer.definitions import load_definition as load
    from arm_optimizer.problem import ProblemError

    d = load("bio_reach_3pt_act", nodes=11)
    base = load("bio_reach_3pt", nodes=11)
    assert d.task == base.task == 1 and d.model == base.model == "bio_arm_3pt"
    assert d.sqp["max_steps_per_interval"] == 64 and base.sqp["max_steps_per_interval"] == 32
    assert {k: v for k, v in d.sqp.items() if k != "max_steps_per_interval"} == \
        {k: v for k, v in base.sqp.items() if k != "max_steps_per_interval"}
    assert d.ga == base.ga and d.problem.n_x == base.problem.n_x + 5
    own = load(problem_yaml="extends: bio_reach\nname: mine\nsqp: {n_sqp: 3}\n", nodes=11)
    assert own.name == "mine" and own.sqp["n_sqp"] == 3 and own.task == 1
    with pytest.raises(ProblemError, match="extends 'bio_nothing' is not a built-in"):
        load(problem_yaml="extends: bio_nothing\nname: x\n")


def test_a_start_through_postures_passes_them_at_their_times():
    """sqp.through: the interpolated start's positions pass each posture at its time
    (ground truth: the postures written here), piecewise linearly, with the rates the
    pieces' slopes over the design's final time; x0 and the target state at rest at the
    ends; mistakes are named."""
    from arm_optimizer.problem import ProblemError
    from arm_optimizer.transcription import InitialStates

    text = ("extends: bio_reach\nname: swing\nnodes: 11\nsqp:\n"
            "  initial_states: interpolate\n"
            "  through: {postures: [[-1.0, 2.0], [0.5, -0.5]], at: [0.3, 0.6]}\n")
    d = load_definition(problem_yaml=text)
    states = InitialStates.from_sqp(d.sqp)
    assert states.postures == ((-1.0, 2.0), (0.5, -0.5)) and states.at == (0.3, 0.6)
    prob = d.problem
    ms = MultipleShooting(prob, 2)
    y = (prob.lower + prob.upper) / 2
    y[-1] = 1.25
    X, U, p = ms.split(ms.from_designs(y[None], states)[0])
    tau = np.linspace(0, 1, ms.K)
    n = ms.n_q
    xT = ms.final_state_guess()
    knots, Q = [0.0, 0.3, 0.6, 1.0], [prob.x0[:n], [-1.0, 2.0], [0.5, -0.5], xT[:n]]
    for t, q in zip(knots, Q):
        k = int(np.argmin(np.abs(tau - t)))
        assert abs(tau[k] - t) < 1e-12, "the grid holds the knot times"
        np.testing.assert_allclose(X[k, :n], q, atol=1e-12)
    np.testing.assert_allclose(X[0], prob.x0)
    np.testing.assert_allclose(X[-1], xT)
    mid = np.argmin(np.abs(tau - 0.45))      # inside the second piece
    np.testing.assert_allclose(X[mid, n:2 * n],
                               (np.array([0.5, -0.5]) - [-1.0, 2.0]) / 0.3 / p, rtol=1e-9)
    assert p == 1.25 and np.allclose(U, y[:-1].reshape(U.shape))
    # the plain interpolation is untouched by the option's absence
    plain = MultipleShooting(prob, 2).from_designs(y[None], "interpolate")[0]
    np.testing.assert_allclose(ms.split(plain)[0][5, :n], prob.x0[:n] + 0.25 * (
        xT[:n] - prob.x0[:n]), atol=1e-12)
    for bad, match in (
            ("  through: {postures: [[1.0, 2.0]], at: [0.3, 0.6]}\n", "1 postures for 2"),
            ("  through: {postures: [[1.0, 2.0], [0, 0]], at: [0.6, 0.3]}\n",
             "increase strictly"),
            ("  through: {postures: [[1.0, 2.0]], at: [1.0]}\n",
             r"through.at .*\[0\] must be < 1"),
            ("  through: {postures: [[1.0, 2.0]]}\n", "missing 'at'")):
        with pytest.raises(ProblemError, match=match):
            load_definition(problem_yaml=text.split("  through")[0] + bad)
    wrong = load_definition(problem_yaml=text.replace("[0.5, -0.5]", "[0.5, -0.5, 1.0]"))
    with pytest.raises(ProblemError, match=r"postures\[1\]: a posture needs 2 joint positions"):
        MultipleShooting(wrong.problem, 2).from_designs(
            y[None], InitialStates.from_sqp(wrong.sqp))
    with pytest.raises(ProblemError, match=r"sqp( \(line 4\))?: through needs initial_states: interpolate"):
        load_definition(problem_yaml=text.replace("interpolate", "simulate"))
    with pytest.raises(ProblemError, match=r"sqp( \(line 4\))?: through needs initial_states: interpolate"):
        load_definition(problem_yaml=text, settings={"initial_states": "simulate"})
    with pytest.raises(ProblemError, match="needs initial_states: interpolate"):
        InitialStates("simulate", ((0.0, 0.0),), (0.5,))
