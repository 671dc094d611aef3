"""The paper's sweeps (Section IV) as data: which parameter, which values, which modes, and the run keys.

Every (mode, federation, safety layer, x, seed index) is one independent run. Its seed depends on (sweep, x,
seed index) only, so the modes of one x and seed index drive the same traffic (common random
numbers: their difference is the mode's, not the traffic's), and on nothing else, so the
numbers never depend on the worker count or the order in which runs finish. Outages (fault injection: every
LTE base station, or the relay server, down for a while) are part of a run's spec and key when set, and
leave its seed alone, so a faulty run drives the same traffic as its fault-free twin.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass

from cosim.appconfig import MODES, AppConfig, CommConfig
from cosim.fedavg import FEDAVG_MODES
from cosim.runconfig import RunConfig
from cosim.safety import SafetyConfig
from experiments.configs import build_config
from experiments.models import (
    DEFAULT_DECISION,
    DEFAULT_FRESHNESS_S,
    DEFAULT_T_U_S,
    PRIORS,
    check_run_prior,
    freshness_tag,
    relay_tag,
    t_u_tag,
)
from radios.config import ConfigError, check_choice


@dataclass(frozen=True)
class Sweep:
    """One figure's sweep: the x parameter, its values, and the fixed settings of the others."""

    name: str
    parameter: str  # flow_rate | departure_speed | sim_time | reward
    values: tuple[float, ...]
    x_label: str
    figure: str

    @property
    def x_scale(self) -> float:
        """What x is divided by where it is shown in `x_label`'s unit (sim time: s -> min)."""
        return 60.0 if self.parameter == "sim_time" else 1.0

    def config(self, x: float, sim_time_s: float | None) -> tuple[float, float, float]:
        """(flow rate veh/h, departure speed m/s, sim time s) of the run at x."""
        flow, speed, time_s = 1400.0, 7.5, 300.0
        if self.parameter == "flow_rate":
            flow = x
        elif self.parameter == "departure_speed":
            speed = x
        elif self.parameter == "sim_time":
            time_s = x
        return flow, speed, sim_time_s if sim_time_s is not None and self.parameter != "sim_time" else time_s


SWEEPS: dict[str, Sweep] = {
    "flow_rate": Sweep("flow_rate", "flow_rate", (1000, 1200, 1400, 1600, 1800), "merge flow rate (veh/h)",
                       "fig5_flow_rate.png"),
    "departure_speed": Sweep("departure_speed", "departure_speed", (7.5, 10, 12.5, 15, 17.5, 20),
                             "merge departure speed (m/s)", "fig6_departure_speed.png"),
    "sim_time": Sweep("sim_time", "sim_time", (300, 600, 900, 1200, 1500, 1800), "simulation time (min)",
                      "fig7_sim_time.png"),
    "reward": Sweep("reward", "reward", (1400,), "mode", "reward.png"),
}
LONG_SIM_TIME_S = 2700.0
QUICK_SEEDS = 2
QUICK_SIM_TIME_S = 60.0


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep."""

    sweep: str
    mode: str
    fedavg: str
    x: float
    seed_index: int
    flow_rate_veh_h: float
    departure_speed_m_s: float
    sim_time_s: float
    safety: str = "off"  # SafetyConfig.label (records written before the safety layer existed are `off` runs)
    reward: str = "capped"
    prior: str = "none"  # PRIORS: none | trained (experiments.train's model of this mode, federation, safety, reward,
    # t_u) | trained-<safety> (that model trained behind another safety layer)
    t_u_s: float = DEFAULT_T_U_S  # Algorithm 1's update interval (Flow's merge example steps its RL agents every 1 s)
    bs_outages_s: tuple[tuple[float, float], ...] = ()  # (start, end) of every base station's outages
    server_outages_s: tuple[tuple[float, float], ...] = ()  # (start, end) of the relay server's outages
    decision_s: float | None = None  # the learners' decision interval (None: every t_u, Algorithm 1 as printed)
    credit: str = "chosen"  # the action a Q-update credits (cosim.appconfig.CREDITS)
    #: What the relay server keeps of a relay's push (cosim.appconfig.RELAY_TO_SERVER; records made before it
    #: existed are `frame` runs, whatever the default becomes).
    relay_to_server: str = "frame"
    #: True: this seed index's runs at every simulated time of the sim_time sweep are one run, read at each
    #: time (`cosim.simulation.run_to`, the same as a run of that length), so the seed does not depend on x.
    #: (False in records made before, each time then a run of its own.)
    one_run: bool = False
    #: How old a message the application still acts on (`cosim.appconfig.AppConfig.freshness_s`; records made
    #: before it was an option are 1 s runs).
    freshness_s: float = DEFAULT_FRESHNESS_S

    def __post_init__(self) -> None:
        # A record's JSON holds lists: the spec read back from it is the same value as the one that ran.
        for name in ("bs_outages_s", "server_outages_s"):
            object.__setattr__(self, name, tuple((float(a), float(b)) for a, b in getattr(self, name)))
        if self.prior == f"trained-{self.safety}":  # a layer's own model: one spec, one key, one run
            object.__setattr__(self, "prior", "trained")

    @property
    def outages(self) -> str:
        """The outages as a name ("none" without any), e.g. "bs100-130_server200-230"."""
        return outage_name(self.bs_outages_s, self.server_outages_s)

    @property
    def decision(self) -> str:
        """The decision timing as names say it (`cosim.appconfig.AppConfig.decision_label`: t_u, 1s-made)."""
        return AppConfig(t_u_s=self.t_u_s, decision_s=self.decision_s, credit=self.credit).decision_label

    @property
    def seed(self) -> int:
        """Deterministic in (sweep, x, seed index): the same traffic for every mode (and, for `one_run`,
        at every x)."""
        x = "all" if self.one_run else f"{self.x:g}"
        return zlib.crc32(f"{self.sweep}|{x}|{self.seed_index}".encode()) & 0x7FFFFFFF

    @property
    def key(self) -> str:
        variant = "".join(f"_{v}" for v, default in ((self.safety, "off"), (self.reward, "capped"),
                                                      (self.prior, "none"), (t_u_tag(self.t_u_s), ""),
                                                      (freshness_tag(self.freshness_s), ""),
                                                      (self.decision, DEFAULT_DECISION),
                                                      (relay_tag(self.relay_to_server), ""))
                          if v != default)
        outages = "" if self.outages == "none" else f"_{self.outages}"
        return (f"{self.mode}_{self.fedavg}{variant}_x{self.x:g}_t{self.sim_time_s:g}_seed{self.seed_index}"
                f"{outages}")

    def run_config(self) -> RunConfig:
        check_choice("prior", self.prior, PRIORS)
        return build_config(self.mode, flow_rate_veh_h=self.flow_rate_veh_h,
                            departure_speed_m_s=self.departure_speed_m_s, sim_time_s=self.sim_time_s,
                            seed=self.seed, fedavg=None if self.mode == "none" else self.fedavg,  # none: no FL
                            safety=SafetyConfig.from_label(self.safety), reward_form=self.reward, t_u_s=self.t_u_s,
                            prior=self.prior, decision_s=self.decision_s, credit=self.credit,
                            freshness_s=self.freshness_s, relay_to_server=self.relay_to_server,
                            bs_outages_s=self.bs_outages_s, server_outages_s=self.server_outages_s)


def outage_name(bs_outages_s: Sequence[tuple[float, float]], server_outages_s: Sequence[tuple[float, float]]) -> str:
    """Outages as a name for keys, tables and figures: "none", or e.g. "bs100-130_server200-230"."""
    parts = [f"{kind}{start:g}-{end:g}" for kind, intervals in (("bs", bs_outages_s), ("server", server_outages_s))
             for start, end in intervals]
    return "_".join(parts) or "none"


def plan(sweep: Sweep, *, seeds: int, modes: tuple[str, ...], fedavgs: tuple[str, ...],
         values: tuple[float, ...] | None = None, sim_time_s: float | None = None,
         long: bool = False, safety: str = "informed", reward: str = "capped", prior: str = "none",
         t_u_s: float = DEFAULT_T_U_S, decision_s: float | None = None, credit: str = "chosen",
         freshness_s: float = DEFAULT_FRESHNESS_S, relay_to_server: str = CommConfig.relay_to_server,
         bs_outages_s: tuple[tuple[float, float], ...] = (),
         server_outages_s: tuple[tuple[float, float], ...] = ()) -> list[RunSpec]:
    """Every run of a sweep, in a fixed order."""
    if seeds < 1:
        raise ConfigError("seeds", seeds, "an integer >= 1")
    for mode in modes:
        check_choice("modes", mode, MODES)
    for fedavg in fedavgs:
        check_choice("fedavg", fedavg, FEDAVG_MODES)  # none with radios: knowledge and safety without Algorithm 2
    if values is not None and sweep.parameter == "reward":
        raise ConfigError("values", values, f"no values: the {sweep.name} sweep has its one point")
    xs = values if values is not None else sweep.values + ((LONG_SIM_TIME_S,) if long and
                                                            sweep.parameter == "sim_time" else ())
    # Each run once, however often it is asked for: x values alike in the key (1000 and 1e3) are one point.
    modes, fedavgs = tuple(dict.fromkeys(modes)), tuple(dict.fromkeys(fedavgs))
    points: dict[str, float] = {}
    for x in xs:
        points.setdefault(f"{float(x):g}", float(x))
    xs = tuple(points.values())
    specs = []
    for x in xs:
        flow, speed, time_s = sweep.config(x, sim_time_s)
        for mode in modes:
            for fedavg in (("none",) if mode == "none" else fedavgs):
                for i in range(seeds):
                    specs.append(RunSpec(sweep.name, mode, fedavg, float(x), i, flow, speed, time_s, safety,
                                         reward, prior, t_u_s, bs_outages_s, server_outages_s, decision_s,
                                         credit, relay_to_server, one_run=sweep.parameter == "sim_time",
                                         freshness_s=freshness_s))
    for spec in specs:
        check_run_prior(spec.run_config(), spec.mode, spec.prior)  # validates every value before anything runs
    return specs
