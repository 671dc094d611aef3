"""The chain of propagation models: the product, its cap at the sent power, the median range."""

from __future__ import annotations

import numpy as np
import pytest

from radios.propagation.chain import Chain
from radios.propagation.fading import NakagamiFading
from radios.propagation.pathloss import LogDistance


def test_chain_multiplies_and_never_exceeds_the_sent_power() -> None:
    chain = Chain([LogDistance(2.0, 0.0), NakagamiFading(1.0)])
    gains = chain.gain(np.full(10_000, 1.0), np.random.default_rng(1))
    assert gains.max() == 1.0  # 0 dB loss at 1 m: the fading would amplify, the cap holds
    median = Chain([LogDistance(2.0, 47.86), NakagamiFading(3.0)]).median_gain(np.array([100.0]))
    assert median == pytest.approx(LogDistance(2.0, 47.86).gain(np.array([100.0])))


def test_range_is_where_the_median_power_falls_below_the_threshold() -> None:
    chain = Chain([LogDistance(2.0, 47.86), NakagamiFading(3.0)])
    # 20 dBm - 47.86 dB - 20 log10(d) = -107 dBm  <=>  d = 10 ** (79.14 / 20) = 9057 m
    assert chain.range_m(20.0, -107.0, 1e6) == pytest.approx(10 ** (79.14 / 20), rel=2e-3)
    assert chain.range_m(20.0, -107.0, 5000.0) == pytest.approx(5000.0)
    assert chain.range_m(20.0, 30.0, 1e6) == 1.0
