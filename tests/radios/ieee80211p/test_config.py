"""Configuration: defaults, the chain they describe, and one ConfigError per bad field."""

from __future__ import annotations

import json

import pytest

from radios.config import ConfigError
from radios.ieee80211p.config import ChannelConfig, Ieee80211pConfig, MacConfig, PhyConfig
from radios.propagation.fading import LogNormalShadowing, NakagamiFading
from radios.propagation.pathloss import FreeSpace, LogDistance, TwoRayInterference


def test_defaults_are_the_issue_settings() -> None:
    config = Ieee80211pConfig()
    assert (config.phy.rate_mbps, config.phy.tx_power_dbm, config.phy.sensitivity_dbm) == (6.0, 20.0, -89.0)
    assert (config.phy.noise_figure_db, config.phy.cca_threshold_dbm) == (7.0, -65.0)
    channel = config.channel
    assert (channel.carrier_hz, channel.exponent, channel.ref_loss_db) == (5.89e9, 2.0, 47.86)
    assert config.mac.queue_length == 16
    assert json.loads(json.dumps(config.to_dict()))["channel"]["pathloss"] == "logdistance"


def test_channel_chains() -> None:
    assert [type(m) for m in ChannelConfig(pathloss="freespace").chain().models] == [FreeSpace]
    assert [type(m) for m in ChannelConfig(pathloss="tworay").chain().models] == [TwoRayInterference]
    chain = ChannelConfig(nakagami_m=3.0, shadowing_sigma_db=4.0).chain()
    assert [type(m) for m in chain.models] == [LogDistance, NakagamiFading, LogNormalShadowing]
    assert chain.models[1] == NakagamiFading(3.0)
    by_distance = ChannelConfig(nakagami_by_distance=True).chain().models[1]
    assert by_distance == NakagamiFading(m_by_distance=True)


@pytest.mark.parametrize(("factory", "field"), [
    (lambda: PhyConfig(rate_mbps=5.0), "rate_mbps"),
    (lambda: PhyConfig(tx_power_dbm=float("nan")), "tx_power_dbm"),
    (lambda: PhyConfig(sensitivity_dbm=5.0), "sensitivity_dbm"),
    (lambda: PhyConfig(noise_figure_db=-1.0), "noise_figure_db"),
    (lambda: PhyConfig(cca_threshold_dbm="x"), "cca_threshold_dbm"),
    (lambda: ChannelConfig(pathloss="okumura"), "pathloss"),
    (lambda: ChannelConfig(exponent=0.5), "exponent"),
    (lambda: ChannelConfig(nakagami_m=0.2), "nakagami_m"),
    (lambda: ChannelConfig(nakagami_m=-1.0), "nakagami_m"),
    (lambda: ChannelConfig(antenna_height_m=0.0), "antenna_height_m"),
    (lambda: ChannelConfig(shadowing_sigma_db=30.0), "shadowing_sigma_db"),
    (lambda: MacConfig(queue_length=0), "queue_length"),
])
def test_bad_values_name_the_field(factory, field: str) -> None:
    with pytest.raises(ConfigError) as error:
        factory()
    assert error.value.field == field
    assert field in str(error.value)
