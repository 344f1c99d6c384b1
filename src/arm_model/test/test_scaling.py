"""Scaling bio_arm to a subject (arm_model.scaling): the values de Leva's Table 4 gives, worked
out here by hand for one body, and the scaled model file loads with them."""
import numpy as np
import pytest

from arm_model.errors import ModelError
from arm_model.model import load_builtin, load_graph_file
from arm_model.scaling import Body, body_parameters, scaled_model_text

BODY = Body(mass=80.0, height=1.80, sex="male", lengths={"upper_arm": 0.30, "forearm": 0.27})


@pytest.fixture(scope="module")
def bio_arm():
    return load_builtin("bio_arm")


def test_masses_centres_and_inertias_are_de_levas(bio_arm):
    p = body_parameters(bio_arm, BODY)
    # upper arm: 2.71 % of body mass, centre of mass 57.72 % from the shoulder joint centre,
    # transverse radius of gyration 26.9 % of the length (de Leva 1996, Table 4, males)
    assert p["m1"] == pytest.approx(0.0271 * 80.0)
    assert p["r2"] == pytest.approx(-0.5772 * 0.30)
    assert p["r3"] == pytest.approx(0.30 - 0.5772 * 0.30)
    assert p["J1"] == pytest.approx(0.0271 * 80.0 * (0.269 * 0.30) ** 2)
    # forearm: 1.62 %, 45.74 % from the elbow, 26.5 %
    assert p["m2"] == pytest.approx(0.0162 * 80.0)
    assert p["r4"] == pytest.approx(-0.4574 * 0.27)
    assert p["r5"] == pytest.approx(0.27 - 0.4574 * 0.27)
    assert p["J2"] == pytest.approx(0.0162 * 80.0 * (0.265 * 0.27) ** 2)
    # hand: 0.61 %; the load stays on top of it
    assert p["m_hand"] == pytest.approx(0.0061 * 80.0)
    v = bio_arm.parameter_values({**p, "eff_load": 5.0})
    assert v["m3"] == pytest.approx(0.0061 * 80.0 + 5.0)
    assert v["W1"] == pytest.approx(0.0271 * 80.0 * -9.81)
    female = body_parameters(bio_arm, Body(80.0, None, "female", dict(BODY.lengths)))
    assert female["m1"] == pytest.approx(0.0255 * 80.0)
    assert female["r4"] == pytest.approx(-0.4559 * 0.27)


def test_muscle_points_and_rest_lengths_scale_with_their_segment(bio_arm):
    p = body_parameters(bio_arm, BODY)
    s = 0.30 / 0.33                       # the listing's humerus: r3 - r2 = 0.33 m
    # deltoid (f20): from r1 on the shoulder girdle to r6 on the humerus. The humerus point
    # (-0.02, 0.015) from the listing's centre of mass, 0.155 m from the shoulder: scaled
    # from the shoulder by s, then from the new centre of mass
    from_shoulder = np.array([-0.02 + 0.155, 0.015]) * s
    assert p["r6x"] == pytest.approx(from_shoulder[0] - 0.5772 * 0.30)
    assert p["r6y"] == pytest.approx(from_shoulder[1])
    assert "r1x" not in p and "r8x" not in p          # points on the ground stay
    # its rest length scales with its path at the arm hanging (q1 = -90 deg): the shoulder
    # joint at the datum, the humerus turned by q1, the origin at r1 = (0.005, 0.03)
    rot = np.array([[0.0, 1.0], [-1.0, 0.0]])          # R(-90 deg)
    r1 = np.array([0.005, 0.03])
    old = np.linalg.norm(rot @ np.array([0.135, 0.015]) - r1)
    new = np.linalg.norm(rot @ from_shoulder - r1)
    assert p["lo1"] == pytest.approx(0.15 * new / old, rel=1e-9)
    strong = body_parameters(bio_arm, BODY, strength="mass")
    assert strong["FM1"] == pytest.approx(1800.0 * 80.0 / 73.0)
    assert "FM1" not in p


def test_scaled_model_file_loads_with_the_scaled_values(bio_arm, tmp_path):
    p = body_parameters(bio_arm, BODY)
    path = tmp_path / "subject_arm.yaml"
    path.write_text(scaled_model_text("bio_arm", p, "subject_arm", BODY))
    m = load_graph_file(path)
    v = m.parameter_values()
    for k in ("m1", "r2", "J2", "lo3", "r13x"):
        assert v[k] == pytest.approx(p[k])
    # the same equations: the scaled file's mass matrix is bio_arm's at the scaled values
    q = np.array([[0.3, 1.1]])
    assert np.allclose(m.mass_matrix(q), bio_arm.mass_matrix(q, p))


def test_bad_bodies_are_refused(bio_arm):
    with pytest.raises(ModelError, match="body mass"):
        Body(mass=float("nan"), height=None, sex="male", lengths=dict(BODY.lengths))
    with pytest.raises(ModelError, match="upper_arm length"):
        Body(mass=70.0, height=None, sex="male", lengths={"forearm": 0.27})
    with pytest.raises(ModelError, match="sex"):
        Body(mass=70.0, height=None, sex="x", lengths=dict(BODY.lengths))
    with pytest.raises(ModelError, match="strength"):
        body_parameters(bio_arm, BODY, strength="twice")
