"""Latency and HARQ statistics of a cell under a periodic load, against the analytic laws of the model.

Every UE pushes a 100-byte message and pulls once per period, at a random instant of each period (a
fixed phase would fix each UE's SR wait, and the sample would hold only as many of them as UEs), with the
defaults (SR every 10 ms, BLER 0.1 and 3 retransmissions, 2 ms + U[0, 0.5 ms) backhaul).
The loads are light enough that no packet waits for RBs, so the unloaded laws hold exactly:
  uplink   = U[0, 10 ms) SR wait + 3 grant + 4 n+4 + 1 TTI + 8 ms K + 2 + U[0, 0.5 ms) backhaul,
  downlink = 2 + U[0, 0.5 ms) backhaul + U(0, 1 ms] wait for the TTI + 1 + 4 decode + 8 ms K,
with K the truncated geometric number of retransmissions of a delivered block (`harq`). The p95 of these
laws and their density there are taken from 400 000 draws of them (numpy, not the simulator).
Tolerances: mean within 2 % (a packet waiting for the next TTI would add 0.5 ms, 3 %), p95 within 4
standard errors of an empirical p95 of n samples, sqrt(0.95 x 0.05 / n) / density (~1.3 ms at n = 6000:
the p95 lies in the K = 1 band, where the density is only ~0.009 per ms), each HARQ outcome share within 4
binomial standard errors (+ 1 / n).
"""

from __future__ import annotations

import numpy as np
import pytest
import simpy

from radios.lte import expected_downlink_ms, expected_uplink_ms
from radios.relay import RelayConfig
from tests.radios.lte.conftest import MS, build

P, MAX_RETX = 0.1, 3
HARQ_LAW = np.array([(1 - P) * P**k for k in range(MAX_RETX + 1)] + [P ** (MAX_RETX + 1)])


def _load(n_ues: int, period_ms: int, seconds: float, relay: RelayConfig | None, seed: int):
    """UEs uniformly in the 1000 m cell, each pushing and pulling at a random instant of every period."""
    env = simpy.Environment()
    net = build(env, seed=seed, relay=relay)
    rng = np.random.default_rng(seed + 100)
    radius, angle = 1000.0 * np.sqrt(rng.random(n_ues)), 2 * np.pi * rng.random(n_ues)
    ues = [net.lte.add_ue(i) for i in range(n_ues)]
    net.lte.set_positions(np.arange(n_ues), np.column_stack([radius * np.cos(angle), radius * np.sin(angle)]))
    period_ns, end_ns = period_ms * MS, int(seconds * 1000) * MS

    def vehicle(ue, instants_ns: list[int]):
        for period_start, instant in zip(range(0, end_ns, period_ns), instants_ns, strict=False):
            yield env.timeout(period_start + instant - env.now)
            net.push(ue, b"m" * 100)
            net.pull(ue)

    for ue in ues:
        env.process(vehicle(ue, rng.integers(0, period_ns, end_ns // period_ns).tolist()))
    env.run(until=end_ns + 300 * MS)
    return net


def _analytic_laws_ms() -> tuple[np.ndarray, np.ndarray]:
    """Draws of the unloaded uplink and downlink laws (module docstring)."""
    rng = np.random.default_rng(0)
    n = 400_000
    k = rng.choice(MAX_RETX + 1, n, p=HARQ_LAW[:-1] / HARQ_LAW[:-1].sum())
    backhaul = 2.0 + 0.5 * rng.random(n)
    uplink = 10.0 * rng.random(n) + 3 + 4 + 1 + 8 * k + backhaul
    downlink = backhaul + (1.0 - rng.random(n)) + 1 + 4 + 8 * k
    return uplink, downlink


def _assert_p95_matches(sample_ms: np.ndarray, law_ms: np.ndarray) -> None:
    p95 = np.percentile(law_ms, 95)
    density = np.mean(np.abs(law_ms - p95) < 0.5)  # per ms, over +-0.5 ms
    tolerance = 4 * np.sqrt(0.95 * 0.05 / sample_ms.size) / density
    assert np.percentile(sample_ms, 95) == pytest.approx(p95, abs=tolerance)


def _within_binomial(retx: np.ndarray, lost: np.ndarray) -> None:
    n = retx.size
    shares = np.array([np.mean((retx == k) & ~lost) for k in range(MAX_RETX + 1)] + [lost.mean()])
    bound = 4 * np.sqrt(HARQ_LAW * (1 - HARQ_LAW) / n) + 1 / n
    assert np.all(np.abs(shares - HARQ_LAW) <= bound), (shares, HARQ_LAW)


# 10 UEs at 10 Hz (responses of up to 9 messages: one transport block); 300 UEs at 1 Hz with 10 m tiles
# (near-empty responses), so 300 UEs share the TTI handler while no packet waits for RBs.
@pytest.mark.parametrize(("n_ues", "period_ms", "seconds", "relay"), [
    (10, 100, 60.0, None),
    (300, 1000, 20.0, RelayConfig(tile_m=10.0)),
])
def test_latency_and_harq_shares_follow_the_unloaded_laws(n_ues, period_ms, seconds, relay):
    net = _load(n_ues, period_ms, seconds, relay, seed=n_ues)
    pushes, pulls, deliveries = net.push_table(), net.pull_table(), net.delivery_table()
    # (superseded: reached the server after the UE's next push, at most a few HARQ round trips later)
    assert set(pushes["outcome"].tolist()) <= {"delivered", "superseded", "harq exhausted"}
    ok = pushes["server_ns"] >= 0
    assert ok.sum() >= 5900
    uplink_ms = pushes["uplink_ns"][ok] / MS
    uplink_law, downlink_law = _analytic_laws_ms()
    assert uplink_ms.mean() == pytest.approx(expected_uplink_ms(net.lte.config), rel=0.02)
    _assert_p95_matches(uplink_ms, uplink_law)
    _within_binomial(pushes["ul_retx"], pushes["outcome"] == "harq exhausted")

    answered = pulls["outcome"] == "delivered"
    downlink_ms = (pulls["delivered_ns"] - pulls["served_ns"])[answered] / MS
    assert answered.sum() >= 0.99 * ok.sum()
    assert downlink_ms.mean() == pytest.approx(expected_downlink_ms(net.lte.config), rel=0.02)
    _assert_p95_matches(downlink_ms, downlink_law)
    served = pulls["served_ns"] >= 0
    _within_binomial(pulls["dl_retx"][served], (pulls["outcome"] == "harq exhausted")[served])
    if n_ues == 10:
        assert deliveries["downlink_ns"].size > 0
