"""The arm26 problems load with strict activations, the coordinate ranges as path
constraints and a target the hand can reach (no solve here: a solve takes most of an hour, see
the problem files' status)."""
import numpy as np
import pytest

from arm_optimizer.definitions import load_definition
from arm_optimizer.problem import ProblemError


@pytest.mark.parametrize("name,load", [("arm26_reach", 0.0), ("arm26_lift", 5.0)])
def test_arm26_problem_definitions(name, load):
    d = load_definition(name)
    prob = d.problem
    model = prob.model
    assert model.name == "arm26" and prob.params["eff_load"] == load
    assert np.all(prob.control_lower == 0.0) and np.all(prob.control_upper == 1.0)
    limits = {model.coordinates[pc.index]: (pc.lower, pc.upper) for pc in prob.path_constraints}
    assert limits == {c: tuple(r) for c, r in model.coordinate_ranges.items()}
    x0 = prob.x0[:model.n_q]
    assert all(limits[c][0] <= q <= limits[c][1] for c, q in zip(model.coordinates, x0))
    # the target: the hand raised high above the shoulder
    start = model.end_effector(x0[None])[0]
    shoulder = model.node_positions(x0[None])[0, model.nodes.index(5)]
    target = prob.terminal.target
    assert target[1] > shoulder[1] + 0.2 and start[1] < shoulder[1] - 0.2
    # the lift's swing-first start (sqp.through) stays inside the joint limits
    for q in (d.sqp.get("through") or {}).get("postures", []):
        assert all(limits[c][0] <= v <= limits[c][1] for c, v in zip(model.coordinates, q))


def test_joint_limits_need_ranges():
    text = "name: p\nmodel: bio_arm\njoint_limits: coordinate_ranges\nx0: [0, 0, 0, 0]\n"
    with pytest.raises(ProblemError, match="model bio_arm has no coordinate ranges"):
        load_definition(problem_yaml=text)


def test_bio_reach_3pt_is_bio_reach_with_muscles_that_only_pull():
    """Same task, start, target and objective as bio_reach; pull-only activations in [0, 1]
    and bio_arm_3pt's ranges as joint limits; its cost at a feasible design is finite."""
    d, base = load_definition("bio_reach_3pt"), load_definition("bio_reach")
    prob, ref = d.problem, base.problem
    assert prob.model.name == "bio_arm_3pt"
    assert np.all(prob.control_lower == 0.0) and np.all(prob.control_upper == 1.0)
    np.testing.assert_array_equal(prob.x0, ref.x0)
    np.testing.assert_allclose(prob.terminal.target, ref.terminal.target, atol=1e-15)
    limits = {prob.model.coordinates[pc.index]: (pc.lower, pc.upper)
              for pc in prob.path_constraints}
    assert limits == {"q1": (-1.75, 1.37), "q2": (0.0, 2.6)}
    y = np.full(prob.n_vars, 0.3)
    y[-1] = 0.6
    ev = prob.evaluate(y)
    assert np.isfinite(ev.cost) and ev.terminal_violation > 0
