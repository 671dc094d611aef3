"""Per-vehicle state follows the vehicles on the road, not the departures: on a short road many vehicles pass
through a run, and every table kept per learner, radio node or UE stays the size of the fleet on the road."""

from __future__ import annotations

from dataclasses import replace

import pytest

from cosim.simulation import assemble
from cosim.technologies.v2n_tally import RETIRE_AFTER_ROWS
from experiments.run import config_from_args, parser
from radios.units import s_to_ns

SIM_TIME_S = 240.0
#: A short road (500 m of the 1,100): some 45 learners on it at most, over 130 through a 240 s run.
_SHORT_ROAD = {"highway_left_m": 250.0, "highway_right_m": 100.0, "ramp_m": 150.0}


def _sizes(simulation) -> dict[str, int]:
    """The size of every table kept per learner, radio node or UE, and the push and pull rows held."""
    app = simulation.app
    channel = app.channel
    medium = channel.technology("80211p").medium
    lte = channel.technology("lte")
    return {
        "learner slots": app.fleet.slot_node.size,
        "learner tables": app.learner.capacity,
        "learner node ids": len(app.fleet.node_of),
        "fleet node -> slot map": app.fleet.nodes.size,
        "channel node -> slot map": channel._slots.size,
        "knowledge rows": app.knowledge.timestamp_ns.shape[0],
        "relay tables": channel._forwarded.shape[0],
        "802.11p stations": medium.n_stations,
        "LTE UEs": len(lte.lte._ues),
        "relay server senders": len(lte.v2n.server._slots),
    }


@pytest.fixture(scope="module")
def samples(scenario_cache):
    """(learners on the road at most so far, learners departed so far, sizes) every 20 s of a V2X run."""
    study = config_from_args(parser().parse_args(["--mode", "v2x", "--sim-time", f"{SIM_TIME_S:g}", "--seed", "1"]))
    config = replace(study, traffic=replace(study.traffic, **_SHORT_ROAD))  # the trained fleet flows
    simulation = assemble(config, cache_dir=scenario_cache)
    kernel, on_road, out = simulation.kernel, [0], []
    kernel.hooks.stepped.append(lambda kin: on_road.__setitem__(0, max(on_road[0], len(simulation.app.fleet.slot_of))))
    kernel.start()
    try:
        for t_s in range(20, int(SIM_TIME_S) + 1, 20):
            kernel.advance(s_to_ns(t_s))
            v2n = simulation.app.channel.technology("lte").v2n
            held = max(len(v2n.pushes) - v2n.pushes.first_row, len(v2n.pulls) - v2n.pulls.first_row)
            out.append((on_road[0], simulation.app.fleet._next_node, held, _sizes(simulation)))
    finally:
        kernel.close()
    return out


def _bound(most_on_road: int) -> int:
    """A table's largest size for the vehicles on the road: twice as many (capacities double), or its
    initial capacity."""
    return max(64, 2 * most_on_road)


def test_the_run_sends_more_vehicles_through_than_any_table_may_hold(samples):
    most_on_road, departed, _, _ = samples[-1]
    assert departed > _bound(most_on_road)  # a table growing with the departures would break the bound


def test_every_per_vehicle_table_stays_within_the_bound_of_the_vehicles_on_the_road(samples):
    for most_on_road, departed, _, sizes in samples:
        for name, size in sizes.items():
            assert size <= _bound(most_on_road), (name, size, most_on_road, departed)


def test_the_push_and_pull_rows_held_are_those_of_the_last_seconds(samples):
    for _, _, held, _ in samples:
        assert held <= 3 * RETIRE_AFTER_ROWS
