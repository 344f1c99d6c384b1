"""bio_arm_3pt (the thesis's muscles with one via point each, Figure 6.1) and the
model-level pull-only check of bio_arm_3pt and arm26 (issue 9 acceptance).

Ground truth: the muscles' anatomical functions (the deltoid and biceps flex the shoulder,
the teres major extends it; biceps and brachioradialis flex the elbow, the triceps extends
it), and path lengths recomputed here from the node positions.
"""
import subprocess

import numpy as np
import pytest

from arm_model import moment_arms
from arm_model.model import load_builtin

#: anatomical sign of each muscle's moment arm about (q1 shoulder, q2 elbow); 0: not spanned
FUNCTION = {"deltoid": (+1, 0), "biceps": (+1, +1), "brachioradialis": (0, +1),
            "triceps": (0, -1), "teres_major": (-1, 0)}
#: via node of each muscle and the path's end nodes (bio_arm_3pt.graph.yaml)
PATHS = {"deltoid": (16, 19, 12), "biceps": (17, 20, 10), "brachioradialis": (11, 21, 18),
         "triceps": (14, 22, 9), "teres_major": (15, 23, 13)}


@pytest.fixture(scope="module")
def arm3():
    return load_builtin("bio_arm_3pt")


def _grid(model, per_axis):
    axes = [np.linspace(*model.coordinate_ranges[c], per_axis) for c in model.coordinates]
    return np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(axes), -1).T


def test_moment_arms_have_the_anatomical_sign_over_the_whole_range(arm3):
    q = _grid(arm3, 61)                       # includes every corner of the ranges
    x = np.hstack([q, np.zeros_like(q)])
    arms = arm3.muscle_state(x, np.ones(5))["moment_arms"]
    # the generated derivative equals central differences of the path length
    h = 1e-6
    for j in range(2):
        dq = np.zeros(2)
        dq[j] = h
        lp = arm3.muscle_state(np.hstack([q + dq, 0 * q]), np.ones(5))["lengths"]
        lm = arm3.muscle_state(np.hstack([q - dq, 0 * q]), np.ones(5))["lengths"]
        np.testing.assert_allclose(arms[:, :, j], -(lp - lm) / (2 * h), atol=1e-8)
    for k, muscle in enumerate(arm3.muscles):
        for j, sign in enumerate(FUNCTION[muscle]):
            r = arms[:, k, j]
            if sign == 0:
                assert np.abs(r).max() < 1e-12, (muscle, j)
            else:
                assert (sign * r).min() > 1e-4, (muscle, arm3.coordinates[j], r.min(), r.max())


def test_path_runs_through_its_via_point(arm3):
    rng = np.random.default_rng(3)
    lo = np.array([arm3.coordinate_ranges[c][0] for c in arm3.coordinates])
    hi = np.array([arm3.coordinate_ranges[c][1] for c in arm3.coordinates])
    q = rng.uniform(lo, hi, (200, 2))
    qd = rng.uniform(-5.0, 5.0, (200, 2))
    P = arm3.node_positions(q)
    at = {n: P[:, arm3.nodes.index(n), :] for n in arm3.nodes}
    ms = arm3.muscle_state(np.hstack([q, qd]), np.full(5, 0.5))
    for k, muscle in enumerate(arm3.muscles):
        a, v, b = PATHS[muscle]
        length = (np.linalg.norm(at[v] - at[a], axis=1) + np.linalg.norm(at[b] - at[v], axis=1))
        np.testing.assert_allclose(ms["lengths"][:, k], length, atol=1e-12)
        np.testing.assert_allclose(ms["velocities"][:, k],
                                   -np.einsum("bj,bj->b", ms["moment_arms"][:, k, :], qd),
                                   atol=1e-10)


def test_bodies_are_bio_arms_and_its_straight_muscles_change_sign(arm3):
    bio = load_builtin("bio_arm")
    q = _grid(arm3, 7)
    np.testing.assert_allclose(arm3.mass_matrix(q), bio.mass_matrix(q), atol=1e-14)
    ranges = dict(arm3.coordinate_ranges)
    flawed = moment_arms.sign_changes(moment_arms.sweep(bio, fallback_ranges=ranges))
    # the thesis's Figure 4.5 flaw: the triceps flexes the elbow late in its range
    assert ("triceps", "q2") in flawed and ("teres_major", "q1") in flawed
    assert moment_arms.sign_changes(moment_arms.sweep(arm3)) == []


def _pull_states(model, count, seed):
    """Random states with u in [0, 1], then every corner of the coordinate ranges with
    velocities 0 and +-20 rad/s and activations 0 and 1."""
    rng = np.random.default_rng(seed)
    n, m = model.n_q, model.n_u
    lo = np.array([model.coordinate_ranges[c][0] for c in model.coordinates])
    hi = np.array([model.coordinate_ranges[c][1] for c in model.coordinates])
    q = rng.uniform(lo, hi, (count, n))
    qd = rng.uniform(-20.0, 20.0, (count, n))
    u = rng.uniform(0.0, 1.0, (count, m))
    corners = np.array(np.meshgrid(*[[lo[i], hi[i]] for i in range(n)],
                                   indexing="ij")).reshape(n, -1).T
    speeds = np.array(np.meshgrid(*[[-20.0, 0.0, 20.0]] * n, indexing="ij")).reshape(n, -1).T
    extremes = [(c, s, np.full(m, a)) for c in corners for s in speeds for a in (0.0, 1.0)]
    q = np.vstack([q] + [e[0] for e in extremes])
    qd = np.vstack([qd] + [e[1] for e in extremes])
    u = np.vstack([u] + [e[2] for e in extremes])
    return np.hstack([q, qd]), u


@pytest.mark.parametrize("name", ["bio_arm_3pt", "arm26"])
def test_no_muscle_pushes_at_any_state_with_u_in_0_1(name, arm3):
    model = arm3 if name == "bio_arm_3pt" else load_builtin(name)
    x, u = _pull_states(model, 4000, seed=9)
    forces = model.muscle_state(x, u)["forces"]
    assert np.isfinite(forces).all()
    assert forces.min() >= 0.0, (name, forces.min())
    # and activation matters: full activation pulls harder than none at the same state
    x1 = x[:50]
    f0 = model.muscle_state(x1, np.zeros(model.n_u))["forces"]
    f1 = model.muscle_state(x1, np.ones(model.n_u))["forces"]
    assert (f1 >= f0).all() and (f1 - f0).max() > 100.0


def test_moment_arms_command_plots_and_names_bad_ranges(tmp_path):
    out = tmp_path / "arms.png"
    done = subprocess.run(["arm-model", "moment-arms", "bio_arm", "bio_arm_3pt", "--range",
                           "q1", "-1.75", "1.37", "--range", "q2", "0", "2.6", "-o", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20000
    lines = done.stdout.splitlines()
    assert any("bio_arm " in ln and "triceps" in ln and "CHANGES SIGN" in ln for ln in lines)
    assert not any("bio_arm_3pt" in ln and "CHANGES SIGN" in ln for ln in lines)
    bad = subprocess.run(["arm-model", "moment-arms", "bio_arm", "--range", "q1", "1", "0"],
                         capture_output=True, text=True, timeout=600)
    assert bad.returncode == 2 and "--range q1" in bad.stderr
