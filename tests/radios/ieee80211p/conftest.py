"""Small builders for medium-level tests: nodes on a line, frames sent at exact times."""

from __future__ import annotations

import numpy as np
import pytest
import simpy

from radios.ieee80211p.config import ChannelConfig, Ieee80211pConfig, MacConfig, PhyConfig
from radios.ieee80211p.frames import AccessCategory
from radios.ieee80211p.medium import Medium, Radio
from radios.units import NS_PER_S, SPEED_OF_LIGHT_M_S


def delay_ns(distance_m: float) -> int:
    """Propagation delay as the medium rounds it."""
    return round(distance_m / SPEED_OF_LIGHT_M_S * NS_PER_S)


def config(exponent: float = 2.0, nakagami_m: float = 0.0, queue_length: int = 16,
           **phy: float) -> Ieee80211pConfig:
    return Ieee80211pConfig(phy=PhyConfig(**phy), mac=MacConfig(queue_length=queue_length),
                            channel=ChannelConfig(exponent=exponent, nakagami_m=nakagami_m))


def line(env: simpy.Environment, xs: list[float], seed: int = 1, **kw: float) -> tuple[Medium, list[Radio]]:
    """A medium with one radio per x position (metres, on the x axis), node ids 0, 1, ..."""
    medium = Medium(env, np.random.SeedSequence(seed), config(**kw))
    return medium, [medium.add_radio(i, (x, 0.0)) for i, x in enumerate(xs)]


def send_at(env: simpy.Environment, radio: Radio, time_ns: int, payload: bytes = bytes(200),
            ac: AccessCategory = AccessCategory.BE, replace_key: object = None) -> None:
    def process():
        yield env.timeout(time_ns - env.now)
        radio.send(payload, ac, replace_key)
    env.process(process())


def fixed_backoffs(medium: Medium, slots: list[int]) -> list[int]:
    """Make the MAC draw these backoffs in order; returns the list of CWs it drew them with."""
    return medium.core.fix_backoffs(slots)


def receptions_at(medium: Medium, receiver: int) -> dict[str, np.ndarray]:
    rx = medium.records.receptions()
    mine = rx["receiver"] == receiver
    return {name: column[mine] for name, column in rx.items()}


@pytest.fixture
def quiet_line():
    """Nodes with a deterministic channel (log-distance, exponent 2, no fading)."""
    return line
