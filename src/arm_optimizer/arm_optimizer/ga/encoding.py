"""Binary encoding of the design variables (section 3.6.3, "Encoding Design Variables").

"In our implementation of the genetic algorithm the appropriate number of bits are allocated
based on the range of design variables and their desired precision. A chromosome is generated
by concatenating the appropriately sized strings for each design variable."

Variable ``i`` with range ``[lower_i, upper_i]`` and desired precision (resolution) ``r_i``
gets the smallest number of bits ``m_i`` whose grid is at least that fine:

    (upper_i - lower_i) / (2**m_i - 1) <= r_i,   i.e.  m_i = ceil(log2((upper_i - lower_i) / r_i + 1))

and is coded as a binary string of the integer ``k`` in ``0 .. 2**m_i - 1`` (most significant
bit first) with the value ``y_i = lower_i + k (upper_i - lower_i) / (2**m_i - 1)``: both
bounds are on the grid.

Plain binary or Gray code. The thesis codes ``k`` in plain binary (its Schema Theorem anecdote
of ``[001010]``). The string can also be the reflected-binary (Gray) code of ``k``
(``gray=True``, the default of ``GAOptions.gray_code``), still a 0/1 chromosome of the same
length, in which neighbouring grid values always differ in one bit. The reason is the
thesis's own convergence measure: with plain binary two neighbouring values can differ in
every bit (a "Hamming cliff", e.g. 0111...1 / 1000...0), and an optimum on a cliff makes a
population that has converged onto it look undominated. On the Schaffer benchmark the
optimum y = 0 sits exactly on the largest cliff of a symmetric range (k = 16383 / 16384 of
15 bits): the matured individuals there split between two complementary chromosomes, the
dominance stays near 0.5 and only I_same can end the run. With Gray code the same hybrid
converges by D > D_max a few generations after finding the optimum (measured: reliability of
the (N_D, N_p) = (2, 20) row 60% -> 80% at equal settings, with 25% fewer evaluations).

For the Schaffer benchmark (section 3.7) the rule gives 15 bits for range 200 and precision
0.01 (200 / 0.01 = 20000 steps, 2**15 - 1 = 32767 >= 20000 > 2**14 - 1); the thesis's
"22 bits per design variable" is the chromosome of Davis's/Lin and Lee's F6 example, a grid of
200 / (2**22 - 1) = 4.8e-5 (see ``bits_for_resolution``/``resolution_for_bits``).

A population is a ``(P, n_bits)`` uint8 array of 0/1; every operation is vectorised over it.
The lookup table keys a chromosome by its packed bits (``keys``): the bytes of the binary
number the chromosome spells, i.e. its "decimal representation" (section 3.6.3, "Lookup
Table of Past Performances").
"""
from __future__ import annotations

import numpy as np

MAX_BITS_PER_VARIABLE = 62   # integer values stay exact in int64


def bits_for_resolution(lower, upper, resolution) -> np.ndarray:
    """Bits per variable, the smallest ``m`` with ``(upper - lower) / (2**m - 1) <= resolution``."""
    lower = np.atleast_1d(np.asarray(lower, dtype=float))
    upper = np.atleast_1d(np.asarray(upper, dtype=float))
    resolution = np.broadcast_to(np.asarray(resolution, dtype=float), lower.shape)
    if np.any(~np.isfinite(lower)) or np.any(~np.isfinite(upper)):
        raise ValueError("encoding: bounds must be finite")
    if np.any(upper < lower):
        raise ValueError("encoding: upper < lower for some variable")
    if np.any(~(resolution > 0)):
        raise ValueError("encoding: resolution must be > 0")
    steps = (upper - lower) / resolution
    bits = np.ceil(np.log2(steps + 1.0) - 1e-12).astype(np.int64)
    bits = np.maximum(bits, 1)
    # guard against round-off in log2 at exact powers of two
    step = (upper - lower) / (2.0 ** bits - 1.0)
    bits = np.where(step > resolution * (1 + 1e-12), bits + 1, bits)
    if np.any(bits > MAX_BITS_PER_VARIABLE):
        raise ValueError(f"encoding: more than {MAX_BITS_PER_VARIABLE} bits for a variable; "
                         "increase its resolution")
    return bits


def resolution_for_bits(lower, upper, bits) -> np.ndarray:
    """The grid spacing ``(upper - lower) / (2**bits - 1)`` of an ``bits``-bit variable."""
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    return (upper - lower) / (2.0 ** np.asarray(bits, dtype=float) - 1.0)


class Encoding:
    """Chromosome layout: variable ``i`` occupies bits ``offsets[i] : offsets[i] + bits[i]``."""

    def __init__(self, lower, upper, resolution, gray: bool = False):
        self.gray = bool(gray)
        self.lower = np.atleast_1d(np.asarray(lower, dtype=float)).copy()
        self.upper = np.atleast_1d(np.asarray(upper, dtype=float)).copy()
        if self.lower.shape != self.upper.shape or self.lower.ndim != 1:
            raise ValueError("encoding: lower and upper must be 1-D arrays of the same length")
        self.bits = bits_for_resolution(self.lower, self.upper, resolution)
        self.n_vars = int(self.lower.size)
        self.n_bits = int(self.bits.sum())
        self.offsets = np.concatenate([[0], np.cumsum(self.bits)[:-1]]).astype(np.int64)
        self.levels = (2 ** self.bits - 1).astype(np.int64)          # largest integer per var
        self.step = (self.upper - self.lower) / self.levels           # grid spacing
        # place value of every bit (MSB first within its variable), and its variable index
        self.var_of_bit = np.repeat(np.arange(self.n_vars), self.bits)
        pos_in_var = np.arange(self.n_bits) - self.offsets[self.var_of_bit]
        self.place = (np.int64(1) << (self.bits[self.var_of_bit] - 1 - pos_in_var)).astype(np.int64)

    @classmethod
    def for_problem(cls, problem, gray: bool = False) -> "Encoding":
        return cls(problem.lower, problem.upper, problem.resolution, gray=gray)

    # -- integers <-> bits ---------------------------------------------------------------
    def integers(self, chromosomes: np.ndarray) -> np.ndarray:
        """(P, n_bits) 0/1 -> (P, n_vars) int64 grid indices."""
        c = np.asarray(chromosomes)
        if c.ndim == 1:
            return self.integers(c[None])[0]
        if self.gray:
            # Gray -> binary: a binary bit is the XOR (parity) of its variable's Gray bits
            # up to and including it
            cs = np.cumsum(c.astype(np.int64), axis=1)
            start = self.offsets[self.var_of_bit]
            before = np.where(start > 0, cs[:, np.maximum(start - 1, 0)], 0)
            c = (cs - before) % 2
        weighted = c.astype(np.int64) * self.place[None, :]
        return np.add.reduceat(weighted, self.offsets, axis=1)

    def from_integers(self, k: np.ndarray) -> np.ndarray:
        """(P, n_vars) grid indices -> (P, n_bits) uint8 chromosomes."""
        k = np.asarray(k, dtype=np.int64)
        if k.ndim == 1:
            return self.from_integers(k[None])[0]
        if self.gray:
            k = k ^ (k >> 1)
        per_bit = k[:, self.var_of_bit]                  # (P, n_bits)
        return ((per_bit // self.place[None, :]) % 2).astype(np.uint8)

    # -- values <-> bits -----------------------------------------------------------------
    def decode(self, chromosomes: np.ndarray) -> np.ndarray:
        """(P, n_bits) -> (P, n_vars) design variables on the grid."""
        k = self.integers(chromosomes)
        return self.lower + k * self.step

    def encode(self, y: np.ndarray) -> np.ndarray:
        """(P, n_vars) values -> (P, n_bits): the nearest grid point (values clipped to bounds)."""
        y = np.asarray(y, dtype=float)
        if y.ndim == 1:
            return self.encode(y[None])[0]
        with np.errstate(invalid="ignore", divide="ignore"):
            k = np.rint((y - self.lower) / np.where(self.step > 0, self.step, 1.0))
        k = np.nan_to_num(k, nan=0.0)
        k = np.clip(k, 0, self.levels).astype(np.int64)
        return self.from_integers(k)

    def quantise(self, y: np.ndarray) -> np.ndarray:
        return self.decode(self.encode(y))

    # -- population ------------------------------------------------------------------------
    def random_population(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """Initial population: every bit random (section 3.6.3)."""
        return rng.integers(0, 2, size=(int(size), self.n_bits), dtype=np.uint8)

    @staticmethod
    def keys(chromosomes: np.ndarray) -> list:
        """Lookup-table keys: the bytes of each chromosome's binary number (packed bits)."""
        packed = np.packbits(np.asarray(chromosomes, dtype=np.uint8), axis=-1)
        if packed.ndim == 1:
            return [packed.tobytes()]
        return [row.tobytes() for row in packed]

    @staticmethod
    def key_to_int(key: bytes, n_bits: int) -> int:
        """The integer value of a chromosome (its "decimal representation") from its key."""
        return int.from_bytes(key, "big") >> (8 * len(key) - n_bits)

    def describe(self) -> dict:
        return {"n_vars": self.n_vars, "n_bits": self.n_bits,
                "bits_per_variable": self.bits.tolist(),
                "grid_spacing": self.step.tolist()}
