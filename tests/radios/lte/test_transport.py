"""The LTE layer alone: payloads of given sizes up and down, reported to an endpoint of the test's own."""

from __future__ import annotations

import numpy as np
import simpy

from radios.lte import LteConfig, LteNetwork
from radios.lte.link import Sdu
from radios.outcomes import Outcome
from tests.radios.lte.conftest import EXACT, MS


class Echo:
    """An endpoint that notes every report and answers each uplink payload with `reply_bytes` downlink."""

    def __init__(self, net: LteNetwork, reply_bytes: int) -> None:
        self.net, self.reply_bytes = net, reply_bytes
        self.up: list[tuple[object, int, int]] = []
        self.down: list[tuple[object, int]] = []
        self.lost: list[tuple[object, int, Outcome]] = []

    def uplink_arrived(self, sdu: Sdu, arrival_ns: int) -> None:
        self.up.append((sdu.tag, sdu.decoded_ns, arrival_ns))
        self.net.send_down(sdu.ue, self.reply_bytes, ("reply", sdu.tag), arrival_ns)  # type: ignore[arg-type]

    def uplink_lost(self, sdu: Sdu, t_ns: int, outcome: Outcome) -> None:
        self.lost.append((sdu.tag, t_ns, outcome))

    def downlink_arrived(self, sdus: list[Sdu], now_ns: int) -> None:
        self.down.extend((sdu.tag, now_ns) for sdu in sdus)

    def downlink_lost(self, sdu: Sdu, t_ns: int, outcome: Outcome) -> None:
        self.lost.append((sdu.tag, t_ns, outcome))


def _network(env: simpy.Environment, reply_bytes: int) -> tuple[LteNetwork, Echo]:
    net = LteNetwork(env, LteConfig(**EXACT), np.random.SeedSequence(1))
    net.endpoint = echo = Echo(net, reply_bytes)
    return net, echo


def test_a_payload_goes_up_and_its_reply_comes_down_at_the_modelled_instants(env):
    net, echo = _network(env, reply_bytes=100)
    ue = net.add_ue(0)
    net.set_positions(np.array([0]), np.array([[10.0, 0.0]]))
    ue.sr_offset = 0
    net.send_up(ue, 300, "hello")  # SR 0, grant 3, PUSCH 7, eNB 8 ms, core 10 ms
    env.run(until=100 * MS)
    assert echo.up == [("hello", 8 * MS, 10 * MS)]
    # backhaul 2 ms to the eNB at 12 ms, sent in TTI 12, decoded at 13 + 4 = 17 ms
    assert echo.down == [(("reply", "hello"), 17 * MS)]
    assert echo.lost == []


def test_the_size_decides_how_many_ttis_the_downlink_takes(env):
    net, echo = _network(env, reply_bytes=18_480)  # + 35 B overhead at 327 bits/RB: 453 RBs, 10 TTIs of 50
    ue = net.add_ue(0)
    net.set_positions(np.array([0]), np.array([[10.0, 0.0]]))
    ue.sr_offset = 0
    net.send_up(ue, 10, "big reply")
    env.run(until=200 * MS)
    assert echo.down == [(("reply", "big reply"), (12 + 10 + 4) * MS)]


def test_outside_every_cell_a_payload_is_lost_at_once(env):
    net, echo = _network(env, reply_bytes=10)
    ue = net.add_ue(0)
    net.set_positions(np.array([0]), np.array([[5000.0, 0.0]]))
    env.run(until=3)
    net.send_up(ue, 50, "far")
    assert echo.lost == [("far", 3, Outcome.NO_COVERAGE)]
