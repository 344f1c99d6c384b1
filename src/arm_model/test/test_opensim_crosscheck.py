"""arm26 imported from OpenSim's .osim against OpenSim itself (bench/opensim_reference.py).

OpenSim runs with its wrapping surfaces switched off (arm26's built-in import ignores them,
as its description says) and its muscles replaced by DeGrooteFregly2016Muscle with a rigid
tendon. Tolerances: mass matrix, muscle lengths, lengthening speeds and moment arms to 1e-9
(same geometry, two engines); tensions to 2e-4 F_max (the law's documented departures from
the published curves for pull-only: the passive curve's offset, the softplus of f_V); the
inverse-dynamics force accordingly.
"""
import pathlib
import sys

import numpy as np
import pytest

pytest.importorskip("opensim")

_BENCH = pathlib.Path(__file__).resolve().parents[3] / "bench"
if str(_BENCH) not in sys.path:
    sys.path.insert(0, str(_BENCH))

import opensim_reference as orf  # noqa: E402

from arm_model.model import MODELS_DIR, load_builtin  # noqa: E402

N_STATES = 60


@pytest.fixture(scope="module")
def arm26():
    return load_builtin("arm26")


@pytest.fixture(scope="module")
def states(arm26):
    rng = np.random.default_rng(26)
    lo = np.array([arm26.coordinate_ranges[c][0] for c in arm26.coordinates])
    hi = np.array([arm26.coordinate_ranges[c][1] for c in arm26.coordinates])
    q = rng.uniform(lo, hi, (N_STATES, 2))
    q[:4] = [[lo[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]], [hi[0], lo[1]]]
    qd = rng.uniform(-3.0, 3.0, (N_STATES, 2))
    a = rng.uniform(0.0, 1.0, (N_STATES, 6))
    return q, qd, a


@pytest.fixture(scope="module")
def reference(states):
    ref = orf.OpenSimReference(MODELS_DIR / "arm26.osim", wraps=False)
    return ref, ref.evaluate(*states)


def test_names_and_order(arm26, reference):
    ref, _ = reference
    assert arm26.coordinates == ref.coordinate_names
    assert arm26.muscles == ref.muscle_names == arm26.controls


def test_mass_matrix_and_muscle_geometry_equal_opensim(arm26, states, reference):
    q, qd, a = states
    _, out = reference
    np.testing.assert_allclose(arm26.mass_matrix(q), out["M"], rtol=1e-9, atol=1e-12)
    ms = arm26.muscle_state(np.hstack([q, qd]), a)
    np.testing.assert_allclose(ms["lengths"], out["lengths"], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ms["velocities"], out["velocities"], rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(ms["moment_arms"], out["moment_arms"], rtol=1e-9, atol=1e-12)


def test_tensions_and_dynamics_equal_opensim(arm26, states, reference):
    q, qd, a = states
    ref, out = reference
    ms = arm26.muscle_state(np.hstack([q, qd]), a)
    fmax = np.array([m.get_max_isometric_force() for m in ref.muscles])
    np.testing.assert_array_less(np.abs(ms["forces"] - out["tensions"]), 2e-4 * fmax)
    # M q'' = F: holding the state (q'' = 0) takes -F
    F = arm26.forcing(q, qd, a)
    bound = 2e-4 * np.abs(out["moment_arms"]).transpose(0, 2, 1) @ fmax + 1e-9
    np.testing.assert_array_less(np.abs(-F - out["tau_id"]), bound)
