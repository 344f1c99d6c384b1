"""arm_records: the formats the packages share (topic names, type store, stamps, layouts)."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from arm_records import layout, stamps, topics
from arm_records.interfaces import MOTION_COMPARISON_MSG
from arm_records.typestore import time_msg, typestore

SRC = Path(__file__).resolve().parents[2]


def test_interface_definition_matches_arm_interfaces():
    msg = SRC / "arm_interfaces" / "msg" / "MotionComparison.msg"
    assert msg.read_text() == MOTION_COMPARISON_MSG


def test_motion_comparison_round_trips_through_the_type_store():
    ts = typestore()
    T = ts.types
    m = T[topics.MOTION_COMPARISON](
        header=T["std_msgs/msg/Header"](stamp=time_msg(1_234_567_890_123), frame_id="plane"),
        **_motion_comparison_fields())
    back = ts.deserialize_cdr(ts.serialize_cdr(m, topics.MOTION_COMPARISON),
                              topics.MOTION_COMPARISON)
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == (1234, 567_890_123)
    assert back.task == 7 and list(back.joint_names) == ["q1", "q2"]
    np.testing.assert_array_equal(back.rms_error, [0.1, 0.2])


def _motion_comparison_fields():
    cls = typestore().types[topics.MOTION_COMPARISON]
    fields = {}
    for name, spec in cls.__dataclass_fields__.items():
        if name in ("header", "__msgtype__"):
            continue
        t = str(spec.type)
        if "ndarray" in t or "float64" in t and "[" in t:
            fields[name] = np.zeros(0)
        elif t.startswith("list"):
            fields[name] = []
        elif "bool" in t:
            fields[name] = False
        elif "int" in t:
            fields[name] = 0
        elif "float" in t:
            fields[name] = 0.0
        else:
            fields[name] = ""
    fields.update(task=7, joint_names=["q1", "q2"], rms_error=np.array([0.1, 0.2]))
    return fields


@pytest.mark.parametrize("t, expect", [
    (0.0, (0, 0)), (1.5, (1, 500_000_000)), (2.0000000004, (2, 0)),
    # the helpers this replaced computed nanosec = round(frac * 1e9) % 1e9 and sec =
    # floor(t): 0.9999999996 s became (0, 0), a second early
    (0.9999999996, (1, 0)), (-0.25, (-1, 750_000_000)),
])
def test_seconds_split_with_exact_carry(t, expect):
    assert stamps.split_seconds(t) == expect


def test_stamps_round_trip_exactly_on_any_clock():
    rng = np.random.default_rng(11)
    # small times and a 2026 wall clock (1.8e18 ns: beyond float64's integer precision)
    values = np.concatenate([rng.integers(0, 10 ** 12, 200),
                             rng.integers(1_700_000_000 * 10 ** 9, 1_900_000_000 * 10 ** 9, 200)])
    for ns in values.tolist():
        m = time_msg(ns)
        assert 0 <= m.nanosec < stamps.NS
        assert stamps.stamp_ns(m) == ns
        assert stamps.split_ns(ns) == (m.sec, m.nanosec)


def test_frame_times_round_each_frame_once():
    t = stamps.frame_times_ns(24001, 80.0, offset_s=1.0)
    assert t.dtype == np.int64 and t[0] == 1_000_000_000
    assert t[-1] == 1_000_000_000 + 300 * stamps.NS            # no drift over 5 minutes
    assert set(np.diff(t).tolist()) == {12_500_000}
    t3 = stamps.frame_times_ns(4, 3.0)
    assert t3.tolist() == [0, 333_333_333, 666_666_667, 1_000_000_000]
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="rate must be a positive number"):
            stamps.frame_times_ns(3, bad)
    with pytest.raises(ValueError, match="time must be finite"):
        stamps.seconds_to_ns(float("nan"))


def test_layout_labels_and_strides():
    dims = layout.dimensions((30, 8), ["sample", layout.named("channel", ["a", "b,c"])])
    assert dims == [("sample", 30, 240), ("channel:a,b_c", 8, 8)]
    assert layout.names_of(dims[1][0]) == ["a", "b_c"]
    assert layout.names_of("sample") == [] and layout.names_of(None) == []
    with pytest.raises(ValueError, match="1 labels for 2 dimensions"):
        layout.dimensions((2, 3), ["x"])
    T = typestore().types
    data = np.arange(6.0).reshape(2, 3)
    m = layout.multiarray(T, data, ["row", layout.named("col", "xyz")])
    back = typestore().deserialize_cdr(typestore().serialize_cdr(m, topics.FLOAT64_ARRAY),
                                       topics.FLOAT64_ARRAY)
    assert [(d.label, d.size, d.stride) for d in back.layout.dim] == [
        ("row", 2, 6), ("col:x,y,z", 3, 3)]
    np.testing.assert_array_equal(np.asarray(back.data).reshape(2, 3), data)


def test_node_relative_names():
    assert topics.relative(topics.PLAYER_DONE, topics.PLAYER_NODE) == "~/done"
    assert topics.relative(topics.OPTIMIZE_ACTION, topics.OPTIMIZER_NODE) == "~/optimize"
    assert topics.relative(topics.model_service("simulate"), topics.MODEL_NODE) == "~/simulate"
    with pytest.raises(ValueError, match="not an interface of node compare_node"):
        topics.relative(topics.PLAYER_DONE, topics.COMPARE_NODE)


def _names():
    out = [v for k, v in vars(topics).items() if k.isupper() and isinstance(v, str)
           and v.startswith("/")]
    out += [topics.compare_arm(w) for w in ("predicted", "observed")]
    out += [topics.compare_joint_states("observed", sd=True)]
    return sorted(set(out))


def test_every_topic_name_is_spelled_in_one_module():
    """The drift guard: no package module (cores and nodes; tests excluded) spells a topic,
    service or action name of arm_records.topics itself; each takes it from there. (A
    docstring may mention a name; only string literals in code count.)"""
    import ast
    offenders = []
    names = set(_names()) | {"~/" + n.rsplit("/", 1)[1] for n in _names()
                             if n.count("/") == 2 and not n.startswith(("/mocap/", "/optimizer/",
                                                                        "/compare/"))}
    for path in sorted(SRC.glob("arm_*/arm_*/**/*.py")):
        if path.is_relative_to(SRC / "arm_records"):
            continue
        tree = ast.parse(path.read_text())
        docstrings = {id(n.body[0].value) for n in ast.walk(tree)
                      if isinstance(n, (ast.Module, ast.FunctionDef, ast.ClassDef,
                                        ast.AsyncFunctionDef))
                      and n.body and isinstance(n.body[0], ast.Expr)
                      and isinstance(n.body[0].value, ast.Constant)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                    and id(node) not in docstrings and node.value in names:
                offenders.append(f"{path.relative_to(SRC)}:{node.lineno} {node.value}")
    assert not offenders, "topic names spelled outside arm_records.topics:\n" + \
        "\n".join(offenders)


def test_message_types_of_the_bag_topics():
    assert all(re.fullmatch(r"[a-z_]+/msg/[A-Za-z0-9]+", t)
               for t in {**topics.MOCAP_TOPICS, **topics.OPTIMIZER_TOPICS}.values())
    ts = typestore()
    for typ in {**topics.MOCAP_TOPICS, **topics.OPTIMIZER_TOPICS}.values():
        assert typ in ts.types
