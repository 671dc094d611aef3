"""Random draws taken from a numpy Generator in large blocks and handed out in order.

A frame needs a few hundred draws; asking the Generator for them one frame at a time costs more than
the draws themselves. `DrawAhead` asks for 64k at a time per kind of draw and serves slices, so the
streams stay those of the seeded Generator (same seed, same draws) at a fraction of the calls.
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
    """The draws the radio uses, served from pre-drawn blocks: `gamma` and `standard_normal` (flat sizes)
    as `numpy.random.Generator` has them, standard Gumbel draws, and scalar uniform draws; standard
    gamma draws with one shape per draw come straight from the Generator."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self._uniforms: list[float] = []  # scalar uniform draws, in reverse order of use
        self._gumbel = _Block(lambda k: rng.gumbel(size=k))
        self._normal = _Block(rng.standard_normal)
        self._gamma: dict[tuple[float, float], _Block] = {}

    def uniform(self) -> float:
        """One uniform draw in [0, 1), as a Python float (the MAC's backoffs)."""
        if not self._uniforms:
            self._uniforms = self.rng.random(4096).tolist()[::-1]
        return self._uniforms.pop()

    def standard_gumbel(self, n: int) -> np.ndarray:
        """n standard Gumbel draws, -log(-log(u)) for uniform u."""
        return self._gumbel.take(n)

    def standard_normal(self, n: int) -> np.ndarray:
        """n Normal(0, 1) draws."""
        return self._normal.take(n)

    def gamma(self, shape: float, scale: float, n: int) -> np.ndarray:
        """n Gamma(shape, scale) draws."""
        block = self._gamma.get((shape, scale))
        if block is None:
            block = self._gamma[shape, scale] = _Block(lambda k: self.rng.gamma(shape, scale, k))
        return block.take(n)

    def standard_gamma(self, shape: np.ndarray) -> np.ndarray:
        """One Gamma(shape[i], 1) draw per shape, in order."""
        return self.rng.standard_gamma(shape)
