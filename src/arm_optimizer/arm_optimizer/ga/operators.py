"""Genetic operators of section 3.6.3, vectorised over a (P, n_bits) uint8 population.

Every random choice comes from the ``np.random.Generator`` passed in (the driver's), so a run
is a function of its seed only.

Convergence measures
--------------------
``dominance`` (section 3.6.3, "Convergence Criteria"): "a normalized measure of every
chromosome's Hamming distance to the fittest chromosome, such that a value of 1 means all
chromosomes are identical to the fittest and a value of 0 means they are identically not
equal to the fittest",

    D = 1 - mean_{i != best} Hamming(c_i, c_best) / n_bits,

about 0.5 for a random population (the thesis: "between 0.40 and 0.60").

Both the selection pressure and the mutation rate are driven by two progress measures in
[0, 1] (``progress``):

    p_D = clip((D - 0.5) / (D_max - 0.5), 0, 1)     how far the population is from random
                                                   (D = 0.5) towards dominated (D = D_max)
    p_I = clip(I_same / I_max, 0, 1)                how long the best fitness has stayed
                                                   the same, relative to I_max

Mutation rate (section 3.6.3, "Mutation Technique": "the mutation rate is scaled as I_same
approaches the maximum number of iterations, I_max, with the same fitness and furthermore as
the population is dominated. Thus, at the point of convergence the mutation rate can reach up
to twice the set value and a minimum of half the value if the fittest shows almost no
dominance"):

    M = M_0 * 2 ** (p_D + p_I - 1)        in [M_0 / 2, 2 M_0]

i.e. half the set rate for a random population that is still improving, the set rate halfway,
twice the set rate at convergence (D = D_max and I_same = I_max).

Selection pressure (section 3.6.3, "Selection Process": "An exponential scaling is applied to
further separate the fitnesses based on the dominance (homogeneity of the population) and the
number of iterations where the fitness has remained the same in order to drive the method to
converge"): the survivors' shifted fitnesses, normalised to [0, 1],

    g_i = (F_i - F_median) / (F_best - F_median),

get roulette weights

    w_i = exp(sigma g_i),    sigma = sigma_0 (1 + p_D + p_I)       in [sigma_0, 3 sigma_0]

so the fittest is ``e**sigma`` times as likely to be drawn as the median chromosome: with the
default sigma_0 = 0.35, 1.4x for a fresh population, up to e**1.05 = 2.9x at convergence (a
gentle pressure: the median truncation already discards half the population, and stronger
pressure made small populations converge prematurely onto a ring of the Schaffer benchmark).
The normalisation makes selection independent of the scale of the cost (an affine change of J
selects the same chromosomes), which eq. 3.46's F_max and the penalty weights would otherwise
affect. Fitnesses equal to round-off (relative 1e-12) are ties: otherwise a population spread
over a set of equal optima (a ring) would be selected by amplified round-off noise.
"""
from __future__ import annotations

import numpy as np

RANDOM_DOMINANCE = 0.5


# -- convergence measures ----------------------------------------------------------------
def dominance(population: np.ndarray, best: int) -> float:
    """Normalised Hamming similarity of the population to chromosome ``best`` (1: all identical)."""
    pop = np.asarray(population)
    P, L = pop.shape
    if P <= 1 or L == 0:
        return 1.0
    others = np.delete(pop, best, axis=0)
    distance = np.count_nonzero(others != pop[best][None, :], axis=1)
    return float(1.0 - distance.mean() / L)


def progress(D: float, i_same: int, i_max: int, d_max: float) -> tuple[float, float]:
    """(p_D, p_I) in [0, 1]: progress of dominance towards D_max and of I_same towards I_max."""
    span = max(d_max - RANDOM_DOMINANCE, 1e-9)
    p_d = float(np.clip((D - RANDOM_DOMINANCE) / span, 0.0, 1.0))
    p_i = float(np.clip(i_same / max(i_max, 1), 0.0, 1.0))
    return p_d, p_i


def adaptive_mutation_rate(base_rate: float, D: float, i_same: int, i_max: int,
                           d_max: float) -> float:
    """M = M_0 2**(p_D + p_I - 1), between half and twice the set rate (section 3.6.3)."""
    p_d, p_i = progress(D, i_same, i_max, d_max)
    return float(base_rate * 2.0 ** (p_d + p_i - 1.0))


def selection_exponent(sigma0: float, D: float, i_same: int, i_max: int,
                       d_max: float) -> float:
    """sigma = sigma_0 (1 + p_D + p_I) of the exponential fitness scaling (section 3.6.3)."""
    p_d, p_i = progress(D, i_same, i_max, d_max)
    return float(sigma0 * (1.0 + p_d + p_i))


# -- selection ---------------------------------------------------------------------------
def selection_probabilities(fitness: np.ndarray, sigma: float, tie_rtol: float = 1e-12) -> np.ndarray:
    """Roulette-wheel probabilities of section 3.6.3: median truncation, shift, exponential
    scaling. Chromosomes below the median fitness get probability 0.

    Fitnesses within ``tie_rtol`` (relative) of each other are ties: a population whose
    survivors all have the same fitness up to round-off (e.g. individuals spread around one
    ring of optima) is selected uniformly, not by amplified round-off."""
    F = np.asarray(fitness, dtype=float)
    F = np.where(np.isfinite(F), F, -np.inf)
    finite = np.isfinite(F)
    if not finite.any():
        return np.full(F.size, 1.0 / F.size)
    median = np.median(F[finite])
    tol = tie_rtol * max(1.0, abs(median))
    survivors = finite & (F >= median - tol)   # "those less than the median are discarded"
    best = F[survivors].max()
    spread = best - median
    g = np.zeros(F.size)
    if spread > tol:
        # shifted >= 0 and normalised to [0, 1]
        g[survivors] = np.clip((F[survivors] - median) / spread, 0.0, 1.0)
    w = np.where(survivors, np.exp(sigma * g), 0.0)
    return w / w.sum()


def roulette(rng: np.random.Generator, probabilities: np.ndarray, n: int) -> np.ndarray:
    """``n`` random rolls of the roulette wheel: indices drawn with the given probabilities."""
    cdf = np.cumsum(probabilities)
    cdf /= cdf[-1]
    rolls = rng.random(int(n))
    idx = np.searchsorted(cdf, rolls, side="right")
    return np.minimum(idx, probabilities.size - 1)


def select(rng: np.random.Generator, fitness: np.ndarray, sigma: float,
           n: int | None = None) -> np.ndarray:
    """Indices of the selected population (section 3.6.3, "Selection Process").

    Median truncation, shift, exponential scaling (``selection_probabilities``), ``N_p``
    roulette rolls, and the first form of elitism: "the selected population is forced to have
    at least one top performer" (if no roll picked a chromosome of the best fitness, a random
    slot is given to the fittest).
    """
    F = np.asarray(fitness, dtype=float)
    n = F.size if n is None else int(n)
    p = selection_probabilities(F, sigma)
    chosen = roulette(rng, p, n)
    finite = np.where(np.isfinite(F), F, -np.inf)
    top = finite.max()
    if not np.any(finite[chosen] >= top):
        chosen[rng.integers(n)] = int(np.argmax(finite))
    return chosen


def reinsert_past_best(bits: np.ndarray, y: np.ndarray, cost: np.ndarray, best_bits: np.ndarray,
                       best_y: np.ndarray, best_cost: float) -> int:
    """Elitism, second form (section 3.6.3): "on the condition that the maximum fitness of the
    new generation does not equal or exceed the past best it is reinserted in place of the new
    worst performer". Modifies the arrays in place; returns the replaced index or -1."""
    if cost.min() <= best_cost:
        return -1
    worst = int(np.argmax(cost))
    bits[worst], y[worst], cost[worst] = best_bits, best_y, best_cost
    return worst


# -- recombination -----------------------------------------------------------------------
def crossover_masks(rng: np.random.Generator, n_couples: int, n_bits: int,
                    mean_crossovers: float, crossover_sd: float) -> tuple[np.ndarray, np.ndarray]:
    """Swap masks of multiple crossover (section 3.6.3, "Genetic Recombination").

    The number of points of each couple is the user's mean "blurred" by a normal distribution,
    ``k = round(N(mean, sd))`` clipped to ``[0, n_bits - 1]``; the ``k`` distinct points
    (cuts before bit 1 .. n_bits - 1) are sorted; sequential pairs of points bound the
    substrings that are interchanged; for an odd ``k`` the first location of the chromosome
    (0) is included in the list of points. Returns (masks (n_couples, n_bits) bool: True where
    the partners swap bits, k (n_couples,)).
    """
    L = int(n_bits)
    k = np.rint(rng.normal(mean_crossovers, crossover_sd, size=n_couples)).astype(np.int64)
    k = np.clip(k, 0, max(L - 1, 0))
    if L <= 1 or n_couples == 0:
        return np.zeros((n_couples, L), dtype=bool), k
    # k distinct random cut positions in 1..L-1: the k smallest of L-1 random keys
    keys = rng.random((n_couples, L - 1))
    ranks = np.argsort(np.argsort(keys, axis=1), axis=1)
    is_cut = np.zeros((n_couples, L), dtype=np.int64)
    is_cut[:, 1:] = ranks < k[:, None]
    # odd count: position 0 joins the list of points
    is_cut[:, 0] = k % 2
    # bit j is inside a swapped substring iff an odd number of points are <= j
    masks = (np.cumsum(is_cut, axis=1) % 2).astype(bool)
    return masks, k


def recombine(rng: np.random.Generator, parents: np.ndarray, mean_crossovers: float,
              crossover_sd: float) -> tuple[np.ndarray, np.ndarray]:
    """Random mating partners, multiple crossover; children replace their parents.

    Returns (children (P, n_bits), partner pairs (n_couples, 2) as row indices of ``parents``).
    With an odd population the unpaired chromosome passes unchanged.
    """
    P, L = parents.shape
    order = rng.permutation(P)
    n_couples = P // 2
    pairs = order[: 2 * n_couples].reshape(n_couples, 2)
    masks, _ = crossover_masks(rng, n_couples, L, mean_crossovers, crossover_sd)
    children = parents.copy()
    a, b = parents[pairs[:, 0]], parents[pairs[:, 1]]
    children[pairs[:, 0]] = np.where(masks, b, a)
    children[pairs[:, 1]] = np.where(masks, a, b)
    return children, pairs


# -- mutation ----------------------------------------------------------------------------
def mutate(rng: np.random.Generator, population: np.ndarray, rate: float) -> tuple[np.ndarray, int]:
    """Flip a set of bases "selected at random within the entire population" (section 3.6.3):
    the number of flips is Binomial(P n_bits, rate), their positions distinct and uniform.
    Returns (mutated copy, number of flips)."""
    pop = population.copy()
    total = pop.size
    if total == 0 or rate <= 0:
        return pop, 0
    n_flip = int(rng.binomial(total, min(float(rate), 1.0)))
    if n_flip:
        where = rng.choice(total, size=n_flip, replace=False)
        flat = pop.reshape(-1)
        flat[where] ^= 1
    return pop, n_flip
