"""The V2N protocol: a relay's push carries messages on behalf of their senders, each kept as the sender's."""

from __future__ import annotations

import numpy as np
import simpy

from radios.outcomes import Outcome
from radios.relay import OnBehalf
from tests.radios.lte.conftest import EXACT, MS, at, build, place


def test_messages_pushed_on_behalf_are_stored_as_their_senders_once_and_served_as_relayed(env: simpy.Environment):
    net = build(env, **EXACT)
    relay_a, relay_b, puller = place(net, [(10.0, 0.0), (20.0, 0.0), (30.0, 0.0)])
    copy = OnBehalf(senders=np.array([7]), generated_ns=np.array([0]), x_m=np.array([600.0]), y_m=np.array([0.0]),
                    payloads=[b"m" * 51])  # tile (2, 0)
    at(env, 1 * MS, lambda: net.push(relay_a, b"a" * 51, copy))
    at(env, 1 * MS, lambda: net.push(relay_b, b"b" * 51, copy))
    pulls = []
    at(env, 40 * MS, lambda: pulls.append(net.pull(puller)))
    env.run(until=100 * MS)
    pushes = net.push_table()
    assert pushes["size_bytes"].tolist() == [51 + 8 + 51] * 2  # the copy with its message header
    assert pushes["outcome"].tolist() == ["delivered"] * 2
    assert net.copies == {Outcome.DELIVERED: 1, Outcome.SUPERSEDED: 1}
    stored = net.server.serve(99, net.server.tile_of(600.0, 0.0), env.now).messages()  # where its sender was
    (kept,) = stored  # the copy that arrived first, marked with the relay that pushed it
    assert (kept.sender, kept.payload) == (7, copy.payloads[0])
    assert kept.relayed_by in (relay_a.node_id, relay_b.node_id)
    table = net.delivery_table()
    assert sorted(table["sender"].tolist()) == [0, 1]  # (0, 0)'s area does not reach tile (2, 0)
    net.server.store(8, (2, 0), 50 * MS, 50 * MS, b"x")
    at(env, 100 * MS, lambda: pulls.append(net.pull(place(net, [(560.0, 0.0)], first_id=9)[0])))
    env.run(until=200 * MS)
    table = net.delivery_table()
    assert sorted(table["sender"][table["receiver"] == 9].tolist()) == [7, 8]  # one copy of 7's, from two relays
