"""Small builders for LTE tests: the relay protocol over a network with chosen config, UEs placed and SR
offsets fixed (the LTE layer is exercised through the payloads the relay's pushes and pulls give it)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest
import simpy

from radios.lte import LteConfig, LteInterface, LteNetwork
from radios.relay import RelayConfig, RelayServer, V2nRelay

MS = 1_000_000

# No HARQ errors and no backhaul jitter: every instant is known exactly.
EXACT = {"ul_bler": 0.0, "dl_bler": 0.0, "backhaul_jitter": "none"}


def build(env: simpy.Environment, seed: int = 1, relay: RelayConfig | None = None, **config) -> V2nRelay:
    """The relay protocol over a network on `env` with `LteConfig(**config)` and a fresh relay server."""
    return V2nRelay(LteNetwork(env, LteConfig(**config), np.random.SeedSequence(seed)), RelayServer(relay))


def place(net: V2nRelay, xy_m: Sequence[tuple[float, float]], offsets: Sequence[int] | None = None,
          first_id: int = 0) -> list[LteInterface]:
    """Add one UE per position (ids from first_id), optionally forcing their SR offsets."""
    ues = [net.lte.add_ue(first_id + i) for i in range(len(xy_m))]
    net.lte.set_positions(np.arange(first_id, first_id + len(xy_m)), np.asarray(xy_m, dtype=float))
    for ue, offset in zip(ues, offsets or [], strict=False):
        ue.sr_offset = offset
    return ues


def at(env: simpy.Environment, t_ns: int, action) -> None:
    """Run `action()` at simulated time t_ns."""
    def proc():
        yield env.timeout(t_ns - env.now)
        action()
    env.process(proc())


@pytest.fixture
def exact_net(env: simpy.Environment) -> V2nRelay:
    """The default network without HARQ errors or jitter."""
    return build(env, **EXACT)
