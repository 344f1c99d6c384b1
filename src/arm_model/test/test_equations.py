"""Derived equations of motion against the thesis, the listing transcription and physics."""
import json
import pickle
import subprocess

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from arm_model.errors import ModelError
from arm_model.model import load_builtin
from arm_model.reference import bioarm_listing as listing
from arm_model.simulate import simulate


def installed(executable):
    from ament_index_python.packages import get_package_prefix

    return f"{get_package_prefix('arm_model')}/lib/arm_model/{executable}"


@pytest.fixture(scope="module")
def planar():
    return load_builtin("planar_manipulator")


@pytest.fixture(scope="module")
def bio():
    return load_builtin("bio_arm")


def test_cli_derive_planar_equals_eq_2_8_and_2_9(models_dir):
    """`arm-model derive` on the DynaFlex input of section 2.3.3 gives eq. 2.8-2.9 after
    r1 = l1 and r2 + r3 = l2 (with r2 = r3 = l2/2: the (1/4) m2 l2^2 of eq. 2.8 puts the
    centre of mass of link 2 at its middle)."""
    out = subprocess.run([installed("arm-model"), "derive",
                          str(models_dir / "planar_manipulator.graph"), "--json"],
                         capture_output=True, text=True, check=True, timeout=120)
    d = json.loads(out.stdout)
    assert d["coordinates"] == ["q1", "q2"]
    names = set(d["symbols"]["parameters"]) | set(d["symbols"]["states"]) | set(d["controls"])
    loc = {n: sp.Symbol(n, real=True) for n in names | {"l1", "l2"}}
    M = sp.Matrix([[sp.sympify(e, locals=loc) for e in row] for row in d["mass_matrix"]])
    F = sp.Matrix([sp.sympify(e, locals=loc) for e in d["forcing"]])
    s = loc
    l1, l2, m2, m3, J1, J2, J3 = (s[k] for k in "l1 l2 m2 m3 J1 J2 J3".split())
    q2, qd1, qd2 = s["q2"], s["q1_d"], s["q2_d"]
    c2 = sp.cos(q2)
    m12 = (m2 / 2 + m3) * c2 * l2 * l1 + (m2 / 4 + m3) * l2 ** 2 + J2 + J3
    M_thesis = sp.Matrix([
        [(m2 + m3) * l1 ** 2 + (m2 + 2 * m3) * c2 * l2 * l1 + (m2 / 4 + m3) * l2 ** 2
         + J1 + J2 + J3, m12],
        [m12, (m2 / 4 + m3) * l2 ** 2 + J2 + J3]])
    F_thesis = sp.Matrix([
        s["T1"] + (m2 / 2 + m3) * l2 * l1 * sp.sin(q2) * (qd2 ** 2 + 2 * qd1 * qd2),
        s["T2"] - (m2 / 2 + m3) * l2 * l1 * sp.sin(q2) * qd1 ** 2])
    sub = {s["r1"]: l1, s["r2"]: l2 / 2, s["r3"]: l2 / 2}
    assert sp.simplify(M.subs(sub) - M_thesis) == sp.zeros(2, 2)
    assert sp.simplify(F.subs(sub) - F_thesis) == sp.zeros(2, 1)
    # and the difference is not zero for a wrong substitution (the check can fail)
    assert sp.simplify(M.subs({s["r1"]: l1, s["r2"]: l2 / 3, s["r3"]: 2 * l2 / 3})
                       - M_thesis) != sp.zeros(2, 2)


def _random_bio_states(rng, B):
    return (np.column_stack([rng.uniform(-2.5, 2.5, B), rng.uniform(0.05, 3.1, B),
                             rng.uniform(-4, 4, B), rng.uniform(-4, 4, B)]),
            rng.uniform(0, 1, (B, 5)))


@pytest.mark.parametrize("load", [0.0, 5.0])
def test_bio_arm_agrees_with_corrected_listing_transcription(bio, load):
    """State derivative, mass matrix, muscle forces and joint reactions equal the
    independent transcription of Appendix A.2.2 once its printed errors are corrected
    (reference/bioarm_listing.py documents each erratum and its evidence)."""
    rng = np.random.default_rng(7)
    x, u = _random_bio_states(rng, 500)
    params = {"eff_load": load}
    xdot = bio.state_derivative(x, u, params)
    ref = listing.state_derivative(x, u, p=1.0, eff_load=load, errata=listing.ALL_ERRATA)
    np.testing.assert_allclose(xdot, ref, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(bio.mass_matrix(x[:, :2], params),
                               listing.mass_matrix(x, errata=listing.ALL_ERRATA,
                                                   eff_load=load), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(bio.muscle_state(x, u, params)["forces"],
                               listing.muscle_forces(x, u, errata=listing.ALL_ERRATA,
                                                     eff_load=load), rtol=1e-10, atol=1e-9)
    R = listing.joint_reactions(x, u, errata=listing.ALL_ERRATA, eff_load=load)
    mine = bio.joint_reactions(x, u, params)
    shoulder, elbow = bio.joints.index("joint14"), bio.joints.index("joint15")
    for key, j, c in (("Ax", shoulder, 0), ("Ay", shoulder, 1), ("Bx", elbow, 0),
                      ("By", elbow, 1)):
        np.testing.assert_allclose(mine[:, j, c], R[key], rtol=1e-9, atol=1e-8)


def test_listing_as_printed_disagrees_by_its_errata(bio):
    """As printed, the listing's dynamics differ from the graph's; each state-derivative
    erratum on its own accounts for part of it, and all of them together for all of it."""
    rng = np.random.default_rng(3)
    x, u = _random_bio_states(rng, 200)
    mine = bio.state_derivative(x, u)
    printed = listing.state_derivative(x, u)
    assert np.abs(printed - mine).max() > 1.0
    dynamic = ["f4_length", "f5_length", "M11_r4x_sign", "M12_r4x_sign"]
    for flag in dynamic:
        rest = tuple(f for f in listing.ALL_ERRATA if f != flag)
        without = listing.state_derivative(x, u, errata=rest)
        assert np.abs(without - mine).max() > 1e-3, flag


@pytest.mark.parametrize("name", ["planar_manipulator", "bio_arm"])
def test_exact_jacobians_match_finite_differences(name):
    model = load_builtin(name)
    rng = np.random.default_rng(11)
    B = 20
    if name == "bio_arm":
        x, u = _random_bio_states(rng, B)
    else:
        x, u = rng.uniform(-2, 2, (B, 4)), rng.uniform(-25, 25, (B, 2))
    _, A, Bu = model.jacobians(x, u)
    h = 1e-6
    fd_x = np.stack([(model.state_derivative(x + h * e, u) - model.state_derivative(x - h * e, u))
                     / (2 * h) for e in np.eye(model.n_x)], axis=2)
    fd_u = np.stack([(model.state_derivative(x, u + h * e) - model.state_derivative(x, u - h * e))
                     / (2 * h) for e in np.eye(model.n_u)], axis=2)
    scale = max(1.0, np.abs(fd_x).max())
    assert np.abs(A - fd_x).max() < 1e-6 * scale
    assert np.abs(Bu - fd_u).max() < 1e-6 * max(1.0, np.abs(fd_u).max())


def test_planar_free_motion_conserves_kinetic_energy(planar):
    """Horizontal plane, zero torques: the kinetic energy 1/2 q'^T M q' stays constant."""
    x0 = np.array([0.3, 1.0, 2.0, -1.5])
    traj = simulate(planar, x0, 2.0, np.zeros((21, 2)), samples=201, steps_per_interval=20)
    qd = traj.x[:, 2:]
    M = planar.mass_matrix(traj.x[:, :2])
    energy = 0.5 * np.einsum("bi,bij,bj->b", qd, M, qd)
    assert np.ptp(energy) < 1e-7 * energy[0]
    assert np.abs(traj.x[-1] - x0).max() > 0.1   # it did move


def test_rk4_simulation_matches_adaptive_reference(bio):
    x0 = np.array([-np.pi / 1.8, np.pi / 10, 0.0, 0.0])
    controls = np.column_stack([np.linspace(0.1, 0.4, 11), np.full(11, 0.1), np.zeros(11),
                                np.full(11, 0.05), np.zeros(11)])
    tf = 0.3
    traj = simulate(bio, x0, tf, controls, samples=31, steps_per_interval=16)

    def rhs(t, x):
        tau = t / tf
        u = np.array([np.interp(tau, np.linspace(0, 1, 11), controls[:, i]) for i in range(5)])
        return bio.state_derivative(x[None], u[None])[0]

    ref = solve_ivp(rhs, (0, tf), x0, t_eval=traj.t, rtol=1e-10, atol=1e-12, method="DOP853")
    np.testing.assert_allclose(traj.x, ref.y.T, atol=2e-6)


def test_hanging_arm_at_rest_shoulder_carries_the_weight(bio):
    """Arm straight down (q1 = -90 deg, q2 = 0), at rest, muscles off: every centre of mass
    is on the vertical through the shoulder, so nothing accelerates, and the shoulder reaction
    on the humerus is pure tension along the humerus axis equal to the total weight."""
    x = np.array([[-np.pi / 2, 0.0, 0.0, 0.0]])
    u = np.zeros((1, 5))
    xdot = bio.state_derivative(x, u)
    np.testing.assert_allclose(xdot, 0.0, atol=1e-12)
    p = bio.parameter_values()
    weight = -(p["m1"] + p["m2"] + p["m3"]) * p["g"]
    R = bio.joint_reactions(x, u)[0, bio.joints.index("joint14")]
    # the humerus x-axis points down: the support force (up) is along -x
    np.testing.assert_allclose(R, [-weight, 0.0, 0.0], atol=1e-9)


def test_wrong_sizes_and_unknown_parameters_are_model_errors(planar):
    with pytest.raises(ModelError, match="x must have 4 columns"):
        planar.state_derivative(np.zeros((3, 3)), np.zeros((3, 2)))
    with pytest.raises(ModelError, match="u must have 2 columns"):
        planar.state_derivative(np.zeros((3, 4)), np.zeros((3, 5)))
    with pytest.raises(ModelError, match="unknown parameter 'mass9'"):
        planar.state_derivative(np.zeros(4), np.zeros(2), params={"mass9": 1.0})
    with pytest.raises(ModelError, match="unknown model"):
        load_builtin("tripod")


def test_parameter_override_propagates_to_derived_values(bio):
    light = bio.parameter_values()
    heavy = bio.parameter_values({"eff_load": 5.0})
    assert heavy["m3"] == pytest.approx(light["m3"] + 5.0)
    assert heavy["W3"] == pytest.approx(heavy["m3"] * heavy["g"])


def test_model_survives_pickling_for_worker_processes(planar):
    clone = pickle.loads(pickle.dumps(planar))
    x, u = np.array([[0.1, 0.2, 0.3, 0.4]]), np.array([[1.0, -2.0]])
    np.testing.assert_array_equal(clone.state_derivative(x, u), planar.state_derivative(x, u))


def test_casadi_functions_travel_with_the_pickled_model():
    """A model whose CasADi functions were built ships them (CasADi's serialisation) to a
    worker process instead of the worker re-parsing the expressions; the functions that
    arrive give the numbers of the numpy code."""
    from arm_model.casadi_backend import casadi_model
    model = load_builtin("planar_manipulator", cache=False)
    built = casadi_model(model)
    clone = pickle.loads(pickle.dumps(model))
    assert clone._casadi is not built and clone._casadi.n_x == 4
    x, u = np.array([0.3, -1.1, 0.7, 2.0]), np.array([4.0, -1.5])
    p = np.array([model.parameter_values()[k] for k in model.parameter_names])
    got = np.asarray(casadi_model(clone).dynamics(x, u, p)).ravel()
    np.testing.assert_allclose(got, model.state_derivative(x[None], u[None])[0], rtol=1e-12)
    pos, _ = casadi_model(clone).end_effector(x, p)
    np.testing.assert_allclose(np.asarray(pos).ravel(),
                               np.asarray(built.end_effector(x, p)[0]).ravel(), rtol=1e-15)
    # a model never used with CasADi pickles without it and builds its own when asked
    fresh = pickle.loads(pickle.dumps(load_builtin("planar_manipulator", cache=False)))
    assert getattr(fresh, "_casadi", None) is None


def test_cli_eval_reads_json_and_reports_errors():
    req = {"x": [[0.1, 0.2, 0.3, 0.4], [0.0, 1.0, 0.0, 0.0]], "u": [[1.0, 2.0], [0.0, 0.0]]}
    out = subprocess.run([installed("arm-model"), "eval", "planar_manipulator"],
                         input=json.dumps(req), capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    xdot = np.array(json.loads(out.stdout)["xdot"])
    expect = load_builtin("planar_manipulator").state_derivative(np.array(req["x"]),
                                                                 np.array(req["u"]))
    np.testing.assert_allclose(xdot, expect, rtol=1e-12)
    bad = subprocess.run([installed("arm-model"), "eval", "planar_manipulator"],
                         input=json.dumps({"x": [[0.1, 0.2, 0.3]], "u": [[1, 2]]}),
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "x has 3 values" in bad.stderr
    # non-finite numbers and a missing u are named, never evaluated (nor printed as
    # Infinity, which is not JSON)
    for text, message in [
            ('{"x": [[NaN, 0, 0, 0]], "u": [[0, 0]]}', "NaN is not a JSON number"),
            ('{"x": [[0, 0, 0, 0]], "u": [[0, Infinity]]}', "Infinity is not a JSON number"),
            ('{"x": [[0, 0, 0, 0]], "u": [[0, 1e999]]}', "u[1] is inf"),
            ('{"x": [[0, 0, 0, 0]], "u": [[0, %s]]}' % ("9" * 400), "too large for a float"),
            ('{"x": [[0, 0, 0, 0]]}', "u is missing"),
            ('{"x": [[0, 0, 0, 0]], "u": [[0, 0]], "params": {"m2": -1e999}}',
             "parameter 'm2' must be a finite number"),
            ('{"x": [[0, 0, 0, 0]], "u": [[0, 0]], "params": {"m2": %s}}' % ("9" * 400),
             "parameter 'm2' must be a finite number"),
            ('{"x": [[0, 0, 0, 0]], "u": [[0, 0]], "jacobian": true}',
             "unknown fields ['jacobian']"),
            ('{"x": [[0, 0, 0, 0]], "u": [[0, 0]]', "not valid JSON"),
            ('[' * 100000, "nested too deeply"),
            ('{"x": [[0, 0, 0, 0]], "u": [[0, 0]], "params": [1]}', "params must be a mapping"),
            ('{"x": "abc", "u": [[0, 0]]}', "x must be numbers"),
            ('{"x": 5, "u": [[0, 0]]}', "x has 1 values; batch 1 x 4 states")]:
        bad = subprocess.run([installed("arm-model"), "eval", "planar_manipulator"],
                             input=text, capture_output=True, text=True, timeout=120)
        assert bad.returncode == 2 and message in bad.stderr, (text, bad.stderr)
        assert bad.stdout == ""


def test_cli_simulate_names_bad_controls_files(tmp_path):
    good = tmp_path / "u.json"
    good.write_text("[[1, 2], [1, 2], [0, 0]]")
    out = subprocess.run([installed("arm-model"), "simulate", "planar_manipulator",
                          "--final-time", "0.5", "--controls", str(good)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert len(json.loads(out.stdout)["t"]) == 3
    for body, args, message in [
            (b"[[1, 2], [1,", [], "is not valid JSON"),
            (b"[[1, 2], [NaN, 2]]", [], "NaN is not a JSON number"),
            (b"\xff\xfe", [], "is not UTF-8 text"),
            (b"[[1, 2], [1, 2]]", ["--x0", "0", "0", "nan", "0"],
             "argument --x0: must be a finite number"),
            (b"[[1, 2], [1, 2]]", ["--samples", "10000000"],
             "argument --samples: must be an integer from 0 to 1000000"),
            (b"[[1, 2, 3], [1, 2, 3]]", [], "controls must be nodes x 2")]:
        bad = tmp_path / "bad.json"
        bad.write_bytes(body)
        r = subprocess.run([installed("arm-model"), "simulate", "planar_manipulator",
                            "--final-time", "0.5", "--controls", str(bad), *args],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and message in r.stderr, (body, args, r.stderr)
        assert "Traceback" not in r.stderr
