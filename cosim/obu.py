"""On-board units and the paper's Table I radio scenarios.

Type 1 has IEEE 802.11p only, type 2 cellular (LTE) only, type 3 both and relays between the
two. A named scenario fixes the shares of the three types; `mixed` takes configurable shares
(default one third each, the paper's "V2X FL").
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np

from radios.config import ConfigError, check_choice


class Obu(IntEnum):
    """Which radios a vehicle carries (Table I's types)."""

    DSRC = 1  # IEEE 802.11p only
    CELLULAR = 2  # LTE only
    DUAL = 3  # both, and relays between them


#: The technologies (`cosim.technologies.TECHNOLOGIES`) each OBU type carries; a type with two or more
#: relays between them. A new type is a new entry, and a new entry in the scenarios' shares.
OBU_TECHNOLOGIES: dict[int, tuple[str, ...]] = {Obu.DSRC: ("80211p",), Obu.CELLULAR: ("lte",),
                                                 Obu.DUAL: ("80211p", "lte")}


#: Table I scenarios: shares of (type 1, type 2, type 3), then of any type added to OBU_TECHNOLOGIES (a
#: scenario may name fewer shares than there are types: the rest are 0).
RADIO_SCENARIOS: dict[str, tuple[float, ...]] = {
    "scenario1": (0.0, 1.0, 0.0),  # all cellular: the paper's "V2I FL"
    "scenario2": (1.0, 0.0, 0.0),  # all 802.11p
    "scenario3": (1 / 3, 1 / 3, 1 / 3),  # Table I's A (802.11p), C (cellular), B (both)
    "scenario4": (0.0, 0.0, 1.0),  # all both
    "mixed": (1 / 3, 1 / 3, 1 / 3),  # configurable: the paper's "V2X FL"
}


#: How far from 1 the given shares may sum (they are then scaled to sum to 1).
SHARES_SUM_TOLERANCE = 1e-3


def obu_shares(scenario: str, shares: tuple[float, float, float] | None = None) -> tuple[float, ...]:
    """The (type 1, type 2, type 3) shares of `scenario`; `shares` only for `mixed`."""
    check_choice("scenario", scenario, RADIO_SCENARIOS)
    if shares is None:
        return RADIO_SCENARIOS[scenario]
    if scenario != "mixed":
        raise ConfigError("shares", shares, "no shares unless scenario is 'mixed'")
    if (len(shares) != 3 or any(isinstance(s, bool) or not isinstance(s, int | float) or not 0 <= s <= 1
                                for s in shares)
            or not math.isclose(sum(shares), 1.0, abs_tol=SHARES_SUM_TOLERANCE)):
        raise ConfigError("shares", shares, f"three shares in [0, 1] (types 1, 2, 3) that sum to 1 "
                                            f"(within {SHARES_SUM_TOLERANCE:g})")
    # Shares written to a few digits (0.3333 x 3) are scaled to sum to 1; shares that already do (to 1e-9, the
    # tolerance before) are kept as given, so that the runs made with them are reproduced bit for bit.
    total = math.fsum(shares)
    scale = 1.0 if math.isclose(total, 1.0, abs_tol=1e-9) else total
    return tuple(float(s) / scale for s in shares)  # type: ignore[return-value]


def draw_obus(n: int, shares: tuple[float, ...], rng: np.random.Generator) -> np.ndarray:
    """An OBU type for each of `n` vehicles, drawn independently with the given shares (of the types of
    OBU_TECHNOLOGIES, in its order)."""
    types = np.array(list(OBU_TECHNOLOGIES)[: len(shares)], dtype=np.int8)
    return rng.choice(types, size=n, p=np.asarray(shares))
