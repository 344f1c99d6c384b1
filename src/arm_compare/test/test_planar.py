"""A prediction in another model's coordinates (OpenSim's arm26: r_shoulder_elev, r_elbow_flex)
measured as the trials' planar q1, q2 (arm_compare.planar) and compared with them.

Ground truth here is the models' own kinematics (their graph nodes' positions) and the
thesis's definition of q1, q2 written out below, not arm_compare's code."""
import numpy as np
import pytest
from compare_cases import T_OBS, f, observed_pair

from arm_compare import synthetic as syn
from arm_compare.compare import compare_bags
from arm_compare.planar import model_planar_angles
from arm_model.model import load_builtin


def _planar_by_definition(model, q, shoulder, elbow, hand):
    """q1: the humerus's angle from the anterior x axis in the x-y (sagittal) plane; q2: the
    forearm's angle minus q1, wrapped to (-pi, pi] (section 5.8.1; arm_mocap's definition)."""
    P = model.node_positions(q)
    at = {n: P[:, model.nodes.index(n), :] for n in (shoulder, elbow, hand)}
    hum = at[elbow] - at[shoulder]
    fore = at[hand] - at[elbow]
    q1 = np.unwrap(np.arctan2(hum[:, 1], hum[:, 0]))
    q2 = np.angle(np.exp(1j * (np.arctan2(fore[:, 1], fore[:, 0]) - q1)))
    return np.column_stack([q1, q2])


@pytest.fixture(scope="module")
def arm26():
    return load_builtin("arm26")


def test_bio_arm_planar_angles_are_its_coordinates():
    """bio_arm moves in the x-y plane with q1, q2 as its coordinates: measured from its nodes
    (shoulder 2, elbow 5, hand = end effector 8), the planar angles are q itself."""
    m = load_builtin("bio_arm")
    m.spec.planar_points = {"shoulder": 2, "elbow": 5}
    s = np.linspace(0.0, 1.0, 60)[:, None]
    q = np.hstack([-1.9 + 3.4 * s, 0.05 + 2.9 * s ** 2])      # a smooth sweep of both joints
    got, lengths = model_planar_angles(m, q)
    np.testing.assert_allclose(got, q, atol=1e-12)
    np.testing.assert_allclose(lengths, [0.33, 0.28], atol=1e-12)     # r3 - r2, r5 - r4


def test_arm26_planar_points_are_its_joint_centres(arm26):
    """The model file's planar_points of arm26: the shoulder node stays put, the elbow node
    moves with the shoulder only, at a fixed distance, the hand at a fixed distance from the
    elbow; and the planar angles are near r_shoulder_elev - pi/2 and r_elbow_flex (its axes
    are tilted by 3-4 degrees from the plane's normal, the humerus's axis ~1 degree from
    vertical)."""
    lo, hi = (np.array([arm26.coordinate_ranges[c][k] for c in arm26.coordinates])
              for k in (0, 1))
    rng = np.random.default_rng(3)
    q = lo + (hi - lo) * rng.random((300, 2))
    P = arm26.node_positions(q)
    sh, el, hd = (P[:, arm26.nodes.index(n), :] for n in (5, 7, arm26.spec.end_effector))
    assert np.ptp(sh, axis=0).max() < 1e-12
    assert np.ptp(np.linalg.norm(el - sh, axis=1)) < 1e-12
    assert np.ptp(np.linalg.norm(hd - el, axis=1)) < 1e-12
    q_elbow_only = q.copy()
    q_elbow_only[:, 1] = lo[1]
    el0 = arm26.node_positions(q_elbow_only)[:, arm26.nodes.index(7), :]
    assert np.abs(el0 - el).max() < 1e-12
    order = np.argsort(q[:, 0])        # q1 unwraps along a path: sort by the shoulder angle
    got, lengths = model_planar_angles(arm26, q[order])
    want = _planar_by_definition(arm26, q[order], 5, 7, arm26.spec.end_effector)
    np.testing.assert_allclose(got, want, atol=1e-12)
    approx = np.column_stack([q[order, 0] - np.pi / 2, q[order, 1]])
    assert np.abs(got - approx).max() < np.deg2rad(4.0)
    assert lengths[0] == pytest.approx(0.2905, abs=1e-3) and lengths[1] == pytest.approx(
        0.33, abs=2e-3)


def _arm26_coordinates_for(model, planar):
    """arm26 postures whose planar angles (by the definition above) are ``planar`` (N, 2):
    Newton's method on all samples at once, central-difference Jacobians."""
    q = np.column_stack([planar[:, 0] + np.pi / 2, planar[:, 1]])
    h = 1e-6
    for _ in range(30):
        r = _planar_by_definition(model, q, 5, 7, model.spec.end_effector) - planar
        if np.abs(r).max() < 1e-12:
            break
        J = np.empty((len(q), 2, 2))
        for k in range(2):
            dq = np.zeros(2)
            dq[k] = h
            J[:, :, k] = (_planar_by_definition(model, q + dq, 5, 7, model.spec.end_effector)
                          - _planar_by_definition(model, q - dq, 5, 7,
                                                  model.spec.end_effector)) / (2 * h)
        q = q - np.linalg.solve(J, r[:, :, None])[:, :, 0]
    return q


def test_arm26_prediction_is_compared_in_the_trials_angles(arm26, tmp_path):
    """A prediction in arm26's coordinates whose planar angles are the trials' mean f: the
    comparison measures it as q1, q2 and finds no error (as bio_arm's 'equal' case), with
    arm26's segment lengths in the figures; a bag in bio_arm's q1, q2 is untouched."""
    observed = observed_pair(tmp_path / "observed")
    tau = np.linspace(0.0, 1.0, 201)
    q26 = _arm26_coordinates_for(arm26, f(tau))
    assert np.abs(_planar_by_definition(arm26, q26, 5, 7, 42) - f(tau)).max() < 1e-10
    table = dict(zip(np.round(tau, 12), q26))

    def angles(s):
        return np.array([table[k] for k in np.round(s, 12)])

    pred = syn.write_predicted_bag(tmp_path / "pred26", coordinates=arm26.coordinates,
                                   problem="arm26_reach", final_time=T_OBS, nodes=51,
                                   angles=angles)
    r = compare_bags(pred, observed, tmp_path / "cmp", figures=False)
    m = r.metrics
    assert m["joint_names"] == ["q1", "q2"] and m["task"] == 1
    assert "arm26" in m["predicted"]["joints_measured"]
    for j in ("q1", "q2"):
        assert m["joints"][j]["rms_error"] < 1e-6, m["joints"][j]
    assert m["predicted"]["segment_lengths"][0] == pytest.approx(0.2905, abs=1e-3)
    assert "joint angles:" in r.report_path.read_text()
    bio = syn.write_predicted_bag(tmp_path / "pred_bio", final_time=T_OBS, nodes=51, angles=f)
    mb = compare_bags(bio, observed, tmp_path / "cmp_bio", figures=False).metrics
    assert mb["predicted"]["joints_measured"] is None
    assert mb["joints"]["q1"]["rms_error"] < 1e-9
