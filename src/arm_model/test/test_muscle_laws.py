"""Muscle laws: eq. 2.1 and its smooth form, and the pull-only De Groote (2016) muscle, checked
against OpenSim's own curves (DeGrooteFregly2016Muscle) where OpenSim has them."""
import pathlib
import sys

import numpy as np
import pytest
import sympy as sp

from arm_model.errors import GraphError
from arm_model.graph.muscle_laws import (DeGroote2016, SmoothHill, ThesisHill,
                                         degroote_active_force_length,
                                         degroote_force_velocity,
                                         degroote_passive_force_length, muscle_law)

l, v, a = sp.symbols("l v a", real=True)


def _fn(expr, *args):
    return sp.lambdify(args, expr, "numpy")


_BENCH = pathlib.Path(__file__).resolve().parents[3] / "bench"
if str(_BENCH) not in sys.path:
    sys.path.insert(0, str(_BENCH))

import opensim_reference as orf  # noqa: E402


@pytest.mark.skipif(not orf.available(), reason="opensim is in requirements.txt")
def test_degroote_curves_equal_opensim():
    x = sp.Symbol("x", real=True)
    fl, fpe = _fn(degroote_active_force_length(x), x), _fn(degroote_passive_force_length(x), x)
    fv = _fn(degroote_force_velocity(x), x)
    lengths, speeds = np.linspace(0.3, 1.8, 31), np.linspace(-0.95, 0.95, 39)
    ref = orf.degroote_curves(lengths, speeds)
    np.testing.assert_allclose(fl(lengths), ref["f_L"], rtol=0, atol=1e-12)
    # no offset: OpenSim's subtracts exp(kPE (0.2 - 1) / e0) = 4.8e-3 and divides by
    # exp(kPE) less that: a difference below 9e-5 (1 + f_PE)
    assert np.all(np.abs(fpe(lengths) - ref["f_PE"]) < 9e-5 * (1 + ref["f_PE"]))
    np.testing.assert_allclose(fv(speeds), ref["f_V"], rtol=0, atol=1e-12)


def test_degroote_pulls_at_every_state():
    law = DeGroote2016(activation=a, max_force=sp.Float(800.0),
                       optimal_fiber_length=sp.Float(0.12),
                       tendon_slack_length=sp.Float(0.20), pennation=sp.Float(0.2))
    T = _fn(law.force(l, v), l, v, a)
    rng = np.random.default_rng(3)
    # lengths from far shorter than the tendon to twice the optimum, velocities up to +-5 v_max
    L = np.concatenate([rng.uniform(0.05, 0.6, 20000), [0.0, 0.2, 0.6]])
    V = np.concatenate([rng.uniform(-6.0, 6.0, 20000), [-6.0, 0.0, 6.0]])
    A = np.concatenate([rng.uniform(0, 1, 20000), [0.0, 1.0, 1.0]])
    tension = T(L, V, A)
    assert np.all(np.isfinite(tension))
    assert tension.min() >= 0.0
    # isometric at the optimal fibre length and full activation: F_max cos(a_opt) (1 + f_PE)
    iso = T(0.20 + 0.12 * np.cos(0.2), 0.0, 1.0)
    assert iso == pytest.approx(800.0 * np.cos(0.2) * (1 + np.exp(4.0 * -0.6 / 0.6)), rel=1e-6)


def test_smooth_hill_is_c1_and_close_to_eq_2_1():
    params = dict(activation=a, max_force=sp.Float(1000.0), rest_length=sp.Float(0.2),
                  max_velocity=sp.Float(20.0), alpha=sp.Float(0.5), beta=sp.Float(0.5))
    thesis, smooth = ThesisHill(**params), SmoothHill(**params)
    dT = sp.diff(smooth.force(l, v), l)
    slope = _fn(dT, l, v, a)
    # finite slope through the rest length, continuous on both sides
    ls = 0.2 + np.linspace(-1e-6, 1e-6, 11)
    values = slope(ls, 0.1, 1.0)
    assert np.all(np.isfinite(values)) and np.ptp(values) < 100.0   # N/m over 2 um
    # eq. 2.1's slope is unbounded there
    thesis_slope = _fn(sp.diff(thesis.force(l, v), l), l, v, a)
    assert abs(thesis_slope(0.2 + 1e-10, 0.1, 1.0)) > 1e6
    Tt, Ts = _fn(thesis.force(l, v), l, v, a), _fn(smooth.force(l, v), l, v, a)
    L = np.linspace(0.05, 0.35, 301)
    gap = np.abs(Tt(L, 0.0, 1.0) - Ts(L, 0.0, 1.0)) / 1000.0
    assert gap.max() <= 0.1 + 1e-12          # delta^alpha = 0.01^0.5
    assert Ts(0.2, 0.0, 1.0) == pytest.approx(Tt(0.2, 0.0, 1.0), rel=1e-12)


def test_law_records_name_their_errors():
    with pytest.raises(GraphError, match=r"actuators.f20: unknown muscle law 'thelen'"):
        muscle_law({"law": "thelen"}, where="actuators.f20")
    with pytest.raises(GraphError, match=r"missing \['optimal_fiber_length'\]"):
        muscle_law({"law": "degroote2016", "activation": "u1", "max_force": 100})
    with pytest.raises(GraphError, match=r"has no \['rest_length'\]"):
        muscle_law({"law": "degroote2016", "activation": "u1", "max_force": 100,
                    "optimal_fiber_length": 0.1, "rest_length": 0.2})
    with pytest.raises(GraphError, match=r"actuators.f1.max_force"):
        muscle_law({"law": "hill", "activation": "u1", "max_force": "2**", "rest_length": 1,
                    "max_velocity": 1, "alpha": 1, "beta": 1}, where="actuators.f1")
