"""The OpenSim importer: what it builds from arm26.osim, and bad .osim input refused with a
message naming the element (never dropped silently). No derivation here (fast)."""
import math

import pytest
import yaml

from arm_model.errors import GraphError
from arm_model.graph.opensim_import import document_to_yaml, osim_to_document
from arm_model.graph.yaml_format import parse_yaml_graph
from arm_model.model import MODELS_DIR

ARM26 = (MODELS_DIR / "arm26.osim").read_text()


def _doc(text, **kw):
    kw.setdefault("wrap", "ignore")
    return osim_to_document(text, source="arm26.osim", **kw)


def test_arm26_becomes_a_graph_with_its_muscles_and_ranges():
    doc = _doc(ARM26, end_effector=("r_ulna_radius_hand", [0.0, -0.33, 0.0]))
    model = doc["model"]
    assert model["coordinates"] == ["r_shoulder_elev", "r_elbow_flex"]
    assert model["controls"] == ["TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort", "BRA"]
    assert model["coordinate_ranges"]["r_elbow_flex"] == pytest.approx([0.0, 2.26892803])
    lsd = [e for e in doc["edges"] if e["type"] == "spring_damper_actuator"]
    # 32 path points: each muscle runs from its first point through the others to its last
    assert sum(2 + len(e["via"]) for e in lsd) == 32
    tri = model["actuators"]["fTRIlong"]
    assert tri["law"] == "degroote2016" and tri["max_force"] == pytest.approx(798.52)
    assert tri["pennation"] == pytest.approx(0.20943951)
    revolutes = [e for e in doc["edges"] if e["type"] == "revolute"]
    assert len(revolutes) == 2
    assert math.isclose(sum(a * a for a in revolutes[0]["axis"]), 1.0, rel_tol=1e-6)
    bodies = [e for e in doc["edges"] if e["type"] == "body"]
    assert sorted(e["mass"] for e in bodies if e["mass"] != "eff_load") == pytest.approx(
        [1.534315, 1.864572])
    assert "wrapping ignored: TRIlong/TRI" in model["description"]
    # the YAML text parses back into the same graph
    graph, controls, section = parse_yaml_graph(document_to_yaml(doc))
    assert len(graph.edges) == len(doc["edges"]) and section["muscles"]
    assert graph.spanning_tree() is not None


def test_wrap_objects_are_imported_on_their_segments():
    doc = osim_to_document(ARM26, source="arm26.osim")
    wraps = {e["wraps"][0]["name"]: e["wraps"] for e in doc["edges"] if e.get("wraps")}
    tri = next(e for e in doc["edges"] if e.get("wraps") and len(e["wraps"]) == 3)
    assert [w["name"] for w in tri["wraps"]] == ["TRI", "TRIlonghh", "TRIlongglen"]
    assert tri["wraps"][0]["surface"] == "cylinder" and tri["wraps"][0]["length"] == 0.05
    assert "segments" not in tri["wraps"][0]                 # range -1 -1: every segment
    assert wraps["BIClonghh"][0]["segments"] == [2]           # range 2 3
    assert "wrapping ignored" not in doc["model"]["description"]


def _second(text, old, new):
    i = text.index(old, text.index(old) + 1)
    return text[:i] + new + text[i + len(old):]


def _after(text, anchor, old, new):
    i = text.index(old, text.index(anchor))
    return text[:i] + new + text[i + len(old):]


BAD = {
    "unknown joint type": (
        lambda t: _second(t.replace('<CustomJoint name="r_elbow">', '<BallJoint name="r_elbow">'),
                          "</CustomJoint>", "</BallJoint>"),
        r"BallJoint r_elbow: joint type BallJoint is not supported"),
    "missing body": (
        lambda t: t.replace("<socket_parent>/bodyset/r_ulna_radius_hand</socket_parent>",
                            "<socket_parent>/bodyset/r_femur</socket_parent>"),
        r"CustomJoint r_elbow: body 'r_femur' does not exist"),
    "NaN inertia": (
        lambda t: t.replace("<inertia>0.019281", "<inertia>nan"),
        r"Body r_ulna_radius_hand inertia: .* has a non-finite number"),
    "path point on no body": (
        lambda t: _after(t, 'name="BRA-P1"', "/bodyset/r_humerus</socket_parent_frame>",
                         "/bodyset/r_tibia</socket_parent_frame>"),
        r"BRA PathPoint BRA-P1: body 'r_tibia' does not exist"),
    "not XML": (lambda t: t[: len(t) // 3], r"not valid XML"),
    "not a model": (lambda t: "<Foo/>", r"no <Model> element"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_osim_names_the_element(case):
    mutate, message = BAD[case]
    text = mutate(ARM26)
    assert text != ARM26, "the mutation must change the file"
    with pytest.raises(GraphError, match=message):
        _doc(text)
