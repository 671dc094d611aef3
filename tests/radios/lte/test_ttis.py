"""The TTI loop: TTIs run in order up to the present, one SimPy wake-up per window, callbacks at their TTI."""

from __future__ import annotations

import simpy

from radios.lte.ttis import WINDOW_TTIS, TtiLoop
from tests.radios.lte.conftest import EXACT, MS, at, build, place


class CountingEnvironment(simpy.Environment):
    """A SimPy environment that counts the events it processes."""

    def __init__(self) -> None:
        super().__init__()
        self.steps = 0

    def step(self) -> None:
        self.steps += 1
        super().step()


def test_due_ttis_run_in_order_before_the_present_and_each_once():
    env = simpy.Environment()
    ran: list[int] = []
    loop = TtiLoop(env, ran.append)
    for tti in (7, 3, 3, 250):
        loop.due(tti)
    env.run(until=3 * MS)
    assert loop.sync() == 3 * MS and ran == []  # TTI 3 starts now: an action now comes before it
    env.run(until=3 * MS + 1)
    assert loop.sync() == 3 * MS + 1 and ran == [3]
    env.run(until=WINDOW_TTIS * MS)  # the window's wake-up, just before its end, has run TTI 7
    assert ran == [3, 7]
    env.run()
    assert ran == [3, 7, 250]


def test_a_busy_second_costs_one_wake_up_per_window_not_an_event_per_tti():
    env = CountingEnvironment()
    net = build(env, **EXACT, access="preallocated")
    ue = place(net, [(10.0, 0.0)])[0]
    at(env, 0, lambda: net.push(ue, b"x" * 60_000))  # ~40 TTIs of the uplink's 50 RBs
    env.run(until=1000 * MS)
    assert net.push_table()["outcome"].tolist() == ["delivered"]
    assert env.steps <= 2 + 1000 // WINDOW_TTIS + 2  # the process, its timeout, the wake-ups


def test_a_push_from_a_delivery_callback_is_sent_at_that_ttis_instant(env):
    net = build(env, **EXACT, access="preallocated")
    a, b = place(net, [(10.0, 0.0), (20.0, 0.0)])
    pushes: list[int] = []
    net.on_delivery[b] = lambda d: pushes.append(net.push(b, b"again"))
    at(env, 1 * MS, lambda: net.push(a, b"hello"))
    at(env, 20 * MS, lambda: net.pull(b))
    env.run(until=200 * MS)
    (delivered_ns,) = net.pull_table()["delivered_ns"].tolist()
    assert net.push_table()["push_ns"][pushes].tolist() == [delivered_ns]
