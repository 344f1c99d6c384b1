"""Spatial kinematics against MuJoCo: a spherical shoulder (X-Y-Z Cardan angles), an elbow
revolute about a tilted axis, bodies with full 3D inertia tensors (products of inertia),
gravity, and a muscle whose path runs through a via point on the humerus.

The MuJoCo model is written here by hand from the same numbers (three hinges about the body's
x, y, z axes in one body compose as Rx Ry Rz, as SphericalJoint does; a spatial tendon through
three sites). MuJoCo computes its own mass matrix (mj_fullM), bias forces (qfrc_bias), tendon
length and Jacobian (ten_length, ten_J) and site positions.
"""
import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from arm_model.model import load_graph_text  # noqa: E402

AXIS = np.array([0.05, 0.04, 1.0]) / np.linalg.norm([0.05, 0.04, 1.0])
I1 = [[0.012, 0.0011, -0.0007], [0.0011, 0.004, 0.0009], [-0.0007, 0.0009, 0.011]]
I2 = [[0.009, -0.0006, 0.0004], [-0.0006, 0.0015, 0.0008], [0.0004, 0.0008, 0.0095]]

GRAPH = f"""
name: spatial_test
nodes: 10
datum: 1
controls: [f20]
edges:
  - {{number: 1, from: 1, to: 2, tree: true, type: spherical}}
  - {{number: 2, from: 2, to: 3, tree: true, type: arm, coords: [0.004, -0.16, 0.002]}}
  - {{number: 3, from: 2, to: 4, tree: true, type: arm, coords: [0.006, -0.29, -0.012]}}
  - {{number: 4, from: 4, to: 5, tree: true, type: revolute, axis: {AXIS.tolist()}}}
  - {{number: 5, from: 5, to: 6, tree: true, type: arm, coords: [-0.003, -0.15, 0.004]}}
  - {{number: 6, from: 1, to: 8, tree: true, type: arm, coords: [0.02, 0.1, 0.01]}}
  - {{number: 7, from: 2, to: 9, tree: true, type: arm, coords: [0.015, -0.25, 0.03]}}
  - {{number: 8, from: 5, to: 10, tree: true, type: arm, coords: [0.01, -0.04, 0.005]}}
  - {{number: 9, from: 5, to: 7, tree: true, type: arm, coords: [0.0, -0.3, 0.0]}}
  - {{number: 17, from: 1, to: 3, type: body, mass: 1.9, inertia: {I1}}}
  - {{number: 18, from: 1, to: 6, type: body, mass: 1.5, inertia: {I2}}}
  - {{number: 20, from: 8, to: 10, type: spring_damper_actuator, actuator: "f20(t)",
      via: [9]}}
  - {{number: 25, from: 1, to: 3, type: point_force, force: [0, -18.639, 0]}}
  - {{number: 26, from: 1, to: 6, type: point_force, force: [0, -14.715, 0]}}
"""


def _full(I):
    return f"{I[0][0]} {I[1][1]} {I[2][2]} {I[0][1]} {I[0][2]} {I[1][2]}"


MJCF = f"""<mujoco model="spatial_test">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option gravity="0 -9.81 0" timestep="0.001">
    <flag contact="disable" constraint="disable"/>
  </option>
  <worldbody>
    <site name="n8" pos="0.02 0.1 0.01"/>
    <body name="humerus" pos="0 0 0">
      <joint name="sx" type="hinge" axis="1 0 0" damping="0" armature="0"/>
      <joint name="sy" type="hinge" axis="0 1 0" damping="0" armature="0"/>
      <joint name="sz" type="hinge" axis="0 0 1" damping="0" armature="0"/>
      <inertial pos="0.004 -0.16 0.002" mass="1.9" fullinertia="{_full(I1)}"/>
      <site name="n9" pos="0.015 -0.25 0.03"/>
      <body name="forearm" pos="0.006 -0.29 -0.012">
        <joint name="elbow" type="hinge" axis="{' '.join(repr(float(a)) for a in AXIS)}" damping="0"
               armature="0"/>
        <inertial pos="-0.003 -0.15 0.004" mass="1.5" fullinertia="{_full(I2)}"/>
        <site name="n10" pos="0.01 -0.04 0.005"/>
        <site name="n7" pos="0 -0.3 0"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="muscle"><site site="n8"/><site site="n9"/><site site="n10"/></spatial>
  </tendon>
</mujoco>
"""


@pytest.fixture(scope="module")
def model():
    return load_graph_text(GRAPH, name="spatial_test", fmt="yaml")


@pytest.fixture(scope="module")
def engine():
    mj = mujoco.MjModel.from_xml_string(MJCF)
    return mj, mujoco.MjData(mj)


@pytest.fixture(scope="module")
def states():
    rng = np.random.default_rng(43)
    q = rng.uniform(-1.2, 1.2, (40, 4))     # |shoulder_y| < pi/2: away from gimbal lock
    qd = rng.uniform(-4.0, 4.0, (40, 4))
    return q, qd


def _mujoco(engine, q, qd):
    mj, d = engine
    out = {k: [] for k in ("M", "bias", "length", "J", "hand")}
    for qi, qdi in zip(q, qd):
        d.qpos[:], d.qvel[:] = qi, qdi
        mujoco.mj_forward(mj, d)
        M = np.zeros((mj.nv, mj.nv))
        mujoco.mj_fullM(mj, d, M)
        out["M"].append(M)
        out["bias"].append(d.qfrc_bias.copy())
        out["length"].append(d.ten_length[0])
        out["J"].append(np.array(d.ten_J).reshape(mj.ntendon, mj.nv)[0].copy())
        out["hand"].append(d.site("n7").xpos.copy())
    return {k: np.array(v) for k, v in out.items()}


def test_spherical_shoulder_tilted_elbow_match_mujoco(model, engine, states):
    q, qd = states
    ref = _mujoco(engine, q, qd)
    assert model.n_q == 4 and model.coordinates == ["q1", "q2", "q3", "q4"]
    scale = np.abs(ref["M"]).max()
    np.testing.assert_allclose(model.mass_matrix(q), ref["M"], rtol=1e-9, atol=1e-10 * scale)
    F0 = model.forcing(q, qd, np.zeros((len(q), 1)))
    np.testing.assert_allclose(F0, -ref["bias"], rtol=1e-9,
                               atol=1e-10 * np.abs(ref["bias"]).max())
    hand = model.node_positions(q)[:, model.nodes.index(7)]
    np.testing.assert_allclose(hand, ref["hand"], rtol=0, atol=1e-12)


def test_via_point_path_matches_mujoco_tendon(model, engine, states):
    q, qd = states
    ref = _mujoco(engine, q, qd)
    ms = model.muscle_state(np.hstack([q, qd]), np.full((len(q), 1), 10.0))
    np.testing.assert_allclose(ms["lengths"][:, 0], ref["length"], rtol=1e-12)
    np.testing.assert_allclose(ms["moment_arms"][:, 0], -ref["J"], rtol=1e-9, atol=1e-12)
    # tension 10 N along the path: F(u) - F(0) = 10 r
    F = model.forcing(q, qd, np.full((len(q), 1), 10.0)) - model.forcing(
        q, qd, np.zeros((len(q), 1)))
    np.testing.assert_allclose(F, -10.0 * ref["J"], rtol=1e-9, atol=1e-11)


def test_jacobians_of_spatial_model_are_exact(model, states):
    """The generated df/dx against central differences of the generated f."""
    q, qd = states
    x, u = np.hstack([q, qd])[:5], np.full((5, 1), 3.0)
    _, dfdx, dfdu = model.jacobians(x, u)
    h = 1e-6
    for i in range(8):
        e = np.zeros(8)
        e[i] = h
        fd = (model.state_derivative(x + e, u) - model.state_derivative(x - e, u)) / (2 * h)
        np.testing.assert_allclose(dfdx[:, :, i], fd, rtol=1e-5, atol=1e-5)
    fd = (model.state_derivative(x, u + h) - model.state_derivative(x, u - h)) / (2 * h)
    np.testing.assert_allclose(dfdu[:, :, 0], fd, rtol=1e-5, atol=1e-6)
