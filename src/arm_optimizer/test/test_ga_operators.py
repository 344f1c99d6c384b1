"""Selection, recombination, mutation and the convergence measures (thesis section 3.6.3)."""
import numpy as np
import pytest

from arm_optimizer.ga import operators as ops


def rng(seed=0):
    return np.random.default_rng(seed)


# -- dominance ---------------------------------------------------------------------------
def test_dominance_of_identical_population_is_one():
    pop = np.tile(rng().integers(0, 2, 40, dtype=np.uint8), (25, 1))
    assert ops.dominance(pop, 3) == 1.0


def test_dominance_of_complements_is_zero_and_random_is_about_half():
    a = rng().integers(0, 2, 64, dtype=np.uint8)
    pop = np.vstack([a, 1 - np.tile(a, (9, 1))])
    assert ops.dominance(pop, 0) == 0.0
    pop = rng(1).integers(0, 2, (200, 64), dtype=np.uint8)
    assert 0.4 < ops.dominance(pop, 0) < 0.6          # thesis: "between 0.40 and 0.60"


def test_dominance_is_the_normalised_hamming_similarity():
    best = np.zeros(10, dtype=np.uint8)
    other = best.copy()
    other[:3] = 1                                      # 3 of 10 bits differ
    assert ops.dominance(np.vstack([best, other]), 0) == pytest.approx(0.7)


# -- adaptive mutation rate ----------------------------------------------------------------
def test_mutation_rate_between_half_and_twice_the_set_rate():
    m0, i_max, d_max = 0.02, 20, 0.9
    rates = [ops.adaptive_mutation_rate(m0, D, i, i_max, d_max)
             for D in np.linspace(0, 1, 21) for i in range(0, 3 * i_max)]
    assert min(rates) == pytest.approx(m0 / 2)
    assert max(rates) == pytest.approx(2 * m0)
    assert all(m0 / 2 - 1e-15 <= r <= 2 * m0 + 1e-15 for r in rates)
    # half the set value for a random, improving population; twice at convergence
    assert ops.adaptive_mutation_rate(m0, 0.5, 0, i_max, d_max) == pytest.approx(m0 / 2)
    assert ops.adaptive_mutation_rate(m0, d_max, i_max, i_max, d_max) == pytest.approx(2 * m0)
    # grows with D and with I_same / I_max
    r = [ops.adaptive_mutation_rate(m0, D, 5, i_max, d_max) for D in (0.5, 0.6, 0.7, 0.8, 0.9)]
    assert all(b > a for a, b in zip(r, r[1:]))
    r = [ops.adaptive_mutation_rate(m0, 0.7, i, i_max, d_max) for i in range(0, i_max + 1, 5)]
    assert all(b > a for a, b in zip(r, r[1:]))


def test_mutation_flips_the_expected_number_of_bits():
    pop = np.zeros((100, 50), dtype=np.uint8)
    out, n = ops.mutate(rng(), pop, 0.02)
    assert np.count_nonzero(out) == n
    assert 60 < n < 140                              # Binomial(5000, 0.02): mean 100, sd 9.9
    assert np.count_nonzero(pop) == 0                # input untouched
    out, n = ops.mutate(rng(), pop, 0.0)
    assert n == 0 and not out.any()


# -- selection -----------------------------------------------------------------------------
def test_selection_discards_below_median_and_favours_the_fittest():
    F = np.arange(21, dtype=float)                   # fitness (higher is better); median 10
    p = ops.selection_probabilities(F, sigma=1.0)
    assert p.sum() == pytest.approx(1.0)
    assert np.all(p[F < np.median(F)] == 0)
    surv = p[F >= np.median(F)]
    assert np.all(np.diff(surv) > 0)                 # exponential in the shifted fitness
    assert surv[-1] / surv[0] == pytest.approx(np.e)   # best vs median: e**sigma
    # scale invariance: an affine change of the cost does not change the probabilities
    assert np.allclose(ops.selection_probabilities(1e6 * F - 3.0, 1.0), p)


def test_selection_ties_and_infinite_costs():
    F = np.full(10, -0.0097) + np.r_[0, 1e-18, 0, 2e-18, 0, 0, 0, 0, 0, 0]   # round-off ties
    p = ops.selection_probabilities(F, sigma=3.0)
    assert np.allclose(p, 0.1)
    F = np.r_[-np.inf, -np.inf, 1.0, 2.0, 3.0, 4.0]
    p = ops.selection_probabilities(F, 1.0)
    assert p[0] == 0 and p[1] == 0 and p.sum() == pytest.approx(1.0)


def test_roulette_follows_the_probabilities():
    p = np.array([0.0, 0.1, 0.2, 0.7])
    idx = ops.roulette(rng(), p, 20000)
    freq = np.bincount(idx, minlength=4) / 20000
    assert freq[0] == 0
    assert np.allclose(freq, p, atol=0.015)


def test_selected_population_always_has_a_top_performer():
    F = np.r_[np.zeros(99), 1e-9]                    # one best among 99 median ties
    for seed in range(50):
        chosen = ops.select(rng(seed), F, sigma=0.0, n=10)
        assert chosen.size == 10
        assert 99 in chosen
        assert np.all(F[chosen] >= np.median(F))


def test_elitism_reinserts_the_past_best_in_place_of_the_worst():
    bits = np.zeros((4, 3), dtype=np.uint8)
    y = np.zeros((4, 1))
    cost = np.array([5.0, 3.0, 9.0, 4.0])
    best_bits, best_y = np.ones(3, dtype=np.uint8), np.array([7.0])
    assert ops.reinsert_past_best(bits, y, cost, best_bits, best_y, 1.0) == 2
    assert cost[2] == 1.0 and bits[2].tolist() == [1, 1, 1] and y[2, 0] == 7.0
    # the new best equals (or beats) the past best: nothing reinserted
    cost = np.array([5.0, 1.0, 9.0, 4.0])
    assert ops.reinsert_past_best(bits, y, cost, best_bits, best_y, 1.0) == -1
    assert cost.tolist() == [5.0, 1.0, 9.0, 4.0]


# -- recombination -------------------------------------------------------------------------
def test_crossover_preserves_the_bits_of_each_position_across_the_pair():
    r = rng(3)
    parents = r.integers(0, 2, (40, 57), dtype=np.uint8)
    children, pairs = ops.recombine(r, parents, mean_crossovers=2.0, crossover_sd=1.0)
    assert pairs.shape == (20, 2)
    for a, b in pairs:
        # per position the pair's bits are a permutation of the parents' bits
        assert np.array_equal(np.sort(np.vstack([children[a], children[b]]), axis=0),
                              np.sort(np.vstack([parents[a], parents[b]]), axis=0))
        swapped = children[a] != parents[a]
        assert np.array_equal(children[a][swapped], parents[b][swapped])
    assert not np.array_equal(children, parents)


def test_crossover_masks_sequential_pairs_and_odd_counts_start_at_zero():
    r = rng(5)
    L = 30
    masks, k = ops.crossover_masks(r, 2000, L, mean_crossovers=2.5, crossover_sd=1.0)
    assert set(np.unique(k)) >= {1, 2, 3, 4}
    for m, kk in zip(masks, k):
        edges = np.flatnonzero(np.diff(np.r_[0, m.astype(int)]) != 0)   # where swaps toggle
        if kk % 2 == 1:
            assert m[0]                          # position 0 joins the list of points
            assert len(edges) == kk + 1          # 0 plus the kk points
        else:
            assert not m[0]
            assert len(edges) == kk


def test_crossover_count_is_blurred_around_the_mean():
    _, k = ops.crossover_masks(rng(7), 5000, 100, mean_crossovers=2.0, crossover_sd=0.3)
    assert k.mean() == pytest.approx(2.0, abs=0.03)
    assert set(np.unique(k)) == {1, 2, 3}
    assert 0.05 < np.mean(k != 2) < 0.15          # P(|N(0, 0.3)| > 0.5) = 0.096
    _, k = ops.crossover_masks(rng(7), 100, 100, mean_crossovers=2.0, crossover_sd=0.0)
    assert np.all(k == 2)
