"""The model server, started as its installed executable, answers every service from this
process; bad requests get error responses naming the problem and the node keeps serving."""
import numpy as np
import pytest

from arm_interfaces.srv import (DescribeModel, EvaluateDynamics, ListModels, LoadGraph,
                                Simulate)
from arm_model.model import MODELS_DIR, load_builtin

DERIVE_TIMEOUT = 180.0   # first use of a built-in model derives it


@pytest.fixture
def server(start_node):
    node = start_node("arm_model", "model_server")
    node.wait_for_output("model server ready", timeout=60)
    return node


def _srv(name):
    return f"/model_server/{name}"


def test_model_server_answers_every_service(server, ros_node):
    names = ros_node.call(ListModels, _srv("list_models"), timeout=30)
    assert {"planar_manipulator", "bio_arm"} <= set(names.names)

    d = ros_node.call(DescribeModel, _srv("describe_model"),
                      DescribeModel.Request(name="planar_manipulator"), timeout=DERIVE_TIMEOUT)
    assert d.success, d.message
    assert list(d.coordinates) == ["q1", "q2"] and list(d.actuators) == ["T1", "T2"]
    assert len(d.mass_matrix) == 4 and "cos(q2)" in d.mass_matrix[0]
    assert "M[1,1]" in d.equations
    assert dict(zip(d.parameter_names, d.parameter_values))["m2"] == 15.0

    rng = np.random.default_rng(5)
    x, u = rng.uniform(-1, 1, (50, 4)), rng.uniform(-9, 9, (50, 2))
    ev = ros_node.call(EvaluateDynamics, _srv("evaluate_dynamics"), EvaluateDynamics.Request(
        name="planar_manipulator", batch=50, x=x.ravel().tolist(), u=u.ravel().tolist(),
        with_jacobians=True), timeout=30)
    assert ev.success, ev.message
    local = load_builtin("planar_manipulator")
    np.testing.assert_allclose(np.reshape(ev.xdot, (50, 4)), local.state_derivative(x, u),
                               rtol=1e-12)
    _, A, B = local.jacobians(x, u)
    np.testing.assert_allclose(np.reshape(ev.dfdx, (50, 4, 4)), A, rtol=1e-12)
    np.testing.assert_allclose(np.reshape(ev.dfdu, (50, 4, 2)), B, rtol=1e-12)

    heavier = ros_node.call(EvaluateDynamics, _srv("evaluate_dynamics"),
                            EvaluateDynamics.Request(
                                name="planar_manipulator", batch=50, x=x.ravel().tolist(),
                                u=u.ravel().tolist(), parameter_names=["m3"],
                                parameter_values=[12.0]), timeout=30)
    assert heavier.success
    np.testing.assert_allclose(np.reshape(heavier.xdot, (50, 4)),
                               local.state_derivative(x, u, {"m3": 12.0}), rtol=1e-12)

    controls = np.column_stack([np.linspace(25, -25, 6), np.linspace(-9, 9, 6)])
    sim = ros_node.call(Simulate, _srv("simulate"), Simulate.Request(
        name="planar_manipulator", x0=[0.0, 0.0, 0.0, 0.0], final_time=1.0, nodes=6,
        controls=controls.ravel().tolist(), samples=21), timeout=30)
    assert sim.success, sim.message
    traj = sim.trajectory
    assert list(traj.joint_names) == ["q1", "q2"] and len(traj.points) == 21
    last = traj.points[-1]
    assert last.time_from_start.sec == 1 and last.time_from_start.nanosec == 0
    assert sim.joint_reactions.layout.dim[0].size == 21
    assert np.isfinite(last.positions).all() and abs(last.positions[0]) > 0.01

    text = (MODELS_DIR / "planar_manipulator.graph").read_text()
    loaded = ros_node.call(LoadGraph, _srv("load_graph"), LoadGraph.Request(
        name="my_planar", graph_text=text, format=""), timeout=DERIVE_TIMEOUT)
    assert loaded.success, loaded.message
    assert list(loaded.coordinates) == ["q1", "q2"]
    names = ros_node.call(ListModels, _srv("list_models"), timeout=30)
    assert "my_planar" in names.names
    # a bare graph has no parameter values: they come with the request
    params = dict(zip(d.parameter_names, d.parameter_values))
    mine = ros_node.call(EvaluateDynamics, _srv("evaluate_dynamics"), EvaluateDynamics.Request(
        name="my_planar", batch=50, x=x.ravel().tolist(), u=u.ravel().tolist(),
        parameter_names=list(params), parameter_values=list(params.values())), timeout=30)
    assert mine.success, mine.message
    np.testing.assert_allclose(mine.xdot, ev.xdot, rtol=1e-12)


def test_model_server_rejects_bad_requests_and_keeps_serving(server, ros_node):
    text = (MODELS_DIR / "planar_manipulator.graph").read_text()
    bad_graph = text.replace("(4)=WELD", "(4)=CAM")
    r = ros_node.call(LoadGraph, _srv("load_graph"), LoadGraph.Request(
        name="broken", graph_text=bad_graph), timeout=30)
    assert not r.success and "edge 6" in r.message and "unknown joint type" in r.message

    r = ros_node.call(LoadGraph, _srv("load_graph"), LoadGraph.Request(
        name="cut", graph_text=text[:text.index("edge[8]") + 40]), timeout=30)
    assert not r.success and "truncated" in r.message

    osim = (MODELS_DIR / "arm26.osim").read_text()
    r = ros_node.call(LoadGraph, _srv("load_graph"), LoadGraph.Request(
        name="my_arm26", graph_text=osim.replace("<inertia>0.019281", "<inertia>nan"),
        format="osim"), timeout=30)
    assert not r.success and "Body r_ulna_radius_hand inertia" in r.message
    torus = osim.replace('<WrapCylinder name="TRI">', '<WrapTorus name="TRI">')
    end = torus.index("</WrapCylinder>", torus.index('<WrapTorus name="TRI">'))
    torus = torus[:end] + "</WrapTorus>" + torus[end + len("</WrapCylinder>"):]
    r = ros_node.call(LoadGraph, _srv("load_graph"), LoadGraph.Request(
        name="my_arm26", graph_text=torus, format=""), timeout=30)
    assert not r.success and "WrapTorus TRI on r_humerus: wrap type WrapTorus" in r.message

    r = ros_node.call(DescribeModel, _srv("describe_model"),
                      DescribeModel.Request(name="tripod"), timeout=30)
    assert not r.success and "unknown model 'tripod'" in r.message

    r = ros_node.call(EvaluateDynamics, _srv("evaluate_dynamics"), EvaluateDynamics.Request(
        name="planar_manipulator", batch=2, x=[0.0] * 7, u=[0.0] * 4), timeout=DERIVE_TIMEOUT)
    assert not r.success and "x has 7 values" in r.message and "8 expected" in r.message

    r = ros_node.call(EvaluateDynamics, _srv("evaluate_dynamics"), EvaluateDynamics.Request(
        name="planar_manipulator", batch=2, x=[0.0] * 8, u=[0.0] * 3), timeout=30)
    assert not r.success and "u has 3 values" in r.message

    r = ros_node.call(EvaluateDynamics, _srv("evaluate_dynamics"), EvaluateDynamics.Request(
        name="planar_manipulator", batch=1, x=[0.0, float("nan"), 0.0, 0.0], u=[0.0] * 2),
        timeout=30)
    assert not r.success and "x[1] is nan" in r.message
    r = ros_node.call(EvaluateDynamics, _srv("evaluate_dynamics"), EvaluateDynamics.Request(
        name="planar_manipulator", batch=1, x=[0.0] * 4, u=[0.0] * 2,
        parameter_names=["m2"], parameter_values=[float("inf")]), timeout=30)
    assert not r.success and "parameter 'm2' must be a finite number" in r.message
    r = ros_node.call(Simulate, _srv("simulate"), Simulate.Request(
        name="planar_manipulator", x0=[0.0] * 4, final_time=float("inf"), nodes=2,
        controls=[0.0] * 4), timeout=30)
    assert not r.success and "final_time must be a finite time of at least" in r.message
    r = ros_node.call(Simulate, _srv("simulate"), Simulate.Request(     # found by fuzzing
        name="planar_manipulator", x0=[0.0] * 4, final_time=5e-324, nodes=2,
        controls=[0.0] * 4), timeout=30)
    assert not r.success and "final_time must be a finite time of at least" in r.message

    r = ros_node.call(Simulate, _srv("simulate"), Simulate.Request(
        name="planar_manipulator", x0=[0.0] * 4, final_time=1.0, nodes=3,
        controls=[0.0] * 5), timeout=30)
    assert not r.success and "controls has 5 values" in r.message

    r = ros_node.call(Simulate, _srv("simulate"), Simulate.Request(
        name="planar_manipulator", x0=[0.0] * 4, final_time=-1.0, nodes=2,
        controls=[0.0] * 4), timeout=30)
    assert not r.success and "final_time must be a finite time of at least" in r.message

    # still serving, and correctly
    ok = ros_node.call(EvaluateDynamics, _srv("evaluate_dynamics"), EvaluateDynamics.Request(
        name="planar_manipulator", batch=1, x=[0.1, 0.2, 0.3, 0.4], u=[1.0, 2.0]), timeout=30)
    assert ok.success
    np.testing.assert_allclose(
        ok.xdot, load_builtin("planar_manipulator").state_derivative(
            np.array([0.1, 0.2, 0.3, 0.4]), np.array([1.0, 2.0]))[0], rtol=1e-12)
    assert server.is_running()


def test_model_server_simulates_bio_arm_with_muscles(server, ros_node):
    nodes = 5
    controls = np.tile([0.3, 0.1, 0.05, 0.02, 0.0], (nodes, 1))
    sim = ros_node.call(Simulate, _srv("simulate"), Simulate.Request(
        name="bio_arm", x0=[-np.pi / 1.8, np.pi / 10, 0.0, 0.0], final_time=0.3, nodes=nodes,
        controls=controls.ravel().tolist(), samples=16, parameter_names=["eff_load"],
        parameter_values=[5.0]), timeout=DERIVE_TIMEOUT)
    assert sim.success, sim.message
    forces = np.reshape(sim.muscle_forces.data, (16, 5))
    assert [d.size for d in sim.muscle_forces.layout.dim] == [16, 5]
    assert "biceps" in sim.muscle_forces.layout.dim[1].label
    assert (forces[:, :4] > 0).all() and np.allclose(forces[:, 4], 0.0)
    assert np.reshape(sim.joint_reactions.data, (16, -1)).shape[1] == 9


def test_a_slow_derivation_neither_blocks_the_server_nor_runs_for_ever(start_node, ros_node):
    """Derivations run in the server's child process within ``derive_timeout``: while one
    runs, the other services answer (list_models comes back before load_graph), and one
    that takes longer is stopped and reported; then the server serves a good request."""
    import time

    load_builtin("planar_manipulator")          # in this session's cache: read back fast
    server = start_node("arm_model", "model_server",
                        ros_args=["-p", "derive_timeout:=4.0"])
    server.wait_for_output("model server ready", timeout=60)
    # the five-muscle arm's graph under a name never derived before (a parameter renamed,
    # so no cache entry matches): deriving it takes well over 4 s here
    slow = (MODELS_DIR / "bio_arm.graph").read_text().replace("mass=m3", "mass=m3_renamed")
    client = ros_node.node.create_client(LoadGraph, _srv("load_graph"))
    assert client.wait_for_service(timeout_sec=30)
    t0 = time.monotonic()
    pending = client.call_async(LoadGraph.Request(name="slow_arm", graph_text=slow))
    time.sleep(0.5)
    listed = ros_node.call(ListModels, _srv("list_models"), timeout=30)
    assert "planar_manipulator" in listed.names and not pending.done()
    r = ros_node.wait_for_future(pending, timeout=60)
    assert not r.success and "derive_timeout (4 s): stopped" in r.message, r.message
    assert time.monotonic() - t0 < 30
    ros_node.node.destroy_client(client)
    ok = ros_node.call(EvaluateDynamics, _srv("evaluate_dynamics"), EvaluateDynamics.Request(
        name="planar_manipulator", batch=1, x=[0.1, 0.2, 0.3, 0.4], u=[1.0, 2.0]), timeout=60)
    assert ok.success, ok.message
    assert server.is_running()
