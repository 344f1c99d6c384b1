"""The records (arm_records.session, .prediction, .motion): a round trip per record type
through plain data and YAML, their checks, and a seeded mutation fuzz of what a reader takes
from a bag (every mutated summary is read or refused with a RecordError, nothing else)."""
from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml

from arm_records.bagio import RecordError
from arm_records.motion import ObservedTrial, PredictedMotion
from arm_records.prediction import PredictionSummary
from arm_records.session import Movement, SessionSummary, TrialEntry


def movement(start=32, end=122, rate=80.0, offset=1.0):
    return Movement(start_frame=start, end_frame=end, start_time=start / rate,
                    end_time=end / rate, start_stamp=offset + start / rate,
                    end_stamp=offset + end / rate, performance_time=(end - start) / rate,
                    threshold=0.021, complete=True)


def entry(name="trial_001_task1", kind="task", task=1, mv=True):
    return TrialEntry(name=name, bag=name, kind=kind, number=1, task=task,
                      task_name="vertical_reach" if task else None, marker_file="c#001.cal",
                      emg_file="o#001.cal", recorded="1999-03-02 10:11:12", frames=201,
                      rate=80.0, duration=201 / 80.0, first_stamp=1.0, last_stamp=3.5,
                      movement=movement() if mv else None,
                      plane={"normal": [0.0, 0.0, 1.0], "rms_mm": 4.2},
                      segments_defined={"humerus": 1.0},
                      marker_residual_rms={"humerus": {"M5": 0.0012, "M6": None}},
                      warnings=["marker 7 hidden in 3 frames"])


def session():
    return SessionSummary(
        created_by="arm_mocap 0.1", stamp_offset=1.0, source="/data/s1",
        units={"length": "m"}, stamp_rule="k / rate + offset", marker_rate=80.0,
        topics={"planar": "/mocap/planar_angles"}, emg_rate=2400.0, emg_per_frame=30,
        emg_channels=["biceps_brachii", "triceps_brachii"],
        emg_offset={"source": "o#001", "values": [0.1, -0.2]}, markers=["M1", "M2"],
        angle_sequences="thesis", joint_angle_names=["shoulder_Z"], planar_names=["q1", "q2"],
        segments={"humerus": [5, 6, 7]}, joint_centres={"elbow": {"rms": 0.002}},
        joint_order=["elbow"], segment_lengths={"humerus": 0.3257, "forearm": 0.2845},
        calibration={"trial": "calibration"}, tasks={1: {"name": "vertical_reach"}},
        trials=[entry(), entry("calibration", kind="calibration", task=None, mv=False),
                entry("trial_002_task1", mv=False)],
        warnings=["one"])


def prediction():
    return PredictionSummary(
        problem="bio_reach", task=1, method="ga-sqp", final_time=0.702, cost=0.8043,
        terminal_violation=1e-9, success=True, reason="converged",
        objective_terms={"stress": 0.5, "time": None}, grid_violations={"defect": 1e-12},
        resimulated_violations={"terminal": 6.8e-6}, steps_per_interval=4, generations=3,
        objective_evaluations=120, gradient_evaluations=40, sqp_steps=30, local_solves=12,
        wall_time_s=92.0, seed=1, converged=True, cancelled=False,
        coordinates=["q1", "q2"], controls=["u1", "u2"])


def predicted():
    t = np.linspace(0.0, 0.7, 11)
    q = np.column_stack([t, t ** 2])
    return PredictedMotion(source="pred", t=t, q=q, joint_names=["q1", "q2"], qd=2 * q,
                           controls=np.column_stack([t, -t]), control_names=["u1", "u2"],
                           feedback={"best_cost": np.array([2.0, 1.0, np.nan])},
                           summary=prediction(), problem="bio_reach", task=1,
                           warnings=["w"])


def observed():
    t = 1.0 + np.arange(41) / 80.0
    return ObservedTrial(source="bag", name="trial_001_task1", t=t,
                         q=np.column_stack([np.sin(t), np.cos(t)]), joint_names=["q1", "q2"],
                         start=1.1, end=1.4, task=1, task_name="vertical_reach",
                         emg_t=np.arange(60) / 200.0, emg=np.ones((60, 2)),
                         emg_channels=["a", "b"],
                         segment_lengths={"humerus": 0.3, "forearm": 0.28},
                         movement_source="detected", warnings=["w"])


RECORDS = {"Movement": movement, "TrialEntry": entry, "SessionSummary": session,
           "PredictionSummary": prediction, "PredictedMotion": predicted,
           "ObservedTrial": observed}


def _same(a, b):
    """Plain data equal, NaN equal to NaN."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k])
                                                                    for k in a)
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return a == b and type(a) is type(b)


@pytest.mark.parametrize("name", sorted(RECORDS))
def test_round_trip_through_plain_data_and_yaml(name):
    rec = RECORDS[name]()
    d = rec.to_dict()
    back = type(rec).from_dict(yaml.safe_load(yaml.safe_dump(d)))
    assert _same(back.to_dict(), d)
    if rec.FORMAT:
        assert d["format"] == rec.FORMAT and next(iter(d)) == "format"
    assert type(back) is type(rec)


def test_session_summary_yaml_text_round_trips_and_finds_trials():
    s = session()
    back = SessionSummary.from_yaml(s.to_yaml())
    assert back.to_yaml() == s.to_yaml()
    assert isinstance(back.trials[0], TrialEntry) and isinstance(back.trials[0].movement,
                                                                 Movement)
    assert back.trial(trial_name="trial_002_task1").name == "trial_002_task1"
    assert back.trial(bag_name="calibration").kind == "calibration"
    assert back.trial(frames=201) is None                    # two task trials of 201 frames
    assert back.trials[0].movement.interval() == (1.4, 2.525)
    assert back.trials[2].movement is None and "movement" in back.trials[2].to_dict()


def test_arrays_come_back_as_arrays():
    back = PredictedMotion.from_dict(predicted().to_dict())
    assert isinstance(back.q, np.ndarray) and back.q.shape == (11, 2)
    assert isinstance(back.summary, PredictionSummary) and back.summary.task == 1
    assert math.isnan(back.feedback["best_cost"][2])
    assert back.final_time == 0.702
    obs = ObservedTrial.from_dict(observed().to_dict())
    assert obs.performance_time == pytest.approx(0.3) and obs.emg.shape == (60, 2)


@pytest.mark.parametrize("make, change, named", [
    (session, {"format": "arm_mocap.session/2"}, "format 'arm_mocap.session/2'"),
    (session, {"stamp_offset": "1.0"}, "SessionSummary.stamp_offset: expected float"),
    (session, {"stamp_offset": float("inf")}, "stamp_offset: must be finite"),
    (session, {"stamp_offset": 10 ** 400}, "too large for a float"),     # found by fuzzing
    (session, {"segment_lengths": {"humerus": -1}}, "humerus must be a positive length"),
    (session, {"colour": "red"}, "unknown field.*colour"),
    (prediction, {"task": 0}, "task number is 1 or more"),
    (prediction, {"task": True}, "PredictionSummary.task: expected int"),
    (prediction, {"final_time": -0.1}, "final_time: must be positive"),
    (prediction, {"problem": None}, "PredictionSummary.problem: is required"),
    (predicted, {"q": [[0.0, 1.0]]}, "q: has shape .*expected \\(11, columns\\)"),
    (predicted, {"t": [0.0, 0.0, 1.0]}, "t: must increase"),
    (predicted, {"control_names": ["u1"]}, "controls: has 2 columns for 1 names"),
    (observed, {"end": 1.0}, "end: 1.0 is not after start"),
    (observed, {"movement_source": "guessed"}, "movement_source"),
    (observed, {"emg_t": None}, "emg and emg_t go together"),
])
def test_bad_records_are_refused_naming_the_field(make, change, named):
    d = make().to_dict()
    d.update(change)
    if change.get("problem", 1) is None:
        del d["problem"]
        named = named.replace("is required", "is missing")
    with pytest.raises(RecordError, match=named):
        type(make()).from_dict(d, source="here")


def test_bad_trial_entries_name_the_trial():
    d = session().to_dict()
    d["trials"][1]["kind"] = "warmup"
    with pytest.raises(RecordError, match=r"trials\[1\].*TrialEntry.kind: 'warmup'"):
        SessionSummary.from_dict(d)
    d = session().to_dict()
    d["trials"][2]["name"] = d["trials"][0]["name"]
    with pytest.raises(RecordError, match="appear more than once"):
        SessionSummary.from_dict(d)
    d = session().to_dict()
    del d["trials"][0]["movement"]["start_frame"]
    with pytest.raises(RecordError, match="Movement.start_frame: is missing"):
        SessionSummary.from_dict(d)
    with pytest.raises(RecordError, match="not YAML"):
        SessionSummary.from_yaml("{{{")


# ----------------------------------------------------------------------------- fuzz
_VALUES = [None, True, 0, -1, 1.5, float("nan"), "x", [], [1, "a"], {}, {"a": 1}, 10 ** 30]


def _paths(d, prefix=()):
    """Every (path, container) into nested dicts/lists."""
    out = []
    items = d.items() if isinstance(d, dict) else enumerate(d)
    for k, v in items:
        out.append(prefix + (k,))
        if isinstance(v, (dict, list)):
            out.extend(_paths(v, prefix + (k,)))
    return out


def _mutate(d, rng):
    d = copy.deepcopy(d)
    paths = _paths(d)
    for _ in range(int(rng.integers(1, 4))):
        path = paths[int(rng.integers(len(paths)))]
        parent = d
        try:
            for k in path[:-1]:
                parent = parent[k]
            op = int(rng.integers(3))
            if op == 0 and isinstance(parent, dict):
                del parent[path[-1]]
            elif op == 1 and isinstance(parent, dict):
                parent[f"extra{int(rng.integers(9))}"] = _VALUES[int(rng.integers(len(_VALUES)))]
            else:
                parent[path[-1]] = _VALUES[int(rng.integers(len(_VALUES)))]
        except (KeyError, IndexError, TypeError):
            continue                  # an earlier mutation removed the way there
    return d


@pytest.mark.parametrize("name", sorted(RECORDS))
def test_fuzz_mutated_records_are_read_or_refused_with_a_record_error(name, seed=20261217,
                                                                      runs=150):
    """Seeded mutations of the plain data (a key removed, added or given another kind of
    value). The YAML text as a bag carries it is fuzzed byte by byte in tests/test_fuzz.py
    (targets session_summary, result_summary; longer: ``python bench/fuzz.py --target
    session_summary --minutes 10``)."""
    fuzz_records(name, np.random.default_rng([seed, sorted(RECORDS).index(name)]), runs)


def fuzz_records(name, rng, runs):
    good = RECORDS[name]().to_dict()
    cls = type(RECORDS[name]())
    refused = 0
    for _ in range(runs):
        d = _mutate(good, rng)
        try:
            rec = cls.from_dict(d)
        except RecordError:
            refused += 1
            continue
        # what is accepted is a record again: it writes and reads back the same
        again = cls.from_dict(yaml.safe_load(yaml.safe_dump(rec.to_dict())))
        assert _same(again.to_dict(), rec.to_dict())
    assert refused > 0                    # the mutations do reach the checks
    return refused
