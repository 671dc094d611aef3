"""802.11p PDR per 100 m bin on the line layout, against the seed-to-seed spread of the previous scheduler.

Measured on main at be8c592 (one timeout per send, before the per-update send handler and the single
arrival path), 100 nodes evenly over 1000 m beaconing 200 B at 10 Hz for 4 s, log-distance n = 2 with
Nakagami m = 3, seeds 1-10 (mean and sample standard deviation of one seed's PDR, per bin from 0 m):
  mean 0.9793 0.9726 0.9631 0.9521 0.9373 0.9111 0.8658 0.7930 0.6992 0.5929
  std  0.0071 0.0109 0.0137 0.0150 0.0156 0.0152 0.0151 0.0174 0.0242 0.0279
Two other seeds must stay, bin by bin, within 4 standard deviations of that mean.
"""

from __future__ import annotations

import numpy as np
import pytest

from experiments.radio import pdr_by_distance, simulate
from radios.ieee80211p.config import ChannelConfig, Ieee80211pConfig

MEAN = np.array([0.9793, 0.9726, 0.9631, 0.9521, 0.9373, 0.9111, 0.8658, 0.7930, 0.6992, 0.5929])
STD = np.array([0.0071, 0.0109, 0.0137, 0.0150, 0.0156, 0.0152, 0.0151, 0.0174, 0.0242, 0.0279])


@pytest.mark.parametrize("seed", [101, 102])
def test_pdr_per_bin_is_within_the_measured_seed_spread(seed: int) -> None:
    config = Ieee80211pConfig(channel=ChannelConfig(exponent=2.0, nakagami_m=3.0))
    medium = simulate(config, np.linspace(0.0, 1000.0, 100), np.arange(100), 4.0, 0.1, 200, seed)
    bins = pdr_by_distance(medium.records.receptions(), 100.0, 1000.0)
    pdr = np.array([decoded / in_range for _, in_range, decoded in bins])
    assert np.all(np.abs(pdr - MEAN) <= 4 * STD), pdr.round(4)
