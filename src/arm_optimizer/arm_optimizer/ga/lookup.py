"""Lookup table of past performances (section 3.6.3).

"By keying the database by a unique number such as the decimal representation of the binary
strings, searching of moderately sized databases becomes very inexpensive. We implement a
lookup table that maintains a database of n_g to 2 n_g of the most recent generations with
pruning occurring only when the database reaches more than 2 n_g N_p entries (N_p is the
population size), where n_g is a user specified minimum number of generations to be
maintained."

Keys are the chromosome's packed bits (``Encoding.keys``), the bytes of its binary number.
An entry holds the penalised cost of the chromosome, the design variables it stands for
(for the hybrid method, section 3.6.4: the *mature* individual its SQP life grew into) and the
last generation in which it was seen; a hit refreshes that generation. Pruning keeps the
entries of the ``n_g`` most recent generations, so between ``n_g`` and ``2 n_g`` generations
are held at any time.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Entry:
    cost: float
    y: np.ndarray          # design variables (the mature individual for the hybrid)
    generation: int


class LookupTable:
    def __init__(self, n_g: int, population: int):
        if n_g < 1:
            raise ValueError("lookup table: n_g must be >= 1")
        self.n_g = int(n_g)
        self.population = int(population)
        self.capacity = 2 * self.n_g * self.population     # prune when exceeded
        self._d: dict[bytes, Entry] = {}
        self.hits = 0
        self.prunes = 0

    def __len__(self):
        return len(self._d)

    def __contains__(self, key):
        return key in self._d

    def get(self, key: bytes, generation: int) -> Entry | None:
        """The entry of ``key`` (refreshed to ``generation``), or None."""
        e = self._d.get(key)
        if e is not None:
            e.generation = max(e.generation, int(generation))
            self.hits += 1
        return e

    def put(self, key: bytes, cost: float, y: np.ndarray, generation: int) -> None:
        self._d[key] = Entry(float(cost), np.array(y, dtype=float, copy=True), int(generation))

    def maybe_prune(self, generation: int) -> int:
        """Prune (only) when more than 2 n_g N_p entries: keep the n_g most recent
        generations. Returns the number of entries removed."""
        if len(self._d) <= self.capacity:
            return 0
        oldest_kept = int(generation) - self.n_g + 1
        stale = [k for k, e in self._d.items() if e.generation < oldest_kept]
        for k in stale:
            del self._d[k]
        self.prunes += 1
        return len(stale)

    def generations_held(self) -> tuple[int, int]:
        """(oldest, newest) generation stamp among the entries ((0, -1) if empty)."""
        if not self._d:
            return 0, -1
        g = [e.generation for e in self._d.values()]
        return min(g), max(g)
