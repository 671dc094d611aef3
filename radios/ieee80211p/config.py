"""Frozen, validated configuration of the 802.11p radio: PHY, channel (propagation) and MAC."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field

from radios.config import (
    ConfigError,
    check_choice,
    check_finite,
    check_int,
    check_non_negative,
    check_positive,
    check_range,
)
from radios.ieee80211p import constants as k
from radios.propagation.chain import Chain, PropagationModel
from radios.propagation.fading import LogNormalShadowing, NakagamiFading
from radios.propagation.pathloss import FreeSpace, LogDistance, TwoRayInterference

#: Path-loss models by name (`ChannelConfig.pathloss`), each made from the channel's settings; a new model is
#: one more entry, e.g. `PATHLOSS_MODELS["obstacles"] = lambda channel: Obstacles(...)`.
PATHLOSS_MODELS: dict[str, Callable[[ChannelConfig], PropagationModel]] = {
    "freespace": lambda c: FreeSpace(c.carrier_hz, c.exponent),
    "logdistance": lambda c: LogDistance(c.exponent, c.ref_loss_db),
    "tworay": lambda c: TwoRayInterference(c.carrier_hz, c.antenna_height_m, c.antenna_height_m, c.permittivity),
}


@dataclass(frozen=True)
class PhyConfig:
    """Transmitter and receiver: data rate, powers, thresholds."""

    rate_mbps: float = 6.0
    tx_power_dbm: float = k.TX_POWER_DBM
    antenna_gain_dbi: float = 0.0  # each of the transmit and receive antennas
    sensitivity_dbm: float = k.SENSITIVITY_DBM
    noise_figure_db: float = k.NOISE_FIGURE_DB
    cca_threshold_dbm: float = k.CCA_THRESHOLD_DBM

    def __post_init__(self) -> None:
        check_choice("rate_mbps", self.rate_mbps, tuple(k.OFDM_RATES))
        check_range("tx_power_dbm", self.tx_power_dbm, -30.0, 45.0)
        check_range("antenna_gain_dbi", self.antenna_gain_dbi, -20.0, 20.0)
        check_range("sensitivity_dbm", self.sensitivity_dbm, -130.0, 0.0)
        check_range("noise_figure_db", self.noise_figure_db, 0.0, 30.0)
        check_range("cca_threshold_dbm", self.cca_threshold_dbm, -130.0, 0.0)


@dataclass(frozen=True)
class ChannelConfig:
    """Propagation: a path-loss model by name (`PATHLOSS_MODELS`), then optional Nakagami fading and log-normal
    shadowing."""

    pathloss: str = "logdistance"
    carrier_hz: float = k.CARRIER_HZ
    exponent: float = 2.0  # logdistance exponent; freespace alpha
    ref_loss_db: float = k.LOG_DISTANCE_REF_LOSS_DB  # logdistance loss at 1 m
    antenna_height_m: float = k.ANTENNA_HEIGHT_M  # tworay, same for every node
    permittivity: float = k.TWO_RAY_PERMITTIVITY  # tworay
    nakagami_m: float = 0.0  # 0: no fading
    nakagami_by_distance: bool = False  # m = 1.5 below 80 m, 0.75 beyond (overrides nakagami_m)
    shadowing_sigma_db: float = 0.0  # 0: no shadowing

    def __post_init__(self) -> None:
        check_choice("pathloss", self.pathloss, PATHLOSS_MODELS)
        check_range("carrier_hz", self.carrier_hz, 1e8, 1e11)
        check_range("exponent", self.exponent, 1.0, 6.0)
        check_finite("ref_loss_db", self.ref_loss_db)
        check_positive("antenna_height_m", self.antenna_height_m)
        check_range("permittivity", self.permittivity, 1.0, 100.0)
        check_non_negative("nakagami_m", self.nakagami_m)
        if 0.0 < self.nakagami_m < 0.5:
            raise ConfigError("nakagami_m", self.nakagami_m, "0 (no fading) or a number >= 0.5")
        check_choice("nakagami_by_distance", self.nakagami_by_distance, (False, True))
        check_range("shadowing_sigma_db", self.shadowing_sigma_db, 0.0, 20.0)

    def chain(self) -> Chain:
        """The propagation chain these settings describe."""
        models = [PATHLOSS_MODELS[self.pathloss](self)]
        if self.nakagami_by_distance:
            models.append(NakagamiFading(m_by_distance=True))
        elif self.nakagami_m > 0:
            models.append(NakagamiFading(self.nakagami_m))
        if self.shadowing_sigma_db > 0:
            models.append(LogNormalShadowing(self.shadowing_sigma_db))
        return Chain(models)


@dataclass(frozen=True)
class MacConfig:
    """EDCA queues."""

    queue_length: int = k.QUEUE_LENGTH  # frames per access category

    def __post_init__(self) -> None:
        check_int("queue_length", self.queue_length, low=1)


@dataclass(frozen=True)
class Ieee80211pConfig:
    """The whole radio; `record_receptions=False` keeps no rows, only running totals (`Records`)."""

    phy: PhyConfig = field(default_factory=PhyConfig)
    channel: ChannelConfig = field(default_factory=ChannelConfig)
    mac: MacConfig = field(default_factory=MacConfig)
    record_receptions: bool = True

    def __post_init__(self) -> None:
        check_choice("record_receptions", self.record_receptions, (False, True))

    def to_dict(self) -> dict[str, object]:
        """JSON-serialisable form, stored with a run's results."""
        return asdict(self)
