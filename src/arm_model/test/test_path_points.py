"""Conditional and moving via points (OpenSim's ConditionalPathPoint and MovingPathPoint).

Ground truth: OpenSim 4.6 itself on data/pendulum_conditional.osim and
data/pendulum_moving.osim (written by OpenSim's API, data/make_pendulums.py), path lengths
summed here from the node positions, and cubic polynomials (which the Forsythe-Malcolm-Moler
spline reproduces exactly).

OpenSim's computeMomentArm disagrees with the derivative of its own path length where a
MovingPathPoint moves (by about 1 cm on the moving fixture, while its lengthening speeds agree
with ours to 1e-16): the moving fixture's moment arms are checked against central differences
of OpenSim's lengths instead.
"""
import pathlib
import sys

import numpy as np
import pytest

from arm_model.errors import GraphError
from arm_model.graph.yaml_format import graph_to_yaml
from arm_model.model import load_graph_text, load_osim_file, osim_yaml_text, parse_graph

_BENCH = pathlib.Path(__file__).resolve().parents[3] / "bench"
if str(_BENCH) not in sys.path:
    sys.path.insert(0, str(_BENCH))

import opensim_reference as orf  # noqa: E402

FIXTURE = pathlib.Path(__file__).parent / "data" / "pendulum_conditional.osim"
MOVING = pathlib.Path(__file__).parent / "data" / "pendulum_moving.osim"
LO, HI = 0.6, 1.8          # the ConditionalPathPoint's range (elbow_angle, rad)


@pytest.fixture(scope="module")
def pendulum():
    return load_osim_file(FIXTURE, {"name": "pendulum_conditional"})


def _states(model, count=300, seed=11):
    rng = np.random.default_rng(seed)
    lo = np.array([model.coordinate_ranges[c][0] for c in model.coordinates])
    hi = np.array([model.coordinate_ranges[c][1] for c in model.coordinates])
    q = rng.uniform(lo, hi, (count, 2))
    # on the range's ends, just inside OpenSim's 1e-5 widening and just outside it
    q[:8, 1] = [LO, HI, LO - 1e-9, HI + 1e-9, LO - 2e-5, HI + 2e-5, LO + 1e-3, HI - 1e-3]
    return q, rng.uniform(-3.0, 3.0, (count, 2)), rng.uniform(0.0, 1.0, (count, 1))


def test_import_keeps_the_condition(pendulum):
    _, text = osim_yaml_text(FIXTURE.read_text(), FIXTURE.name)
    assert "coordinate: elbow_angle" in text and "range: [0.59999" in text
    graph = parse_graph(text, name="pendulum")[0]
    again = graph_to_yaml(parse_graph(graph_to_yaml(graph), name="pendulum")[0])
    assert again == graph_to_yaml(graph)            # the YAML form round-trips


def test_path_skips_the_point_outside_its_range(pendulum):
    q, qd, a = _states(pendulum)
    P = pendulum.node_positions(q)
    nodes = pendulum.nodes
    # origin 7, conditional point 8, insertion 9 (the imported graph's nodes)
    at = {n: P[:, nodes.index(n)] for n in (7, 8, 9)}
    on = (q[:, 1] >= LO - 1e-5) & (q[:, 1] <= HI + 1e-5)
    via = np.linalg.norm(at[8] - at[7], axis=1) + np.linalg.norm(at[9] - at[8], axis=1)
    straight = np.linalg.norm(at[9] - at[7], axis=1)
    expected = np.where(on, via, straight)
    length = pendulum.muscle_state(np.hstack([q, qd]), a)["lengths"][:, 0]
    np.testing.assert_allclose(length, expected, atol=1e-14)
    assert 0.2 < on.mean() < 0.8 and (via - straight)[on].max() > 1e-3


@pytest.mark.skipif(not orf.available(), reason="opensim is in requirements.txt")
def test_equals_opensim_on_both_sides_of_the_switch(pendulum):
    q, qd, a = _states(pendulum)
    ref = orf.OpenSimReference(FIXTURE, wraps=False)
    out = ref.evaluate(q, qd, a)
    ms = pendulum.muscle_state(np.hstack([q, qd]), a)
    for key in ("lengths", "velocities", "moment_arms"):
        np.testing.assert_allclose(ms[key], out[key], atol=1e-12, err_msg=key)
    np.testing.assert_allclose(pendulum.mass_matrix(q), out["M"], atol=1e-12)
    assert np.abs(ms["forces"] - out["tensions"]).max() < 2e-4 * ref.max_forces.max()


GRAPH = """
name: conditional
nodes: 6
datum: 1
edges:
  - {number: 1, from: 1, to: 2, type: revolute}
  - {number: 2, from: 2, to: 3, type: arm, coords: [0.3, 0, 0]}
  - {number: 3, from: 3, to: 4, type: revolute}
  - {number: 4, from: 1, to: 2, type: body, mass: 1, inertia: [[0, 0, 0], [0, 0, 0], [0, 0, 0.01]]}
  - {number: 5, from: 1, to: 4, type: body, mass: 1, inertia: [[0, 0, 0], [0, 0, 0], [0, 0, 0.01]]}
  - {number: 6, from: 2, to: 5, type: arm, coords: [0.29, 0.03, 0]}
  - {number: 7, from: 4, to: 6, type: arm, coords: [0.05, 0.02, 0]}
  - {number: 8, from: 1, to: 6, type: spring_damper_actuator, stiffness: 10, VIA}
"""


@pytest.mark.parametrize("via, message", [
    ("via: [{node: 5, coordinate: nowhere, range: [0, 1]}]", "unknown coordinate 'nowhere'"),
    ("via: [{node: 5, coordinate: q2, range: [1, 0]}]", "lower above upper"),
    ("via: [{node: 5, coordinate: q2, range: [0, .nan]}]", "two finite numbers"),
    ("via: [{node: 5, coordinate: q2}]", "takes node, coordinate and range"),
    ("via: [{node: 99, coordinate: q2, range: [0, 1]}]", "via node 99 out of range"),
    ("via: [true]", "node numbers or conditional via points"),
    ("via: [{node: 5, coordinate: q2, range: [0, 1]}], wraps: [{name: c, surface: cylinder, "
     "node: 3, radius: 0.01}]", "conditional via points and wrapping surfaces"),
])
def test_bad_conditional_via_points_are_named(via, message):
    text = GRAPH.replace("VIA", via)
    with pytest.raises(GraphError, match="edge 8") as err:
        load_graph_text(text, name="conditional", cache=False)
    assert message in str(err.value)


def test_importer_names_what_it_refuses():
    text = FIXTURE.read_text()
    first = text.replace('<PathPoint name="origin">', '<ConditionalPathPoint name="origin">',
                         1).replace("</PathPoint>", "</ConditionalPathPoint>", 1)
    with pytest.raises(GraphError, match="ConditionalPathPoint origin: a conditional point "
                                         "must lie between"):
        osim_yaml_text(first, "first.osim")
    unknown = text.replace("/jointset/elbow/elbow_angle", "/jointset/elbow/wrist_angle")
    with pytest.raises(GraphError, match="coordinate 'wrist_angle' does not exist"):
        osim_yaml_text(unknown, "unknown.osim")
    other = text.replace("ConditionalPathPoint", "PathActuatorPoint")
    with pytest.raises(GraphError, match="PathActuatorPoint over_elbow: only PathPoint, "
                                         "ConditionalPathPoint and MovingPathPoint"):
        osim_yaml_text(other, "other.osim")
    moving = MOVING.read_text()
    for edits, message in (
            ((("<LinearFunction>", "<Sine>"), ("</LinearFunction>", "</Sine>")),
             "y_location Sine: function type not supported"),
            ((("/jointset/elbow/elbow_angle</socket_x", "/jointset/elbow/knee</socket_x"),),
             "x coordinate 'knee' does not exist"),
            ((("<x> 0 0.5 1 1.6 2.4</x>", "<x> 0 0.5 0.5 1.6 2.4</x>"),),
             "x values must increase strictly")):
        bad = moving
        for old, new in edits:
            assert old in bad, old
            bad = bad.replace(old, new, 1)
        with pytest.raises(GraphError, match=message):
            osim_yaml_text(bad, "bad.osim")


# ---- moving via points ---------------------------------------------------------------------


def test_fmm_spline_reproduces_cubics_and_is_c2():
    from arm_model.graph.coordinate_functions import CoordinateFunction, fmm_spline_coefficients

    rng = np.random.default_rng(4)
    x = np.sort(rng.uniform(-1.0, 2.0, 7))
    a = rng.normal(size=4)
    y = a[0] + a[1] * x + a[2] * x ** 2 + a[3] * x ** 3
    f = CoordinateFunction("simm_spline", "q", (tuple(x), tuple(y)))
    import sympy as sp
    fn = sp.lambdify(sp.Symbol("q", real=True), f.expression())
    t = np.linspace(x[0], x[-1], 101)
    np.testing.assert_allclose([float(fn(v)) for v in t],
                               a[0] + a[1] * t + a[2] * t ** 2 + a[3] * t ** 3, atol=1e-11)
    y2 = np.sin(3 * x)            # a general curve: interpolated, continuous to s''
    b, c, d = fmm_spline_coefficients(x, y2)
    h = np.diff(x)
    ends = y2[:-1] + h * (b[:-1] + h * (c[:-1] + h * d[:-1]))
    np.testing.assert_allclose(ends, y2[1:], atol=1e-12)
    np.testing.assert_allclose(b[:-1] + h * (2 * c[:-1] + 3 * h * d[:-1]), b[1:], atol=1e-11)
    np.testing.assert_allclose(2 * c[:-1] + 6 * h * d[:-1], 2 * c[1:], atol=1e-10)


@pytest.fixture(scope="module")
def moving():
    return load_osim_file(MOVING, {"name": "pendulum_moving"})


def test_moving_point_import_round_trips(moving):
    _, text = osim_yaml_text(MOVING.read_text(), MOVING.name)
    assert "moving: {x: {function: simm_spline, coordinate: elbow_angle" in text
    assert "clamp: [0.0, 2.4]" in text
    graph = parse_graph(text, name="pendulum")[0]
    again = graph_to_yaml(parse_graph(graph_to_yaml(graph), name="pendulum")[0])
    assert again == graph_to_yaml(graph)


@pytest.mark.skipif(not orf.available(), reason="opensim is in requirements.txt")
def test_moving_point_equals_opensim(moving):
    rng = np.random.default_rng(12)
    q = rng.uniform([-1.5, -0.3], [2.5, 2.7], (200, 2))      # also outside elbow's range
    qd = rng.uniform(-3.0, 3.0, (200, 2))
    a = rng.uniform(0.0, 1.0, (200, 1))
    ref = orf.OpenSimReference(MOVING, wraps=False)
    out = ref.evaluate(q, qd, a)
    ms = moving.muscle_state(np.hstack([q, qd]), a)
    # OpenSim clamps the coordinate to its range [0, 2.4] for the point's location
    np.testing.assert_allclose(ms["lengths"], out["lengths"], atol=1e-12)
    inside = (q[:, 1] > 1e-4) & (q[:, 1] < 2.4 - 1e-4)
    assert 0.6 < inside.mean() < 0.95
    np.testing.assert_allclose(ms["velocities"][inside], out["velocities"][inside], atol=1e-12)
    assert np.abs(ms["forces"] - out["tensions"])[inside].max() < 2e-4 * ref.max_forces.max()
    # moment arms against central differences of OpenSim's own lengths
    qi, ai = q[inside][:60], a[inside][:60]
    zero = np.zeros_like(qi)
    h = 1e-6
    ours = moving.muscle_state(np.hstack([qi, zero]), ai)["moment_arms"]
    for j in range(2):
        step = np.zeros(2)
        step[j] = h
        fd = -(ref.evaluate(qi + step, zero, ai)["lengths"]
               - ref.evaluate(qi - step, zero, ai)["lengths"]) / (2 * h)
        np.testing.assert_allclose(ours[:, :, j], fd, atol=1e-8)


@pytest.mark.parametrize("moving_text, message", [
    ("{x: {function: constant, value: 0.1}, y: {function: cubic, coordinate: q2}, "
     "z: {function: constant, value: 0}}", "unknown function 'cubic'"),
    ("{x: {function: constant, value: 0.1}, y: {function: linear, slope: 1, intercept: 0}, "
     "z: {function: constant, value: 0}}", "linear needs the name of its coordinate"),
    ("{x: {function: constant, value: 0.1}, z: {function: constant, value: 0}}",
     "moving needs the functions x, y and z"),
    ("{x: {function: simm_spline, coordinate: q2, x: [0, 1, 1], y: [0, 1, 2]}, "
     "y: {function: constant, value: 0}, z: {function: constant, value: 0}}",
     "x must increase strictly"),
    ("{x: {function: linear, coordinate: q7, slope: 1, intercept: 0}, "
     "y: {function: constant, value: 0}, z: {function: constant, value: 0}}",
     "unknown coordinate 'q7'"),
])
def test_bad_moving_arm_elements_are_named(moving_text, message):
    text = GRAPH.replace("VIA", "via: [5]").replace(
        "{number: 6, from: 2, to: 5, type: arm, coords: [0.29, 0.03, 0]}",
        "{number: 6, from: 2, to: 5, type: arm, moving: " + moving_text + "}")
    with pytest.raises(GraphError, match="edge 6") as err:
        load_graph_text(text, name="moving", cache=False)
    assert message in str(err.value)
