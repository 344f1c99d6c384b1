"""The GA's driver loop (thesis section 3.6.3): improvement, elitism, convergence, callback."""
import numpy as np
import pytest

from arm_optimizer.ga import GAOptions
from arm_optimizer.hybrid import HybridOptions, optimize
from arm_optimizer.problems.schaffer import SchafferF6

GA_ONLY = HybridOptions(enabled=False)


def test_ga_alone_improves_schaffer_2d():
    p = SchafferF6(2)
    improved = []
    for seed in range(5):
        r = optimize(p, GAOptions(population=100, seed=seed), GA_ONLY, executor="serial")
        first = r.history[0]["best_cost"]
        assert r.cost <= first
        assert r.sqp_steps == 0 and r.gradient_evaluations == 0
        assert r.cost == pytest.approx(float(p.penalised_cost(r.x[None])[0]), abs=1e-15)
        improved.append(r.cost < first)
        assert r.cost < 0.1                         # better than the 9th ring (f > 0.9)
    assert sum(improved) >= 4
    # and clearly better than random search with as many evaluations
    rng = np.random.default_rng(0)
    rs = [p.penalised_cost(rng.uniform(-100, 100, (r.evaluations, 2))).min() for _ in range(5)]
    assert np.median([optimize(p, GAOptions(population=100, seed=s), GA_ONLY,
                               executor="serial").cost for s in range(5)]) < np.median(rs)


def test_best_cost_never_gets_worse_elitism():
    p = SchafferF6(3)
    r = optimize(p, GAOptions(population=16, seed=11, max_generations=40), GA_ONLY,
                 executor="serial")
    best = [h["best_cost"] for h in r.history]
    assert all(b <= a for a, b in zip(best, best[1:]))
    assert r.cost == best[-1]


def test_same_seed_same_result_and_different_seed_differs():
    p = SchafferF6(2)
    o = GAOptions(population=30, seed=5, max_generations=15)
    a = optimize(p, o, GA_ONLY, executor="serial")
    b = optimize(p, o, GA_ONLY, executor="serial")
    c = optimize(p, GAOptions(population=30, seed=6, max_generations=15), GA_ONLY,
                 executor="serial")
    assert np.array_equal(a.x, b.x) and a.evaluations == b.evaluations
    assert [h["best_cost"] for h in a.history] == [h["best_cost"] for h in b.history]
    assert not np.array_equal(a.x, c.x)


def test_convergence_reasons():
    p = SchafferF6(2)
    r = optimize(p, GAOptions(population=20, seed=1, max_generations=3, i_max=100,
                              d_max=1.0), GA_ONLY, executor="serial")
    assert (r.reason, r.converged, r.generations) == ("max_generations", False, 3)
    r = optimize(p, GAOptions(population=20, seed=1, i_max=2, d_max=1.0), GA_ONLY,
                 executor="serial")
    assert r.reason == "I_same > I_max" and r.converged
    assert r.history[-1]["i_same"] == 3
    r = optimize(p, GAOptions(population=20, seed=1, i_max=1000, d_max=0.8), GA_ONLY,
                 executor="serial")
    assert r.reason == "D > D_max" and r.converged and r.history[-1]["dominance"] > 0.8
    r = optimize(p, GAOptions(population=20, seed=1, max_evaluations=50, d_max=1.0),
                 GA_ONLY, executor="serial")
    assert r.reason == "max_evaluations" and not r.converged and r.evaluations >= 50


def test_callback_gets_feedback_every_generation_and_can_cancel():
    p = SchafferF6(2)
    seen = []

    def cb(info):
        seen.append(info)
        return False if info["generation"] == 4 else None

    r = optimize(p, GAOptions(population=20, seed=2), HybridOptions(), executor="serial",
                 callback=cb)
    assert r.reason == "cancelled" and r.cancelled and not r.converged
    assert [i["generation"] for i in seen] == [0, 1, 2, 3, 4]
    keys = {"generation", "best_cost", "best_y", "dominance", "mutation_rate", "evaluations",
            "gradient_evaluations", "sqp_steps", "elapsed", "i_same"}
    assert keys <= set(seen[-1])
    assert r.final_sqp is None                       # no final SQP after a cancel
    assert len(r.history) == 5 and r.generations == 4
    assert seen[-1]["evaluations"] == r.evaluations


def test_initial_population_seeds_the_first_chromosomes():
    p = SchafferF6(2)
    guess = np.array([[0.004, -0.002]])
    r = optimize(p, GAOptions(population=10, seed=0, initial_population=guess,
                              max_generations=0), GA_ONLY, executor="serial")
    assert r.cost < 1e-4
    assert np.all(np.abs(r.x - guess[0]) <= p.resolution)


def test_plain_binary_option_runs():
    p = SchafferF6(2)
    r = optimize(p, GAOptions(population=20, seed=3, gray_code=False, max_generations=10),
                 GA_ONLY, executor="serial")
    assert r.n_bits == 30 and np.isfinite(r.cost)
