"""The compiled store functions give what they give as plain Python (NUMBA_DISABLE_JIT=1)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np

from radios.relay import RelayConfig, RelayServer

S = 1_000_000_000


def store_and_serve(seed: int) -> list:
    """A random day of pushes, copies pushed by relays, and pulls: every outcome and response, in order."""
    rng = np.random.default_rng(seed)
    server = RelayServer(RelayConfig(tile_m=100.0, ttl_s=0.5))
    out: list = []
    for step in range(400):
        now = step * S // 100
        sender, x, y = int(rng.integers(30)), float(rng.uniform(0, 600)), float(rng.uniform(0, 300))
        action = rng.integers(3)
        if action == 0:
            push_ns = now - int(rng.integers(0, S // 20))
            out.append(int(server.store(sender, server.tile_of(x, y), push_ns, now, b"p" * (sender + 1))))
        elif action == 1:
            senders = rng.integers(30, size=4)
            outcomes = server.store_copies(senders, rng.uniform(0, 600, 4), rng.uniform(0, 300, 4),
                                           now - rng.integers(0, S, 4), now, [b"c" * 3] * 4, sender)
            out.append(outcomes.tolist())
        else:
            response = server.serve(sender, server.tile_of(x, y), now)
            out.append([response.rows.tolist(), [len(p) for p in response.payloads], response.size_bytes])
    return out


def test_the_store_runs_the_same_compiled_and_as_plain_python():
    script = ("import json, sys; from tests.radios.relay.test_entries import store_and_serve; "
              "json.dump(store_and_serve(3), sys.stdout)")
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    plain = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True)
    compiled = store_and_serve(3)
    assert any(isinstance(o, list) and o and o[0] for o in compiled)  # some responses carry messages
    assert json.loads(plain.stdout) == compiled

