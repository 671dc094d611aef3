"""The edge relay server: latest per vehicle by tile, neighbourhood, TTL, outages and restart."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from radios.config import ConfigError
from radios.outcomes import Outcome
from radios.relay import RelayConfig, RelayServer

S = 1_000_000_000


def _senders(server: RelayServer, requester: int, tile: tuple[int, int], now: int) -> list[int]:
    response = server.serve(requester, tile, now)
    assert response is not None
    messages = response.messages()
    assert response.count == len(messages)
    assert response.size_bytes == 8 + sum(len(m.payload) + 8 for m in messages)
    return sorted(m.sender for m in messages)


def test_serves_own_and_neighbouring_tiles_except_the_requester():
    server = RelayServer()
    for sender, tile in [(1, (0, 0)), (2, (1, 1)), (3, (-1, 0)), (4, (2, 0)), (5, (0, -2))]:
        assert server.store(sender, tile, 0, 10, b"x" * sender) == Outcome.DELIVERED
    assert _senders(server, 1, (0, 0), 20) == [2, 3]
    assert _senders(server, 9, (0, 0), 20) == [1, 2, 3]


def test_tiles_are_250_m_squares():
    server = RelayServer()
    assert server.tile_of(0.0, 249.9) == (0, 0)
    assert server.tile_of(250.0, -0.1) == (1, -1)


def test_keeps_only_the_latest_message_of_a_vehicle_even_when_it_moves():
    server = RelayServer()
    server.store(1, (0, 0), 100, 110, b"old")
    server.store(1, (5, 5), 200, 210, b"new")
    assert _senders(server, 2, (0, 0), 300) == []
    (message,) = server.serve(2, (5, 5), 300).messages()
    assert (message.payload, message.push_ns, message.server_ns) == (b"new", 200, 210)
    assert server.store(1, (5, 5), 150, 320, b"late") == Outcome.SUPERSEDED
    assert server.serve(2, (5, 5), 330).messages()[0].payload == b"new"


def test_ttl_counts_from_the_push_and_is_inclusive():
    server = RelayServer(RelayConfig(ttl_s=1.0))
    server.store(1, (0, 0), 5, 10, b"x")
    assert _senders(server, 2, (0, 0), 5 + S) == [1]
    assert _senders(server, 2, (0, 0), 6 + S) == []
    assert _senders(server, 2, (0, 0), 5 + S) == []  # deleted once stale, never served again


def test_a_store_into_a_tile_does_not_shield_its_stale_entries():
    server = RelayServer(RelayConfig(ttl_s=1.0))
    server.store(1, (0, 0), S // 2, S // 2 + 10, b"old")
    assert _senders(server, 3, (0, 0), 6 * S // 10) == [1]  # cached while fresh
    server.store(2, (0, 0), 11 * S // 10, 11 * S // 10 + 10, b"new")  # the 1 s sweep runs here: 1 is still fresh
    assert _senders(server, 3, (0, 0), 16 * S // 10) == [2]  # 1.1 s old, before the next sweep: not served


def test_outage_fails_requests_and_the_server_restarts_empty():
    server = RelayServer(RelayConfig(outages_s=((1.0, 2.0),)))
    server.store(1, (0, 0), 0, S // 2, b"before")
    assert server.store(2, (0, 0), S, S + 1, b"during") == Outcome.SERVER_DOWN
    assert server.serve(3, (0, 0), S + 5) is None
    assert _senders(server, 3, (0, 0), 2 * S) == []
    server.store(4, (0, 0), 2 * S, 2 * S + 1, b"after")
    assert _senders(server, 3, (0, 0), 2 * S + 2) == [4]


def test_outage_added_at_run_time():
    server = RelayServer()
    server.store(1, (0, 0), 0, 1, b"x")
    server.add_outage(10, 20)
    assert server.down_at(15) and not server.down_at(20)
    assert _senders(server, 2, (0, 0), 25) == []


@pytest.mark.parametrize("field, value", [("tile_m", 0.0), ("neighbour_rings", -1), ("ttl_s", 0),
                                          ("request_bytes", 0), ("outages_s", ((2.0, 1.0),))])
def test_bad_config_names_the_field(field, value):
    with pytest.raises(ConfigError, match=field):
        RelayConfig(**{field: value})


stores = st.lists(st.tuples(st.integers(0, 7), st.integers(-3, 3), st.integers(-3, 3), st.integers(0, 3 * S)),
                  max_size=40)


@given(stores=stores, requester=st.integers(0, 8), tile=st.tuples(st.integers(-3, 3), st.integers(-3, 3)),
       rings=st.integers(0, 2))
@settings(max_examples=150, deadline=None)
def test_serve_matches_a_brute_force_filter(stores, requester, tile, rings):
    server = RelayServer(RelayConfig(neighbour_rings=rings, ttl_s=1.0))
    latest: dict[int, tuple[int, tuple[int, int]]] = {}
    now = 0
    for sender, tx, ty, push_ns in sorted(stores, key=lambda s: s[3]):
        now = push_ns + 1
        server.store(sender, (tx, ty), push_ns, now, b"p" * sender)
        latest[sender] = (push_ns, (tx, ty))
        server.serve(requester, tile, now)  # interleave reads so that the tile caches are exercised
    now += S // 2
    expected = sorted(s for s, (p, (x, y)) in latest.items()
                      if s != requester and now - p <= S and abs(x - tile[0]) <= rings
                      and abs(y - tile[1]) <= rings)
    assert _senders(server, requester, tile, now) == expected


def test_a_response_carries_the_area_in_tile_order_without_the_requester():
    server = RelayServer()
    for sender, tile in [(1, (0, 0)), (2, (0, 0)), (3, (1, 0)), (4, (0, 0))]:
        server.store(sender, tile, 10 * sender, 100, b"m")
    order = [m.sender for m in server.serve(2, (0, 0), 200).messages()]
    assert order == [1, 4, 3]  # tile (0, 0) in arrival order, then tile (1, 0); 2's own left out
    assert [m.sender for m in server.serve(9, (0, 0), 200).messages()] == [1, 2, 4, 3]
    server.store(2, (5, 5), 60, 210, b"m")  # 2 moved out of the area: nothing to leave out
    assert [m.sender for m in server.serve(2, (0, 0), 220).messages()] == [1, 4, 3]


def test_a_pull_area_sees_tiles_made_and_remade_after_its_first_pull():
    server = RelayServer(RelayConfig(outages_s=((5.0, 6.0),)))
    server.store(1, (0, 0), 0, 10, b"a")
    assert _senders(server, 9, (0, 0), 20) == [1]
    server.store(2, (1, 0), 30, 40, b"b")  # a new tile inside the area
    assert _senders(server, 9, (0, 0), 50) == [1, 2]
    server.store(3, (0, 5), 60, 70, b"c")  # a new tile outside it
    assert _senders(server, 9, (0, 0), 80) == [1, 2]
    # the sweep at 2.5 s deletes both emptied tiles; storing again makes new ones
    server.store(4, (0, 0), int(2.5 * S), int(2.5 * S), b"d")
    server.store(5, (-1, 1), int(2.5 * S), int(2.5 * S), b"e")
    assert _senders(server, 9, (0, 0), int(2.6 * S)) == [4, 5]
    server.store(6, (0, 0), int(6.5 * S), int(6.5 * S), b"f")  # after the outage: restarted empty
    assert _senders(server, 9, (0, 0), int(6.6 * S)) == [6]


def test_a_message_pushed_on_its_senders_behalf_is_kept_once_as_the_senders():
    server = RelayServer()
    assert server.store(7, (0, 0), 100, 150, b"copy", relayed_by=1) == Outcome.DELIVERED
    assert server.store(7, (0, 0), 100, 160, b"copy", relayed_by=2) == Outcome.SUPERSEDED  # the same message
    assert server.store(7, (0, 0), 90, 170, b"older", relayed_by=3) == Outcome.SUPERSEDED
    (message,) = server.serve(4, (0, 0), 200).messages()
    assert (message.sender, message.payload, message.server_ns, message.relayed_by) == (7, b"copy", 150, 1)
    assert server.store(7, (0, 0), 120, 210, b"own") == Outcome.DELIVERED  # the sender's newer push replaces it
    (message,) = server.serve(4, (0, 0), 220).messages()
    assert (message.payload, message.relayed_by) == (b"own", -1)
    assert _senders(server, 7, (0, 0), 230) == []  # nor is a copy of its own message served to the sender
