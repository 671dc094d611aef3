"""Reception decisions at the locked receivers of finished frames, in one batch (Veins' Decider80211p).

The channel core gives, for each reception it locked on, the received power and the maximum interference
over the frame after its preamble, so the minimum SINR is power / (noise + interference). Success is drawn
with the NIST model: one draw for the SIGNAL field (24 bits at BPSK 1/2) and one for the rest at the data
rate, none where both success rates are exactly 1 in floating point (the outcome is certain). Broadcast has
no acknowledgement, so nothing here feeds back into channel access: a batch of frames is decided at once.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from radios.ieee80211p import constants as k
from radios.ieee80211p import error_model
from radios.ieee80211p.phy import psdu_bits


class Decider:
    """The NIST decision over many receptions at once, with its own generator."""

    def __init__(self, rate_mbps: float, noise_mw: float, rng: np.random.Generator) -> None:
        self.rate_mbps = rate_mbps
        self.noise_mw = noise_mw
        self.rng = rng

    def decode(self, power_mw: np.ndarray, interference_mw: np.ndarray, frame_of: np.ndarray,
               payload_bytes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per locked reception (of frame `frame_of`, an index into the frames' `payload_bytes`): (linear
        minimum SINR, whether both draws passed)."""
        sinr = power_mw / (self.noise_mw + interference_mw)
        models = np.array([_payload_model(self.rate_mbps, b) for b in payload_bytes.tolist()]).reshape(-1, 2)
        n_bits, certain = models[frame_of, 0], models[frame_of, 1]
        ok = sinr >= certain  # there both draws would succeed whatever they are: none is needed
        unsure = (~ok).nonzero()[0]
        if unsure.size:
            draws = self.rng.gumbel(size=2 * unsure.size)  # per receiver: SIGNAL field, then the rest
            ok[unsure] = error_model.frame_draws_pass(self.rate_mbps, sinr[unsure], n_bits[unsure],
                                                      draws[:unsure.size], draws[unsure.size:])
        return sinr, ok


@lru_cache(maxsize=4096)
def _payload_model(rate_mbps: float, payload_bytes: int) -> tuple[int, float]:
    """Bits after the SIGNAL field, and the linear SINR from which both draws always succeed (a hair above it
    in linear terms, so that rounding the conversion cannot skip a draw)."""
    n_bits = psdu_bits(payload_bytes)
    certain_db = max(error_model.certain_db(k.SIGNAL_RATE_MBPS, k.SIGNAL_BITS),
                     error_model.certain_db(rate_mbps, n_bits))
    return n_bits, 10.0 ** (certain_db / 10.0) * (1 + 1e-12)
