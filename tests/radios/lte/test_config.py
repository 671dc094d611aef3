"""LteConfig validation: one ConfigError naming field, value and what is accepted."""

from __future__ import annotations

import pytest

from radios.config import ConfigError
from radios.lte import LteConfig


@pytest.mark.parametrize("field, value, accepted", [
    ("sr_period_ms", 3, "one of 1, 2, 5, 10, 20, 40, 80"),
    ("bandwidth_mhz", 7.0, "one of"),
    ("ul_cqi", 16, "[1, 15]"),
    ("ul_bler", 1.5, "[0, 1]"),
    ("max_retx", -1, "integer >= 0"),
    ("access", "grant-free", "one of sr, preallocated"),
    ("scheduler", "max-ci", "one of round-robin, proportional-fair"),
    ("discard_timer_ms", 42, "one of 50"),
    ("backhaul_jitter", "pareto", "one of none"),
    ("cell_radius_m", 0.0, "> 0"),
    ("sites_xy_m", (), "at least one"),
    ("dl_cqi_by_distance", ((500.0, 9),), "reaching the cell radius"),
    ("ul_cqi_by_distance", ((500.0, 9), (400.0, 3)), "increasing"),
    ("base_station_outages_s", ((3.0, 1.0),), "start_s < end_s"),
])
def test_bad_values_name_the_field_and_what_is_accepted(field, value, accepted):
    with pytest.raises(ConfigError) as error:
        LteConfig(**{field: value})
    assert error.value.field == field
    assert accepted in str(error.value)


def test_defaults_are_the_documented_ones():
    config = LteConfig()
    assert (config.n_rb, config.sr_period_ms, config.grant_delay_ttis, config.max_retx) == (50, 10, 3, 3)
    assert (config.ul_bler, config.backhaul_delay_ms, config.cell_radius_m) == (0.1, 2.0, 1000.0)
    assert config.discard_timer_ns == 100_000_000
    assert LteConfig(discard_timer_ms=None).discard_timer_ns is None
