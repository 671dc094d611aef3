"""Assembling a run: the eNB stands where the scenario says, and the record says where that was."""

from __future__ import annotations

import pytest

from cosim.appconfig import AppConfig, CommConfig
from cosim.kernel import KernelConfig
from cosim.merge_gap import geometry_from_net
from cosim.runconfig import RunConfig
from cosim.simulation import assemble
from radios.config import ConfigError
from radios.lte import LteConfig


def _assembled(comm: CommConfig, cache):
    return assemble(RunConfig(kernel=KernelConfig(sim_time_s=1.0), app=AppConfig(), comm=comm), cache_dir=cache)


def test_the_enb_stands_at_the_merge_junction_and_is_recorded_there(scenario_cache):
    simulation = _assembled(CommConfig(), scenario_cache)
    geometry = geometry_from_net(simulation.kernel.bridge.net_file)
    merge = ((geometry.merge_x_m, geometry.merge_y_m),)
    assert merge != LteConfig().sites_xy_m  # the radio-alone default is not where the road is
    assert simulation.app.channel.technology("lte").lte.config.sites_xy_m == merge
    assert simulation.config.comm.lte.sites_xy_m == merge


def test_enb_site_config_keeps_the_sites_given(scenario_cache):
    sites = ((100.0, 50.0), (700.0, 50.0))
    simulation = _assembled(CommConfig(enb_site="config", lte=LteConfig(sites_xy_m=sites)), scenario_cache)
    assert simulation.app.channel.technology("lte").lte.config.sites_xy_m == sites
    assert simulation.config.comm.lte.sites_xy_m == sites


def test_an_unknown_enb_site_is_named():
    with pytest.raises(ConfigError, match=r"enb_site.*merge, config"):
        CommConfig(enb_site="origin")
