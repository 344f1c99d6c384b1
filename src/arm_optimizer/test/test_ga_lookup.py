"""Lookup table of past performances (thesis section 3.6.3)."""
import numpy as np

from arm_optimizer.ga import GAOptions
from arm_optimizer.ga.engine import CostEvaluator, GeneticAlgorithm
from arm_optimizer.ga.lookup import LookupTable
from arm_optimizer.executors import SerialExecutor
from arm_optimizer.problems.schaffer import SchafferF6


def test_pruning_keeps_n_g_to_2n_g_generations_and_at_most_2n_g_Np_entries():
    n_g, P = 3, 10
    t = LookupTable(n_g, P)
    sizes, spans = [], []
    for g in range(40):
        for i in range(P):                          # every generation P new chromosomes
            t.put(f"{g}-{i}".encode(), float(i), np.zeros(1), g)
        t.maybe_prune(g)
        lo, hi = t.generations_held()
        sizes.append(len(t))
        spans.append(hi - lo + 1)
    assert max(sizes) <= 2 * n_g * P
    assert min(spans[2 * n_g:]) >= n_g              # never fewer than n_g generations
    assert max(spans) <= 2 * n_g                    # never more than 2 n_g
    assert t.prunes > 0
    # pruning happens only when the table holds more than 2 n_g N_p entries
    t = LookupTable(n_g, P)
    for i in range(2 * n_g * P):
        t.put(str(i).encode(), 0.0, np.zeros(1), 0)
    assert t.maybe_prune(100) == 0 and len(t) == 2 * n_g * P
    t.put(b"one more", 0.0, np.zeros(1), 100)
    assert t.maybe_prune(100) == 2 * n_g * P and len(t) == 1


def test_a_hit_refreshes_the_generation():
    t = LookupTable(1, 1)
    t.put(b"a", 1.0, np.array([0.5]), 0)
    t.put(b"b", 2.0, np.array([0.7]), 0)
    assert t.get(b"a", 5).cost == 1.0
    t.put(b"c", 3.0, np.zeros(1), 5)
    t.maybe_prune(5)                                # > 2 entries: keep generation 5 only
    assert b"a" in t and b"c" in t and b"b" not in t
    assert t.get(b"zz", 5) is None
    assert t.hits == 1


class Counting(SchafferF6):
    """Schaffer F6 that counts the rows it really evaluates."""

    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self.rows = 0
        self.seen = []

    def penalised_cost(self, Y):
        Y = np.atleast_2d(Y)
        self.rows += len(Y)
        self.seen.extend(map(bytes, np.ascontiguousarray(Y).view(np.uint8).reshape(len(Y), -1)))
        return super().penalised_cost(Y)


def test_only_true_evaluations_are_counted_and_none_is_repeated_while_remembered():
    p = Counting(2)
    o = GAOptions(population=30, seed=4, max_generations=25, n_g=1000, i_max=1000, d_max=1.0)
    ga = GeneticAlgorithm(p, o, CostEvaluator(p, SerialExecutor(), o))
    r = ga.run()
    assert r.evaluations == p.rows
    total = 30 * (r.generations + 1)
    assert r.evaluations + r.lookups == total
    assert r.lookups > 0
    # with a table that never prunes, no design vector is evaluated twice
    assert len(set(p.seen)) == len(p.seen)
    assert sum(h["new_chromosomes"] for h in r.history) == r.evaluations
