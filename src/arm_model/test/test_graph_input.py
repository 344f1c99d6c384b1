"""Graph input: both formats, the spanning tree, and one clear error type for bad graphs."""
import re

import numpy as np
import pytest
import sympy as sp

from arm_model.errors import GraphError
from arm_model.graph.dynaflex import parse_dynaflex
from arm_model.graph.yaml_format import graph_to_yaml, parse_yaml_graph
from arm_model.mechanics.equations import derive


def test_planar_graph_loads_with_thesis_topology(planar_text):
    graph, controls = parse_dynaflex(planar_text)
    assert (graph.n_nodes, len(graph.edges), graph.datum) == (7, 11, 7)
    assert controls == ["T1", "T2"]
    tree = graph.spanning_tree()
    assert sorted(e.number for e in tree.branches) == [1, 2, 3, 4, 5, 6]
    assert sorted(e.number for e in tree.chords) == [7, 8, 9, 10, 11]
    A = graph.incidence_matrix()
    assert A.shape == (7, 11)
    assert (A.sum(axis=0) == 0).all() and (np.abs(A).sum(axis=0) == 2).all()
    # edge 2 runs from node 4 to node 3
    assert A[3, 1] == 1 and A[2, 1] == -1


def test_bio_arm_graph_loads(bio_text):
    graph, controls = parse_dynaflex(bio_text)
    assert (graph.n_nodes, len(graph.edges), graph.datum) == (18, 28, 1)
    assert controls == ["f20", "f21", "f22", "f23", "f24"]
    tree = graph.spanning_tree()
    assert len(tree.branches) == 17
    kinds = {e.number: e.component.code for e in graph.edges}
    assert [kinds[k] for k in (14, 15, 16)] == ["RV", "RV", "WELD"]
    assert {kinds[k] for k in range(20, 25)} == {"LSD"}
    assert {kinds[k] for k in (25, 26, 27)} == {"PD"}


def test_automatic_tree_puts_joints_in_the_tree(planar_text):
    text = re.sub(r"\(1\)=[YN],?", "", planar_text)
    graph, _ = parse_dynaflex(text)
    assert all(e.in_tree is None for e in graph.edges)
    tree = graph.spanning_tree()
    assert sorted(e.number for e in tree.branches) == [1, 2, 3, 4, 5, 6]


def _equations(graph, controls):
    eom = derive(graph, controls=controls)
    return eom.mass_matrix, eom.forcing


def test_yaml_form_gives_the_same_equations(planar_text):
    graph, controls = parse_dynaflex(planar_text)
    text = graph_to_yaml(graph, controls)
    graph2, controls2, _ = parse_yaml_graph(text)
    assert controls2 == controls
    M1, F1 = _equations(graph, controls)
    M2, F2 = _equations(graph2, controls2)
    assert sp.simplify(M1 - M2) == sp.zeros(2, 2)
    assert sp.simplify(F1 - F2) == sp.zeros(2, 1)


def _replace_once(text, old, new):
    assert text.count(old) >= 1, old
    return text.replace(old, new, 1)


BAD_DYNAFLEX = {
    "unknown component": (lambda t: _replace_once(t, "(3)=AE_R,",
                                                  "(3)=AE_X,"),
                          r"edge 1: unknown component \(3\)=AE_X"),
    "unknown joint": (lambda t: _replace_once(t, "(4)=WELD", "(4)=CAM"),
                      r"edge 6: unknown joint type"),
    "node out of range": (lambda t: _replace_once(t, "(2)=[4,5]", "(2)=[4,9]"),
                          r"edge 3: node 9 out of range 1..7"),
    "no datum": (lambda t: _replace_once(t, "Datum:=7;", ""), r"no Datum"),
    "datum not a node": (lambda t: _replace_once(t, "Datum:=7;", "Datum:=12;"),
                         r"datum 12 is not a node"),
    "tree with a cycle": (lambda t: _replace_once(t, "NOofedges:=11;", "NOofedges:=12;")
                          + "edge[12]:=table([(1)=Y,(2)=[7,2],(3)=AE_R,"
                            "(4)=table([coords=[1,0,0]])]);\n",
                          r"edge 12: tree has a cycle: edge 12 closes a loop through nodes"),
    "disconnected graph": (lambda t: _replace_once(t, "NOofnodes:=7;", "NOofnodes:=8;"),
                           r"disconnected: node\(s\) \[8\]"),
    "tree does not span": (lambda t: _replace_once(t, "edge[5]:=table([(1)=Y,",
                                                   "edge[5]:=table([(1)=N,"),
                           r"tree does not span the graph: node\(s\) \[3, 4, 5, 6\]"),
    "body in tree": (lambda t: _replace_once(t, "edge[8]:=table([(1)=N,",
                                             "edge[8]:=table([(1)=Y,"),
                     r"edge 8: BE_R edge flagged into the tree"),
    "edge count": (lambda t: _replace_once(t, "NOofedges:=11;", "NOofedges:=13;"),
                   r"NOofedges=13 but 11 edges"),
    "bad expression": (lambda t: _replace_once(t, "coords=[r3,0,0]", "coords=[r3,0,$]"),
                       r"edge 3: coords: not an expression"),
    "duplicate edge": (lambda t: t.replace("edge[3]:=", "edge[2]:=", 1),
                       r"edge 2: edge 2 defined twice"),
    # bounded work: a power of numbers is refused before sympy computes it (9^9^9 has
    # 3.7e8 digits), a node count is checked against the edges before anything is allocated
    "huge power": (lambda t: _replace_once(t, "mass=m2", "mass=9^9^9"),
                   r"edge \d+: mass: power too large in '9\^9\^9'"),
    "huge node count": (lambda t: _replace_once(t, "NOofnodes:=7;",
                                                "NOofnodes:=99999999999999999999;"),
                        r"99999999999999999999 nodes but 11 edges"),
}


@pytest.mark.parametrize("case", sorted(BAD_DYNAFLEX))
def test_bad_dynaflex_graph_raises_graph_error_naming_the_problem(planar_text, case):
    mutate, pattern = BAD_DYNAFLEX[case]
    with pytest.raises(GraphError, match=pattern) as info:
        graph, _ = parse_dynaflex(mutate(planar_text), source="planar.graph")
        graph.spanning_tree()
    assert str(info.value).startswith("planar.graph")


def test_error_names_the_line(planar_text):
    bad = _replace_once(planar_text, "(4)=WELD", "(4)=CAM")
    with pytest.raises(GraphError) as info:
        parse_dynaflex(bad)
    line = next(i for i, ln in enumerate(bad.splitlines(), 1) if "edge[6]" in ln)
    assert info.value.line == line and info.value.edge == 6
    assert f"line {line}" in str(info.value)


def test_truncated_text_names_the_line(planar_text):
    cut = planar_text[:planar_text.index("edge[8]") + 60]
    with pytest.raises(GraphError, match=r"line \d+.*(truncated|unexpected end)"):
        parse_dynaflex(cut)


def test_every_truncation_gives_graph_error_or_a_valid_graph(bio_text):
    """Cut the file anywhere: the reader either fails with GraphError or (at a statement
    boundary that leaves a complete graph) succeeds; it never raises anything else."""
    for cut in range(0, len(bio_text), 41):
        try:
            graph, _ = parse_dynaflex(bio_text[:cut])
            graph.spanning_tree()
        except GraphError as exc:
            assert str(exc)
        else:  # pragma: no cover - only the full text is complete
            pytest.fail(f"truncation at {cut} accepted")


BAD_YAML = {
    "unknown component": ("type: arm", "type: cam", r"edge 1: unknown component type 'cam'"),
    "node out of range": ("from: 4, to: 5", "from: 4, to: 9",
                          r"edge 3: node 9 out of range"),
    "no datum": ("datum: 7\n", "", r"no datum"),
    "not yaml": ("edges:", "edges: [", r"not valid YAML"),
    "huge node count": ("nodes: 7", "nodes: 1.8e+301", r"\d+ nodes but 11 edges"),
    "infinite node count": ("nodes: 7", "nodes: .inf", r"'nodes' and 'datum' must be integers"),
    "nan node count": ("nodes: 7", "nodes: .nan", r"'nodes' and 'datum' must be integers"),
    "huge power": ("mass: m1", "mass: 9^9^9", r"edge 7: mass: power too large"),
    # found by bench/fuzz.py --target yaml_graph (tracebacks before)
    "boolean coordinate": ("coords: [r1, 0, 0]", "coords: [r1, 0, true]",
                           r"edge 1: coords: True is not an expression"),
    "list as type": ("type: arm", "type: []",
                     r"edge 1: component type must be a name .* got a list"),
    "infinite coordinate": ("coords: [r1, 0, 0]", "coords: [.inf, 0, 0]",
                            r"edge 1: coords: inf is not a finite number"),
    "division by zero": ("mass: m1", "mass: 1/0", r"edge 7: mass: not a finite expression"),
    "boolean formula": ("mass: m1", "mass: 'True'", r"edge 7: mass: not a finite expression"),
}


@pytest.mark.parametrize("case", sorted(BAD_YAML))
def test_bad_yaml_graph_raises_graph_error(planar_text, case):
    graph, controls = parse_dynaflex(planar_text)
    text = graph_to_yaml(graph, controls)
    old, new, pattern = BAD_YAML[case]
    with pytest.raises(GraphError, match=pattern):
        g, _, _ = parse_yaml_graph(_replace_once(text, old, new), source="planar.yaml")
        g.spanning_tree()


@pytest.mark.parametrize("points, named", [
    ({"shoulder": 5}, "shoulder, elbow"),                 # no elbow
    ({"shoulder": 5, "elbow": 7, "wrist": 9}, "shoulder, elbow"),   # not a planar point
    ({"shoulder": "5", "elbow": 7}, "planar_points.shoulder"),       # not a node number
    ([5, 7], "shoulder, elbow"),
])
def test_bad_planar_points_are_named(points, named):
    """A model file's planar_points (arm_compare.planar measures q1, q2 from those nodes)."""
    from arm_model.model import ModelSpec

    with pytest.raises(GraphError, match=re.escape(named)):
        ModelSpec.from_dict({"name": "m", "planar_points": points})
    ok = ModelSpec.from_dict({"name": "m", "planar_points": {"shoulder": 5, "elbow": 7,
                                                             "hand": 42}})
    assert ok.planar_points == {"shoulder": 5, "elbow": 7, "hand": 42}


@pytest.mark.parametrize("section, named", [
    ({"muscles": {1e9: "x"}}, "muscles key"),                  # an edge beyond any graph
    ({"muscles": {"20": ["biceps"]}}, "muscles.20 must be a name"),
    ({"actuators": 1.5}, "actuators must be a mapping"),
    ({"coordinate_ranges": {"q1": 3}}, "coordinate_ranges.q1 must be [lower, upper]"),
    ({"coordinate_ranges": {"q1": [1.0, -1.0]}}, "lower 1.0 is above upper -1.0"),
    ({"coordinate_ranges": {"q1": [0, float("nan")]}}, "coordinate_ranges.q1 must be a "
                                                        "finite number"),
    ({"parameters": [1, 2]}, "parameters must be a mapping"),
    ({"parameters": {"m1": float("inf")}}, "parameters.m1 must be a finite number"),
    ({"parameters": {"m1": [1]}}, "parameters.m1 must be a number"),
    ({"control_bounds": {"u1": [0.0, 1.0, 2.0]}}, "control_bounds.u1 must be [lower, upper]"),
    ({"end_effector": 2 ** 70}, "end_effector must be an integer"),
    ({"end_effector": "hand"}, "end_effector must be an integer"),
    ({"coordinates": ["q1", "q1"]}, "coordinates must be a list of distinct names"),
    ({"controls": "u1"}, "controls must be a list of names"),
    ({"simplify": 2}, "simplify must be true, false or auto"),
    ([1, 2], "a model section is a mapping"),
])
def test_bad_model_sections_are_named(section, named):
    """Every value of a model section (a model file, a YAML graph's model:) is checked by
    arm_records.values before anything is derived: a GraphError naming the key."""
    from arm_model.model import ModelSpec

    with pytest.raises(GraphError, match=re.escape(named)):
        ModelSpec.from_dict({"name": "m", **section} if isinstance(section, dict)
                            else section)


def test_a_muscle_law_named_by_a_list_is_refused():
    from arm_model.graph.muscle_laws import muscle_law

    with pytest.raises(GraphError, match="actuators.m1: unknown muscle law"):
        muscle_law({"law": ["hill"]}, where="actuators.m1")
