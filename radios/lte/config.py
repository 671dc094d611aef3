"""LTE access configuration: one frozen dataclass, validated on construction.

Defaults and where they come from
- one site with a 1000 m coverage radius: an assumption, one macro cell covering the whole merge road
  (600 m + 200 m of highway, a 300 m ramp) from the merge point; the site is at (0, 0) for the radio
  alone, a co-simulation run puts it at the scenario's merge point (`cosim.appconfig.ENB_SITES`), and
  `hex_sites(...)` lays out larger maps;
- 10 MHz = 50 resource blocks per TTI in each direction (TS 36.101 Table 5.6-1);
- CQI 8 uplink (16QAM, rate 490/1024, 1.91 bit/RE) and CQI 10 downlink (64QAM, rate 466/1024,
  2.73 bit/RE) (TS 36.213 Table 7.2.3-1): an assumption for a mid-cell vehicle, the middle of the
  CQI range LTE macro cells report; `*_cqi_by_distance` replaces it with a distance-band table;
- SR period 10 ms with a uniformly random per-UE offset (TS 36.213 Table 10.1.5-1 allows 1-80 ms;
  10 ms, I_SR 15-34, is a common operator setting), grant 3 ms after the SR (eNB processing, from the
  user-plane latency budget of Holma & Toskala, "LTE for UMTS"), PUSCH 4 TTIs after the grant
  (TS 36.213 §8.0); `access="preallocated"` skips SR and grant (a grant every TTI, as Simu5G's
  pre-allocated access);
- round-robin scheduling (an assumption: the paper names no scheduler, and round robin is the
  baseline of LTE scheduling studies: Capozzi et al., "Downlink packet scheduling in LTE cellular
  networks: key design issues and a survey", IEEE COMST 2013), proportional fair as an option with
  a 100-TTI averaging window (an assumption; Jalali et al., "Data throughput of CDMA-HDR", VTC 2000, use about 1.7 s);
- BLER 0.1 per transmission, the usual LTE link-adaptation target (Holma & Toskala), at most 3
  retransmissions 8 ms apart (TS 36.321 §5.4.2, maxHARQ-Tx = 4 of TS 36.331);
- eNB <-> edge server one-way delay 2 ms plus a uniform jitter in [0, 0.5 ms): an assumption for a
  short edge link (MEC co-located with the aggregation site);
- downlink: 4 TTIs after the transmission TTI before the application sees the data (the UE's HARQ
  ACK is due in n + 4, TS 36.213 §10.1);
- PDCP discard timer 100 ms (TS 36.331 discardTimer ms100): an awareness message older than one
  10 Hz period has been superseded by the next, so it is dropped ("discarded") instead of queued;
- 35 bytes of IP/UDP/PDCP/RLC/MAC overhead per packet (see `constants`).
"""

from __future__ import annotations

from dataclasses import dataclass

from radios.config import (
    ConfigError,
    check_choice,
    check_finite,
    check_int,
    check_non_negative,
    check_positive,
    check_range,
)
from radios.lte import constants as c
from radios.outages import outage_intervals_ns
from radios.units import NS_PER_MS

ACCESS_MODES = ("sr", "preallocated")
SCHEDULERS = ("round-robin", "proportional-fair")
JITTERS = ("none", "uniform", "exponential")


def _check_cqi_table(field: str, table: tuple[tuple[float, int], ...], radius_m: float) -> None:
    """A distance-band table: (max_distance_m, cqi) pairs, distances increasing, covering the cell."""
    previous = 0.0
    for band in table:
        if not (isinstance(band, tuple | list) and len(band) == 2):
            raise ConfigError(field, band, "(max_distance_m, cqi) pairs")
        check_positive(field, band[0])
        check_int(field, band[1], 1)
        check_range(field, band[1], 1, 15)
        if band[0] <= previous:
            raise ConfigError(field, table, "strictly increasing distances")
        previous = band[0]
    if table and previous < radius_m:
        raise ConfigError(field, table, f"a last band reaching the cell radius ({radius_m:g} m)")


@dataclass(frozen=True)
class LteConfig:
    """LTE cells, MAC timing, capacity, HARQ, backhaul and fault injection (see the module docstring)."""

    sites_xy_m: tuple[tuple[float, float], ...] = ((0.0, 0.0),)
    cell_radius_m: float = 1000.0
    bandwidth_mhz: float = 10.0
    ul_cqi: int = 8
    dl_cqi: int = 10
    ul_cqi_by_distance: tuple[tuple[float, int], ...] = ()
    dl_cqi_by_distance: tuple[tuple[float, int], ...] = ()
    access: str = "sr"
    sr_period_ms: int = 10
    grant_delay_ttis: int = 3
    scheduler: str = "round-robin"
    pf_window_ttis: int = 100
    ul_bler: float = 0.1
    dl_bler: float = 0.1
    max_retx: int = 3
    backhaul_delay_ms: float = 2.0
    backhaul_jitter: str = "uniform"
    backhaul_jitter_ms: float = 0.5
    dl_decode_ttis: int = 4
    discard_timer_ms: int | None = 100
    sdu_overhead_bytes: int = c.SDU_OVERHEAD_BYTES
    base_station_outages_s: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        if not self.sites_xy_m:
            raise ConfigError("sites_xy_m", self.sites_xy_m, "at least one (x_m, y_m) site")
        for site in self.sites_xy_m:
            if not (isinstance(site, tuple | list) and len(site) == 2):
                raise ConfigError("sites_xy_m", site, "(x_m, y_m) pairs")
            check_finite("sites_xy_m", site[0])
            check_finite("sites_xy_m", site[1])
        check_positive("cell_radius_m", self.cell_radius_m)
        check_choice("bandwidth_mhz", self.bandwidth_mhz, c.RBS_PER_BANDWIDTH_MHZ)
        for name in ("ul_cqi", "dl_cqi"):
            check_int(name, getattr(self, name), 1)
            check_range(name, getattr(self, name), 1, 15)
        _check_cqi_table("ul_cqi_by_distance", self.ul_cqi_by_distance, self.cell_radius_m)
        _check_cqi_table("dl_cqi_by_distance", self.dl_cqi_by_distance, self.cell_radius_m)
        check_choice("access", self.access, ACCESS_MODES)
        check_choice("sr_period_ms", self.sr_period_ms, c.SR_PERIODS_MS)
        check_int("grant_delay_ttis", self.grant_delay_ttis, 1)
        check_choice("scheduler", self.scheduler, SCHEDULERS)
        check_int("pf_window_ttis", self.pf_window_ttis, 2)
        check_range("ul_bler", self.ul_bler, 0.0, 1.0)
        check_range("dl_bler", self.dl_bler, 0.0, 1.0)
        check_int("max_retx", self.max_retx, 0)
        check_non_negative("backhaul_delay_ms", self.backhaul_delay_ms)
        check_choice("backhaul_jitter", self.backhaul_jitter, JITTERS)
        check_non_negative("backhaul_jitter_ms", self.backhaul_jitter_ms)
        check_int("dl_decode_ttis", self.dl_decode_ttis, 0)
        if self.discard_timer_ms is not None:
            check_choice("discard_timer_ms", self.discard_timer_ms, (*c.PDCP_DISCARD_TIMERS_MS, None))
        check_int("sdu_overhead_bytes", self.sdu_overhead_bytes, 0)
        outage_intervals_ns("base_station_outages_s", self.base_station_outages_s)

    @property
    def n_rb(self) -> int:
        """Resource blocks per TTI in each direction."""
        return c.RBS_PER_BANDWIDTH_MHZ[self.bandwidth_mhz]

    @property
    def discard_timer_ns(self) -> int | None:
        """The PDCP discard timer in ns (None: never discard)."""
        return None if self.discard_timer_ms is None else self.discard_timer_ms * NS_PER_MS
