"""Random draws taken from a numpy Generator in large blocks and handed out in order.

A frame needs up to a few hundred draws; asking the Generator for them one frame at a time costs more than
the draws themselves. `DrawAhead` asks for 64k at a time per kind of draw and serves slices (a request
that does not fit in what is left of a block starts a new one), so the same seed gives the same draws
at a fraction of the calls.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

BLOCK = 1 << 16


class _Block:
    """One kind of draw: a block and how much of it is used."""

    __slots__ = ("draw", "used", "values")

    def __init__(self, draw: Callable[[int], np.ndarray]) -> None:
        self.draw = draw
        self.values = np.empty(0)
        self.used = 0

    def take(self, n: int) -> np.ndarray:
        if self.used + n > self.values.size:
            self.values, self.used = self.draw(max(BLOCK, n)), 0
        self.used += n
        return self.values[self.used - n:self.used]


class DrawAhead:
    """The reception and channel-access draws, served from pre-drawn blocks: standard Gumbel draws (the
    decider's) and scalar uniform draws (the MAC's backoffs). The propagation models draw from a plain
    `numpy.random.Generator` of their own."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self._uniforms: list[float] = []  # scalar uniform draws, in reverse order of use
        self._gumbel = _Block(lambda k: rng.gumbel(size=k))

    def uniform(self) -> float:
        """One uniform draw in [0, 1), as a Python float (the MAC's backoffs)."""
        if not self._uniforms:
            self._uniforms = self.rng.random(4096).tolist()[::-1]
        return self._uniforms.pop()

    def standard_gumbel(self, n: int) -> np.ndarray:
        """n standard Gumbel draws, -log(-log(u)) for uniform u."""
        return self._gumbel.take(n)
