"""Per-sub-env random streams read ahead in blocks, consumed in exactly the order of single draws.

Each sub-env owns one `np.random.Generator` per stream (the env's own `np_random`, and one per
perturbation, seeded as jaxlander/env/wrappers.py seeds them). Drawing `random(k)` or
`normal(size=k)` in one call yields the same numbers as k single draws from the same generator
(numpy draws each double from the bit generator in turn; tests/env/test_backends.py checks it), so a
block read ahead and consumed in order gives the gymnasium wrappers' exact sequence while costing
one numpy call per block instead of one per value.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

SMALL = 4  # up to this many rows, take() loops in Python
Draw = Callable[[np.random.Generator, int], np.ndarray]


def uniform01(gen: np.random.Generator, n: int) -> np.ndarray:
    return gen.random(n)


def std_normal(gen: np.random.Generator, n: int) -> np.ndarray:
    return gen.standard_normal(n)


class Streams:
    """`num_envs` streams of float64 values, each from its own generator, read ahead `block` at a
    time."""

    def __init__(
        self,
        num_envs: int,
        draw: Draw,
        block: int,
        new_generator: Callable[[], np.random.Generator],
    ):
        self.draw = draw
        self.block = block
        self.new_generator = new_generator  # for a stream used before any seeded reset
        self.gens: list[np.random.Generator | None] = [None] * num_envs
        self.buf = np.zeros((num_envs, block))  # (N, block) values read ahead
        self.pos = np.full(num_envs, block, dtype=np.int64)  # next unread column per env

    def seed(self, i: int, gen: np.random.Generator) -> None:
        """Start env i's stream afresh from `gen` (discarding what was read ahead)."""
        self.gens[i] = gen
        self.pos[i] = self.block

    def _refill(self, i: int) -> None:
        gen = self.gens[i]
        if gen is None:
            gen = self.gens[i] = self.new_generator()
        left = self.buf[i, self.pos[i] :].copy()
        self.buf[i, : left.size] = left
        self.buf[i, left.size :] = self.draw(gen, self.block - left.size)
        self.pos[i] = 0

    def take(self, rows: np.ndarray, k: int) -> np.ndarray:
        """The next k values of each env in `rows`: (len(rows), k), advancing those streams."""
        if len(rows) <= SMALL:  # a Python loop beats numpy's fixed costs for a few envs
            return np.array([self.take_one(i, k) for i in rows.tolist()]).reshape(len(rows), k)
        pos = self.pos[rows]
        low = rows[pos + k > self.block]
        if low.size:
            for i in low.tolist():
                self._refill(i)
            pos = self.pos[rows]
        self.pos[rows] = pos + k
        flat = rows * self.block + pos  # (len(rows),) index of each env's first value
        return self.buf.reshape(-1)[flat[:, None] + np.arange(k)]

    def take_one(self, i: int, k: int) -> list[float]:
        """The next k values of env i as Python floats."""
        if self.pos[i] + k > self.block:
            self._refill(i)
        p = int(self.pos[i])
        self.pos[i] = p + k
        return self.buf[i, p : p + k].tolist()
