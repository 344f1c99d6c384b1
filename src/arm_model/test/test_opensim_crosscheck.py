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

_BENCH = pathlib.Path(__file__).resolve().parents[3] / "bench"
if str(_BENCH) not in sys.path:
    sys.path.insert(0, str(_BENCH))

import opensim_reference as orf  # noqa: E402

pytestmark = pytest.mark.skipif(not orf.available(), reason="opensim is in requirements.txt")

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
    assert ref.max_forces.min() > 400.0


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
    fmax = ref.max_forces
    rel = np.abs(ms["forces"] - out["tensions"]) / fmax
    assert rel.max() < 2e-4, f"tension differs by {rel.max():.2e} F_max"
    assert np.abs(out["tensions"]).max() > 50.0     # the states load the muscles
    # M q'' = F: holding the state (q'' = 0) takes -F
    F = arm26.forcing(q, qd, a)
    bound = 2e-4 * np.abs(out["moment_arms"]).transpose(0, 2, 1) @ fmax + 1e-9
    excess = np.abs(-F - out["tau_id"]) / bound
    assert excess.max() < 1.0, f"inverse dynamics differs by {excess.max():.2f} x the bound"


def test_arm26_muscles_only_pull(arm26):
    """No tension below zero for activations in [0, 1]: random states over the coordinate
    ranges (and past them by 0.3 rad), fast speeds, and every corner of the ranges."""
    rng = np.random.default_rng(2603)
    lo = np.array([arm26.coordinate_ranges[c][0] for c in arm26.coordinates])
    hi = np.array([arm26.coordinate_ranges[c][1] for c in arm26.coordinates])
    q = rng.uniform(lo - 0.3, hi + 0.3, (5000, 2))
    qd = rng.uniform(-20.0, 20.0, (5000, 2))
    a = rng.uniform(0.0, 1.0, (5000, 6))
    corners = np.array([[x, y] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])])
    for speed in (-20.0, 0.0, 20.0):
        for act in (0.0, 1.0):
            q = np.vstack([q, corners])
            qd = np.vstack([qd, np.full((4, 2), speed)])
            a = np.vstack([a, np.full((4, 6), act)])
    T = arm26.muscle_state(np.hstack([q, qd]), a)["forces"]
    assert np.all(np.isfinite(T))
    assert T.min() >= 0.0
    assert T.max() > 100.0


def test_arm26_wrapped_derives_and_equals_opensim_over_its_cylinders(states):
    """arm26_wrapped, derived with all four wrapping surfaces (run_tests.sh derives it once
    into the run's cache, about 6 minutes), against OpenSim with its wrapping on: the mass
    matrix is OpenSim's; the muscles over no surface or only the TRI cylinder (TRIlat,
    TRImed, BRA, BICshort) have OpenSim's lengths to 0.1 mm and moment arms to 0.5 mm
    (measured: 0.02 mm and 0.21 mm); TRIlong and BIClong, over the ellipsoids, differ by
    construction (wrapping.py) and are only printed. Against the model's own lengths, the
    moment arms equal the central differences (the derivatives through the wraps are
    exact), the lengthening speeds are -moment arms . q'; no tension is negative."""
    model = load_builtin("arm26_wrapped")
    q, qd, a = states
    out = orf.OpenSimReference(MODELS_DIR / "arm26.osim", wraps=True).evaluate(q, qd, a)
    np.testing.assert_allclose(model.mass_matrix(q), out["M"], rtol=1e-9, atol=1e-12)
    ms = model.muscle_state(np.hstack([q, qd]), a)
    names = model.muscles
    cylinder = [names.index(n) for n in ("TRIlat", "TRImed", "BRA", "BICshort")]
    np.testing.assert_allclose(ms["lengths"][:, cylinder], out["lengths"][:, cylinder],
                               atol=1e-4)
    np.testing.assert_allclose(ms["moment_arms"][:, cylinder],
                               out["moment_arms"][:, cylinder], atol=5e-4)
    for name in ("TRIlong", "BIClong"):
        k = names.index(name)
        print(f"{name}: length differs from OpenSim's by up to "
              f"{np.abs(ms['lengths'][:, k] - out['lengths'][:, k]).max() * 1e3:.1f} mm")
    h = 1e-6
    for j in range(model.n_q):
        dq = np.zeros(model.n_q)
        dq[j] = h
        up = model.muscle_state(np.hstack([q + dq, qd]), a)["lengths"]
        down = model.muscle_state(np.hstack([q - dq, qd]), a)["lengths"]
        np.testing.assert_allclose(ms["moment_arms"][:, :, j], -(up - down) / (2 * h),
                                   atol=1e-8)
    np.testing.assert_allclose(ms["velocities"],
                               -np.einsum("bkn,bn->bk", ms["moment_arms"], qd), atol=1e-12)
    assert np.all(np.isfinite(ms["forces"])) and ms["forces"].min() >= 0.0
