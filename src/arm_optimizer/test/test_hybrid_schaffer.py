"""Hybrid GA-SQP (thesis section 3.6.4) on Schaffer's F6 (section 3.7, eq. 3.47)."""
import numpy as np
import pytest
from scipy.optimize import check_grad

from arm_optimizer.executors import SerialExecutor
from arm_optimizer.ga import GAOptions
from arm_optimizer.ga.encoding import Encoding
from arm_optimizer.ga.engine import GeneticAlgorithm
from arm_optimizer.hybrid import HybridOptions, LifeEvaluator, optimize
from arm_optimizer.problems.schaffer import SchafferF6


# -- the benchmark problem ---------------------------------------------------------------
def test_schaffer_f6_values_and_gradient():
    p = SchafferF6(2)
    y = np.array([[0.0, 0.0], [np.pi, 0.0], [3.0, 4.0], [100.0, 100.0]])
    s = (y ** 2).sum(1)
    f_thesis = 0.5 - (np.sin(np.sqrt(s)) ** 2 - 0.5) / (1 + 0.001 * s) ** 2   # eq. 3.47
    assert np.allclose(SchafferF6.f(y), f_thesis, rtol=0, atol=1e-15)
    assert np.allclose(p.penalised_cost(y), 1 - f_thesis, atol=1e-15)
    assert p.penalised_cost(y)[0] == 0.0
    assert 0.990 < SchafferF6.f(y[1])[0] < 0.991          # the first ring, close to 1
    rng = np.random.default_rng(0)
    for n in (1, 2, 10):
        q = SchafferF6(n)
        for v in rng.uniform(-30, 30, (5, n)):
            assert check_grad(q.cost, lambda w: q.cost_and_gradient(w)[1], v) < 1e-6
        assert np.allclose(q.cost_and_gradient(np.zeros(n))[1], 0)
    assert p.solved(9e-6) and not p.solved(0.0098)
    assert p.lower.tolist() == [-100, -100] and p.resolution.tolist() == [0.01, 0.01]
    assert SchafferF6(2, bits=22).resolution[0] == pytest.approx(200 / (2 ** 22 - 1))


# -- the hybrid --------------------------------------------------------------------------
def test_hybrid_reaches_the_optimum_with_20_chromosomes():
    p = SchafferF6(2)
    r = optimize(p, GAOptions(population=20, seed=1), HybridOptions(), executor="serial")
    assert r.cost <= 1e-5 and p.solved(r.cost)
    assert np.linalg.norm(r.x) < 3.2e-3
    assert r.converged and r.reason in ("D > D_max", "I_same > I_max")
    assert r.final_sqp is not None and r.final_sqp["accepted"]
    assert r.sqp_steps > 0 and r.gradient_evaluations > 0
    assert r.evaluations < 3000


def test_hybrid_is_reliable_over_seeds_and_beats_the_ga_alone():
    p = SchafferF6(2)
    hy = [optimize(p, GAOptions(population=20, seed=s), HybridOptions(), executor="serial")
          for s in range(100, 112)]
    ga = [optimize(p, GAOptions(population=20, seed=s), HybridOptions(enabled=False),
                   executor="serial") for s in range(100, 112)]
    assert sum(p.solved(r.cost) for r in hy) >= 10       # measured about 97% (bench/)
    assert sum(p.solved(r.cost) for r in ga) == 0        # the GA alone never gets 1e-5
    assert np.median([r.cost for r in hy]) < np.median([r.cost for r in ga])


class Counting(SchafferF6):
    def __init__(self, n):
        super().__init__(n)
        self.n_cost = self.n_cg = self.n_rows = 0

    def cost(self, y):
        self.n_cost += 1
        return super().cost(y)

    def cost_and_gradient(self, y):
        self.n_cg += 1
        return super().cost_and_gradient(y)

    def penalised_cost(self, Y):
        self.n_rows += len(np.atleast_2d(Y))
        return super().penalised_cost(Y)


@pytest.mark.parametrize("penalty_free", [True, False])
def test_every_cost_evaluation_is_counted(penalty_free):
    p = Counting(2)
    p.penalty_free = penalty_free
    r = optimize(p, GAOptions(population=12, seed=3, max_generations=6), HybridOptions(),
                 executor="serial")
    assert r.gradient_evaluations == p.n_cg
    counted = p.n_cost + p.n_rows
    assert counted <= r.evaluations <= counted + p.n_cg
    if penalty_free:
        assert p.n_rows == 0
    else:
        assert p.n_rows == sum(h["new_chromosomes"] for h in r.history) + 1   # + final SQP


def test_lamarckian_mature_chromosomes_replace_the_infants():
    p = SchafferF6(2)
    o = GAOptions(population=8, seed=0)
    h = HybridOptions(n_sqp=5)
    ga = GeneticAlgorithm(p, o, LifeEvaluator(p, SerialExecutor(), o, h), lamarckian=True)
    enc = ga.encoding
    bits = enc.random_population(np.random.default_rng(0), 8)
    infants = bits.copy()
    y0 = enc.decode(infants)
    y, cost, n_new = ga.evaluate(bits, generation=0)
    assert n_new == 8
    assert np.all(cost < p.penalised_cost(y0))               # every life improved
    assert np.array_equal(bits, enc.encode(y))                # the mature chromosome replaced it
    assert not np.array_equal(bits, infants)
    assert np.allclose(cost, p.penalised_cost(y))            # fitness of the mature individual
    for k_inf, k_mat, c in zip(enc.keys(infants), enc.keys(bits), cost):
        assert ga.table.get(k_inf, 0).cost == c              # infant -> mature individual
        assert ga.table.get(k_mat, 0).cost <= c              # mature chromosome remembered
    evals = ga.evaluations
    ga.evaluate(infants.copy(), generation=1)                 # all known: no new life
    ga.evaluate(bits.copy(), generation=1)
    assert ga.evaluations == evals


def test_hybrid_handles_constraints_explicitly():
    from test_sqp import Quadratic
    p = Quadratic("linear")
    r = optimize(p, GAOptions(population=10, seed=0), HybridOptions(), executor="serial")
    assert np.allclose(r.x, [1.25, 0.25], atol=1e-5)
    assert p.inequality(r.x)[0] <= 1e-8


def test_final_sqp_feedback_phase():
    p = SchafferF6(2)
    phases = []
    optimize(p, GAOptions(population=20, seed=1), HybridOptions(), executor="serial",
             callback=lambda info: phases.append(info["phase"]))
    assert phases[0] == "ga" and phases[-1] == "final_sqp"
    assert set(phases) == {"ga", "final_sqp"}
