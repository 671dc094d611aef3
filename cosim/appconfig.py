"""Configuration of the vehicle application (Algorithm 1), the communication and the run modes."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from cosim.awareness import MAX_PIGGYBACK
from cosim.fedavg import FEDAVG_MODES
from cosim.learners import DEFAULT_LEARNER, learner_kind
from cosim.learning_config import QLearningConfig
from cosim.obu import RADIO_SCENARIOS, obu_shares
from cosim.reward import REWARD_FORMS
from cosim.safety import SafetyConfig
from cosim.state import StateSpace
from radios.config import ConfigError, check_choice, check_finite, check_int, check_positive, check_range, check_time_s
from radios.ieee80211p.config import ChannelConfig, Ieee80211pConfig
from radios.ieee80211p.frames import AccessCategory
from radios.lte.config import LteConfig
from radios.relay import RelayConfig
from radios.units import s_to_ns

COMM_KINDS = ("none", "radio", "oracle")
#: Where the LTE eNB stands: "merge", one site at the scenario's merge point (set when the run is assembled,
#: `cosim.simulation.enb_at_merge`), or "config", `lte.sites_xy_m` as given.
ENB_SITES = ("merge", "config")
#: What the relay server keeps of a type-3 relay's push (Table I, scenario 3; the paper does not say):
#: "frame", the relay's frame whole, its own message with the messages it piggybacks, stored as the
#: relay's, so every relay that heard a message serves its own copy (the setting of every committed
#: result); "messages", each piggybacked message stored as its own sender's, newest kept, so the server
#: serves one copy of each message however many relays pushed it.
RELAY_TO_SERVER = ("frame", "messages")
#: The vehicles' 802.11p channel: two-ray interference path loss with Nakagami fading (m = 1.5 below
#: 80 m, 0.75 beyond), the combination Veins uses for highway studies (Sommer et al., IEEE TVT 2011;
#: Nakagami parameters from Taliwal et al., VANET 2004); only per-reason counts are kept of receptions.
VEHICULAR_80211P = Ieee80211pConfig(channel=ChannelConfig(pathloss="tworay", nakagami_by_distance=True),
                                    record_receptions=False)
#: The edge relay server as a run uses it: of the per-message delivery table (vehicles² rows a second) only
#: what the record reads is kept, each message's age at delivery and which messages reached someone.
VEHICULAR_RELAY = RelayConfig(record_deliveries=False)


@dataclass(frozen=True)
class CommConfig:
    """How awareness messages travel: not at all, over the modelled radios, or ideally (oracle)."""

    kind: str = "radio"
    scenario: str = "mixed"  # Table I radio scenario (cosim.obu.RADIO_SCENARIOS)
    shares: tuple[float, float, float] | None = None  # only for "mixed": types 1, 2, 3
    relay: bool = True  # type-3 vehicles relay between 802.11p and the server
    relay_max_messages: int = 32  # piggybacked messages per frame at most
    relay_to_server: str = "frame"  # RELAY_TO_SERVER: what the server keeps of a relay's push
    access_category: str = "BE"  # EDCA access category of awareness messages
    ieee80211p: Ieee80211pConfig = field(default_factory=lambda: VEHICULAR_80211P)
    lte: LteConfig = field(default_factory=LteConfig)
    enb_site: str = "merge"  # ENB_SITES: "merge" replaces `lte.sites_xy_m` by the merge point
    relay_server: RelayConfig = field(default_factory=lambda: VEHICULAR_RELAY)

    def __post_init__(self) -> None:
        check_choice("comm", self.kind, COMM_KINDS)
        check_choice("enb_site", self.enb_site, ENB_SITES)
        check_choice("scenario", self.scenario, RADIO_SCENARIOS)
        check_choice("relay", self.relay, (True, False))
        check_int("relay_max_messages", self.relay_max_messages, 0)
        if self.relay_max_messages > MAX_PIGGYBACK:
            raise ConfigError("relay_max_messages", self.relay_max_messages, f"an integer in [0, {MAX_PIGGYBACK}]")
        check_choice("access_category", self.access_category, [ac.name for ac in AccessCategory])
        check_choice("relay_to_server", self.relay_to_server, RELAY_TO_SERVER)
        if self.shares is not None:
            object.__setattr__(self, "shares", obu_shares(self.scenario, tuple(self.shares)))

    @property
    def obu_shares(self) -> tuple[float, ...]:
        return obu_shares(self.scenario, self.shares)


CREDITS = ("chosen", "made", "shielded")


@dataclass(frozen=True)
class AppConfig:
    """Algorithm 1 on every learning vehicle."""

    t_u_s: float = 0.1
    freshness_s: float = 1.0
    fedavg: str = "scalars"
    reward_form: str = "capped"
    t_min_s: float = 2.0
    collision_reward: float = -1.0
    penetration: float = 1.0
    qtable_max_entries: int = 256  # most-visited entries a `qtable` message carries (802.11p: 280 at most fit)
    learner: str = DEFAULT_LEARNER  # a kind of `cosim.learners.LEARNERS`
    qlearning: QLearningConfig = field(default_factory=QLearningConfig)
    states: StateSpace = field(default_factory=StateSpace)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    # How often the learners update their tables and choose: None is every t_u (Algorithm 1 as printed);
    # a multiple of t_u holds each action that long while messages still go every t_u (Flow's RL step is 1 s).
    decision_s: float | None = None
    # Which action an update credits: the one `chosen`, or the one nearest the speed change `made` over the
    # decision interval, i.e. what the safety layer let through (post-posed shielding, Alshiekh et al., AAAI 2018),
    # or `shielded`: made where the layer capped the speed, chosen where only the 0 m/s floor or the top speed
    # held it (under `made` a decelerate at a standstill is credited to keep speed, so its entry never learns).
    credit: str = "chosen"

    def __post_init__(self) -> None:
        check_time_s("t_u_s", self.t_u_s)  # (integer nanoseconds hold it: the decision interval's check converts it)
        if self.decision_s is not None:
            check_time_s("decision_s", self.decision_s)
            if s_to_ns(self.decision_s) % s_to_ns(self.t_u_s):
                raise ConfigError("decision_s", self.decision_s, f"None or a multiple of t_u_s ({self.t_u_s:g} s)")
        check_choice("credit", self.credit, CREDITS)
        check_positive("freshness_s", self.freshness_s)
        check_choice("fedavg", self.fedavg, FEDAVG_MODES)
        check_choice("reward_form", self.reward_form, REWARD_FORMS)
        learner_kind(self.learner)
        check_positive("t_min_s", self.t_min_s)
        check_finite("collision_reward", self.collision_reward)
        check_range("penetration", self.penetration, 0.0, 1.0)
        if isinstance(self.qtable_max_entries, bool) or not isinstance(self.qtable_max_entries, int) \
                or self.qtable_max_entries < 1:
            raise ConfigError("qtable_max_entries", self.qtable_max_entries, "an integer >= 1")

    @property
    def decision_label(self) -> str:
        """The decision timing as names say it: `t_u` for Algorithm 1 as printed (a decision every t_u, crediting
        the action chosen), else the interval (`1s`) and/or the credit (`1s-made`, `t_u-made`, `1s-shielded`)."""
        interval = "t_u" if self.decision_s is None else f"{self.decision_s:g}s"
        return interval + ("" if self.credit == "chosen" else f"-{self.credit}")


#: The paper's modes as presets: (communication, federation).
MODES: dict[str, tuple[CommConfig, str]] = {
    "none": (CommConfig(kind="none"), "none"),  # the paper's "without FL"
    "v2n": (CommConfig(kind="radio", scenario="scenario1"), "scalars"),  # the paper's "V2I FL"
    "v2x": (CommConfig(kind="radio", scenario="mixed"), "scalars"),  # the paper's "V2X FL"
    "oracle": (CommConfig(kind="oracle"), "scalars"),  # ideal communication: the upper bound
}


def mode_preset(mode: str, app: AppConfig | None = None) -> tuple[CommConfig, AppConfig]:
    """The communication and application configs of a named mode."""
    check_choice("mode", mode, MODES)
    comm, fedavg = MODES[mode]
    return comm, replace(app or AppConfig(), fedavg=fedavg)
