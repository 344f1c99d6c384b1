"""A result carries what it takes to reproduce it: the resolved problem file and the model
variant (issue 24)."""
import numpy as np
import pytest
import yaml

from arm_optimizer.definitions import load_definition
from arm_optimizer.resimulate import resimulate
from arm_optimizer.solver import solve
from arm_records.prediction import PredictionSummary


def test_resolved_definition_rebuilds_the_problem_with_every_override():
    d = load_definition("bio_reach", nodes=7, strict_bounds=True, load=1.5,
                        weights={"joint_reaction": 3.0, "terminal": 50.0},
                        muscle_law="hill", settings={"population": 6, "n_sqp": 3})
    text = yaml.safe_dump(d.resolved())
    again = load_definition(problem_yaml=text)
    p, q = d.problem, again.problem
    assert q.nodes == 7 and q.muscle_law == "hill"
    np.testing.assert_array_equal(q.lower, p.lower)
    np.testing.assert_array_equal(q.upper, p.upper)
    assert q.params == p.params and q.params["eff_load"] == 1.5
    assert q.terminal.weight == 50.0
    assert q.objective.spec() == p.objective.spec()
    assert q.objective.goal("joint_reaction").weight == 3.0
    assert again.ga["population"] == 6 and again.sqp["n_sqp"] == 3
    # the same design costs the same in both (same model variant, same goals)
    y = np.random.default_rng(0).uniform(p.lower, p.upper)
    assert q.cost(y) == pytest.approx(p.cost(y), rel=1e-12)
    v = d.model_variant
    assert v["muscle_law"] == "hill" and v["parameters"]["eff_load"] == 1.5
    assert v["activation_dynamics"] is False


def test_a_recorded_result_is_reproduced_from_its_record_alone():
    """Solve, write the summary as YAML, read it back, rebuild the problem from the record's
    definition and re-simulate the recorded controls adaptively: the terminal conditions
    hold as the solve reported."""
    text = ("extends: planar_min_time\nname: planar_hs\ntranscription: hermite_simpson\n"
            "steps_per_interval: 1\nnodes: 21\nga: {population: 16, max_generations: 1}\n")
    d = load_definition(problem_yaml=text, seed=2)
    s = solve(d)
    assert s.success, s.reason
    record = PredictionSummary.from_yaml(s.record().to_yaml())
    assert record.definition["transcription"] == "hermite_simpson"
    rebuilt = load_definition(problem_yaml=yaml.safe_dump(record.definition)).problem
    U, p = rebuilt.unpack(s.y)
    rs = resimulate(rebuilt, U[0], p[0])
    assert rs.success and rs.terminal_violation <= 1e-4
    assert record.model_variant["model"] == "planar_manipulator"
