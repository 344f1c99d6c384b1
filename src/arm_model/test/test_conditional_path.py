"""Conditional via points (components.ConditionalVia; OpenSim's ConditionalPathPoint).

Ground truth: OpenSim 4.6 itself on data/pendulum_conditional.osim (written by OpenSim's API,
data/make_pendulum_conditional.py), and path lengths summed here from the node positions.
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
    moving = text.replace("ConditionalPathPoint", "MovingPathPoint")
    with pytest.raises(GraphError, match="MovingPathPoint over_elbow: only PathPoint and "
                                         "ConditionalPathPoint"):
        osim_yaml_text(moving, "moving.osim")
