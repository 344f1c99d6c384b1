"""Cross-check of both built-in models against an independent rigid-body engine (MuJoCo).

The MuJoCo models (bench/mujoco_reference.py) are built from the same parameter values
(``ArmModel.parameter_values()``) and from the graphs' geometry read by hand; MuJoCo computes
its own mass matrix, bias forces, tendon kinematics, actuator transmissions, forward
dynamics and interaction forces. Tolerance: relative 1e-9 per entry, or 1e-9 of the largest
reference magnitude over the batch (for entries that are ~0).
"""
import pathlib
import sys

import numpy as np
import pytest

pytest.importorskip("mujoco")

_BENCH = pathlib.Path(__file__).resolve().parents[3] / "bench"
if str(_BENCH) not in sys.path:
    sys.path.insert(0, str(_BENCH))

import mujoco_reference as mr  # noqa: E402

from arm_model.model import load_builtin  # noqa: E402

RTOL = 1e-9
N_STATES = 64

CASES = {
    "planar_manipulator": ("planar_manipulator", None),
    "bio_arm": ("bio_arm", None),
    "bio_arm_eff_load5": ("bio_arm", {"eff_load": 5.0}),
}

PLANAR = ["mass_matrix", "forcing_u0 = -qfrc_bias", "F(u)-F(0) = u",
          "F(u)-F(0) = qfrc_actuator", "joint_reactions", "accelerations = qacc",
          "node_positions = site_xpos"]
BIO = ["mass_matrix", "forcing_u0 = -qfrc_bias", "muscle_lengths = ten_length",
       "moment_arms = -ten_J", "muscle_velocities = ten_velocity",
       "tensions = Hill(ten_length, ten_velocity)", "F(u)-F(0) = sum T_i r_i",
       "F(u)-F(0) = qfrc_actuator(-T)", "joint_reactions (u=0)",
       "joint_reactions (muscles as point forces)", "accelerations = qacc",
       "node_positions = site_xpos"]

PAIRS = [(case, qty) for case, (name, _) in CASES.items()
         for qty in (PLANAR if name == "planar_manipulator" else BIO)]


@pytest.fixture(scope="module")
def models():
    return {name: load_builtin(name) for name in ("planar_manipulator", "bio_arm")}


@pytest.fixture(scope="module")
def comparisons(models):
    cache = {}

    def get(case):
        if case not in cache:
            name, params = CASES[case]
            model = models[name]
            rng = np.random.default_rng(1999 + list(CASES).index(case))
            q, qd, u = mr.random_inputs(model, N_STATES, rng)
            cache[case] = mr.compare(model, q, qd, u, params)
        return cache[case]

    return get


def assert_matches(ours, ref, what):
    ours, ref = np.asarray(ours), np.asarray(ref)
    assert ours.shape == ref.shape, f"{what}: shapes {ours.shape} vs {ref.shape}"
    scale = float(np.abs(ref).max())
    np.testing.assert_allclose(ours, ref, rtol=RTOL, atol=RTOL * scale, err_msg=what)


@pytest.mark.parametrize("case,quantity", PAIRS, ids=[f"{c}-{q}" for c, q in PAIRS])
def test_arm_model_matches_mujoco(comparisons, case, quantity):
    pairs = comparisons(case)
    assert set(pairs) == set(PLANAR if CASES[case][0] == "planar_manipulator" else BIO)
    ours, ref = pairs[quantity]
    assert ours.shape[0] == N_STATES
    assert_matches(ours, ref, f"{case}: {quantity}")


def test_states_are_not_trivial(comparisons):
    """The random states exercise velocity terms, muscles and both joints."""
    bio = comparisons("bio_arm")
    F0, _ = bio["forcing_u0 = -qfrc_bias"]
    dF, _ = bio["F(u)-F(0) = qfrc_actuator(-T)"]
    assert np.abs(F0).max() > 1.0 and np.abs(dF).max() > 10.0
    M, _ = comparisons("planar_manipulator")["mass_matrix"]
    assert np.ptp(M[:, 0, 1]) > 0.5   # the coupling term varies with q2


def test_eff_load_changes_the_reference(comparisons):
    """eff_load = 5 reaches MuJoCo (hand mass 5.4 kg): the two bio_arm cases differ."""
    M0, _ = comparisons("bio_arm")["mass_matrix"]
    M5, M5_ref = comparisons("bio_arm_eff_load5")["mass_matrix"]
    assert np.abs(M5_ref).max() > 2 * np.abs(M0).max()
    mj, _ = mr.compile_model("bio_arm", load_builtin("bio_arm").parameter_values(
        {"eff_load": 5.0}))
    hand = mj.body("hand").id
    assert mj.body_mass[hand] == pytest.approx(5.4)


def test_crosscheck_detects_a_wrong_parameter(models):
    """Sanity: a 1 % change of one mass in the MuJoCo model alone is caught."""
    model = models["bio_arm"]
    q, qd, u = mr.random_inputs(model, 8, np.random.default_rng(7))
    p = dict(model.parameter_values())
    p["m2"] *= 1.01
    p["W2"] = p["m2"] * p["g"]
    with pytest.raises(AssertionError):
        assert_matches(model.mass_matrix(q), mr.mass_matrix("bio_arm", q, p), "M")
    with pytest.raises(AssertionError):
        assert_matches(model.forcing(q, qd, np.zeros_like(u)),
                       -mr.bias("bio_arm", q, qd, p), "F")


@pytest.mark.parametrize("name", ["planar_manipulator", "bio_arm"])
def test_transverse_inertia_does_not_matter(models, name):
    """The in-plane moments Ixx, Iyy that MuJoCo needs (triangle inequality) do not enter."""
    model = models[name]
    q, qd, _ = mr.random_inputs(model, 8, np.random.default_rng(3))
    p = model.parameter_values()
    assert_matches(mr.mass_matrix(name, q, p, transverse=1.0),
                   mr.mass_matrix(name, q, p), "M")
    assert_matches(mr.bias(name, q, qd, p, transverse=1.0), mr.bias(name, q, qd, p),
                   "bias")


def test_mjcf_rejects_gravity_weights_that_are_not_m_g(models):
    p = dict(models["bio_arm"].parameter_values())
    p["W3"] = 2 * p["W3"]
    with pytest.raises(ValueError, match="W3"):
        mr.build_mjcf("bio_arm", p)
