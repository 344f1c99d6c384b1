"""The problem file's validation layer (problem_schema.py): every bad field is a ProblemError
that names the field's path and line, found before any model is loaded or solve started.

The reproducers are minimal edits of a built-in problem file (issue 12's classes: wrong
types, non-finite numbers, counts that would exhaust memory, settings out of range)."""
import copy

import numpy as np
import pytest
import yaml

from arm_optimizer.definitions import PROBLEMS_DIR, YAML_PROBLEMS, load_definition
from arm_optimizer.problem import ProblemError
from arm_optimizer.problem_schema import key_lines, validate

BASE = yaml.safe_load((PROBLEMS_DIR / "bio_reach.yaml").read_text())


def _edited(path, value):
    spec = copy.deepcopy(BASE)
    *parents, last = path.split(".")
    node = spec
    for key in parents:
        node = node[key]
    node[last] = value
    return yaml.safe_dump(spec, sort_keys=False)


BAD = [
    ("terminal", [1, 2], r"terminal \(line \d+\): must be a mapping"),
    ("x0", [[1], [2, 3]], r"x0 \(line \d+\): \[0\] must be a number"),
    ("params", [1, 2], r"params \(line \d+\): must be a mapping"),
    ("params.eff_load", float("nan"), r"params.eff_load \(line \d+\): must be finite"),
    ("nodes", float("nan"), r"nodes \(line \d+\): must be finite"),
    ("nodes", 1.8e301, r"nodes \(line \d+\): must be <= 2000"),
    ("nodes", 10.5, r"nodes \(line \d+\): must be a whole number"),
    ("steps_per_interval", 0, r"steps_per_interval \(line \d+\): must be >= 1"),
    ("model", ["arm"], r"model \(line \d+\): must be text"),
    ("controls.resolution", 0, r"controls.resolution \(line \d+\): must be > 0"),
    ("controls.upper", -5.0, r"controls \(line \d+\): lower \(-1.0\) must be below upper"),
    ("final_time.lower", 2.0, r"final_time \(line \d+\): lower \(2.0\) must be below"),
    ("terminal.kind", "teleport", r"terminal.kind \(line \d+\): must be one of end_effector"),
    ("objective.joint_reaction.weights", [[1.0, 2.0]],
     r"objective.joint_reaction \(line \d+\): weights has 1 rows for 2 joints"),
    ("objective.joint_reaction.weights", [[1.0], [2.0]],
     r"weights\[0\] \(line \d+\): must have 2 values"),
    ("path_constraints", [{"coordinate": "q2", "lower": 1.0}],
     r"path_constraints\[0\] \(line \d+\): missing 'upper'"),
    ("ga.mutation_rate", 5, r"ga.mutation_rate \(line \d+\): must be in \[0, 0.5\]"),
    ("ga.max_generations", float("nan"), r"ga.max_generations \(line \d+\): must be finite"),
    ("ga.population", float("inf"), r"ga.population \(line \d+\): must be finite"),
    ("ga.population", True, r"ga.population \(line \d+\): must be a number"),
    ("sqp.method", "simplex", r"sqp.method \(line \d+\): must be one of hybrid"),
    ("sqp.life_steps_per_interval", 0, r"sqp.life_steps_per_interval \(line \d+\): must be"),
    ("sqp.compiled", "yes please", r"sqp.compiled \(line \d+\): must be true or false"),
    ("task", 12, r"task \(line \d+\): must be <= 9, got 12"),
    ("sqp.barrier", "fast", r"sqp.barrier \(line \d+\): must be one of monotone, adaptive"),
    ("steps", 4, r"steps \(line \d+\): unknown key; known: .*steps_per_interval"),
    # found by bench/fuzz.py --target problem (a numpy broadcasting error before)
    ("controls.upper", [], r"controls.upper must be one number or 5 \(one per control"),
    ("controls.lower", [0.0, 0.0], r"controls.lower must be one number or 5"),
    ("terminal.target_posture", [int("1" * 400), 0.35],
     r"terminal.target_posture \(line \d+\): \[0\] must be finite, got a number of 400"),
    # issue 28: passed the schema, then the GA's encoding raised at the solve
    ("controls.upper", 1e20, r"controls: range \[-1, 1e\+20\] at resolution [0-9.]+ cannot be "
     r"encoded \(more than 62 bits"),
]


@pytest.mark.parametrize("path, value, message", BAD)
def test_bad_fields_are_named_with_their_line(path, value, message):
    with pytest.raises(ProblemError, match=message):
        load_definition(problem_yaml=_edited(path, value))


def test_the_line_named_is_the_fields_line():
    text = _edited("ga.mutation_rate", 5)
    with pytest.raises(ProblemError) as info:
        load_definition(problem_yaml=text)
    line = int(str(info.value).split("(line ")[1].split(")")[0])
    assert "mutation_rate" in text.splitlines()[line - 1]


@pytest.mark.parametrize("settings, message", [
    ({"mutation_rate": 5}, r"ga.mutation_rate: must be in \[0, 0.5\]"),
    ({"max_generations": float("nan")}, r"ga.max_generations: must be finite"),
    ({"steps_per_interval": 0}, "unknown settings"),
    ({"final_iterations": -1}, r"sqp.final_iterations: must be >= 0"),
])
def test_overrides_are_checked_like_the_file(settings, message):
    with pytest.raises(ProblemError, match=message):
        load_definition("planar_min_time", settings=settings)


def test_overridden_counts_and_loads_are_checked():
    with pytest.raises(ProblemError, match="nodes: must be <= 2000"):
        load_definition("planar_min_time", nodes=99999999999999999999)
    with pytest.raises(ProblemError, match="load must be a finite mass"):
        load_definition("bio_reach", load=float("nan"))
    # a goal's int64 seed below 0 reached numpy's generator (found by fuzzing the action)
    for seed in (-1, -2 ** 63):
        with pytest.raises(ProblemError, match="seed: must be a whole number from 0"):
            load_definition("schaffer_f6", seed=seed)


@pytest.mark.parametrize("name", YAML_PROBLEMS)
def test_every_built_in_problem_file_is_valid(name):
    """Valid as the loader reads it: with the problem it extends, if it names one."""
    from arm_optimizer.definitions import expand_extends

    text = (PROBLEMS_DIR / f"{name}.yaml").read_text()
    validate(expand_extends(yaml.safe_load(text), name, (name,)), name, text)


def test_fuzzed_fields_give_problem_errors_or_definitions():
    """Seeded mutation fuzzing: a random field of bio_reach's file replaced by a random
    value of another type; the loader either accepts it or raises ProblemError (never
    another exception)."""
    rng = np.random.default_rng(12)
    paths = [k for k in key_lines((PROBLEMS_DIR / "bio_reach.yaml").read_text())
             if "[" not in k and k != "model"]
    values = [None, True, -1, 0, 0.5, 1e308, float("nan"), float("-inf"), "x", [], [1, "a"],
              {"a": 1}, [[1, 2], [3]]]
    for _ in range(400):
        path = paths[rng.integers(len(paths))]
        value = values[rng.integers(len(values))]
        try:
            load_definition(problem_yaml=_edited(path, value))
        except ProblemError:
            pass


def test_command_line_refuses_bad_files_and_executors_with_status_2(tmp_path, capsys):
    from arm_optimizer.cli import main

    assert main(["planar_min_time", "--executor", "bogus"]) == 2
    assert "--executor: unknown executor spec 'bogus'" in capsys.readouterr().err
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes(b"name: caf\xe9\nmodel: planar_manipulator\n")
    assert main([str(bad)]) == 2
    assert "not UTF-8 text (byte 9)" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:          # argparse: arm_records.values' check
        main(["bio_reach", "--load", "nan"])
    assert e.value.code == 2
    assert "argument --load: must be a finite number" in capsys.readouterr().err


def test_problems_state_the_task_they_predict():
    """The thesis task a problem predicts is the problem file's ``task`` (section 5.2.4),
    carried into the solution's summary and its bag; no table of problem names."""
    from arm_optimizer.definitions import problem_task
    from arm_optimizer.solution import Solution
    assert [problem_task(p) for p in ("bio_reach", "bio_lift", "planar_min_time")] == [1, 7, None]
    d = load_definition("bio_lift")
    assert d.task == 7 and d.model == "bio_arm"
    s = Solution(name=d.name, method="hybrid", y=[], cost=0.0, final_time=0.7,
                 terminal_violation=0.0, wall_time=1.0, seed=0, success=True, reason="",
                 task=d.task, model=d.model)
    summary = s.summary()
    assert summary["task"] == 7 and summary["model"] == "bio_arm"
    assert summary["format"] == "arm_optimizer.result/1"
    # the summary is the record (arm_records.prediction), read back the same
    from arm_records.prediction import PredictionSummary
    assert PredictionSummary.from_dict(summary).to_dict() == summary


def test_the_reference_page_names_every_key_of_the_problem_file():
    """docs/problem_file.md documents every key the schema accepts (and every goal): a key
    added without its line in the reference fails here."""
    from pathlib import Path

    from arm_optimizer.goals import GOALS
    from arm_optimizer.problem_schema import SCHEMA, ListOf, Mapping

    doc = (Path(__file__).resolve().parents[3] / "docs" / "problem_file.md").read_text()
    missing = []

    def walk(schema, path):
        if isinstance(schema, ListOf):
            schema = schema.item
        if not isinstance(schema, Mapping):
            return
        for key, sub in schema.fields.items():
            if f"`{key}`" not in doc and f".{key}`" not in doc and f"`{path}{key}" not in doc:
                missing.append(path + key)
            walk(sub, f"{path}{key}.")

    walk(SCHEMA, "")
    missing += [g for g in GOALS if f"`{g}`" not in doc]
    assert not missing, f"docs/problem_file.md does not name {missing}"
