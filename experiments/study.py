"""The settings of the study the committed results are made with: the command lines' defaults.

Each is a documented model choice; the paper-faithful one (Algorithm 1 as printed, no layer choices) stays
one option away. Figures are named by what differs from the study (`experiments.plot.variant_suffix`), so
its figures have the plain names; records and models keep names that tag what differs from Algorithm 1, so
that a key never changes meaning when a default does.

- `yield_at` stop_line, `junction` lanes (`cosim.safety`): under at_once the first ramp vehicle that hears
  the highway is braked to a stop after its departure and blocks the ramp for good (README, "Safety layer").
- `precedence` radar (`cosim.safety`): under rule a ramp and a highway vehicle inside the junction can each
  wait for the other for good, since the rule orders them by distance to the merge point while each one's
  radar orders them along the converging lanes (README, "Safety layer": who goes first on the junction).
- `decision_s` 1 s, `credit` shielded (`cosim.appconfig.AppConfig`): Flow's RL step in its merge example, and a
  Q-update that credits the speed change the layer let through (post-posed shielding, Alshiekh et al.,
  AAAI 2018), except where the speed is what the chosen action gives clipped to [0, top speed]; with
  decisions every t_u crediting the action chosen the trained fleets queue at 1.4-2.0 m/s, and under made a
  "decelerate" at a standstill is credited to "keep speed", so a free head vehicle can stand for good.
- `freshness_updates` 10 (`cosim.appconfig.AppConfig.freshness_s`): a message counts as known for 10 update
  intervals, the 1 s of `AppConfig` at the paper's t_u of 0.1 s, so a receiver tolerates the same nine lost
  messages in a row at every t_u; a fixed 1 s at t_u = 1 s lets every message go stale as the next is due,
  and the fleets with radios ran blind there (README, "Results": at t_u = 1 s).
- `relay_to_server` messages (`cosim.appconfig.RELAY_TO_SERVER`): the relay server keeps each relayed
  message once, as its sender's; keeping each relay's frame whole made the cellular downlink 0.65-1.2 s late.
- `reward` flow_merge, and training with `initial_q` 10 and `pooling` last (README, "Training").
"""

from __future__ import annotations

from dataclasses import dataclass

from cosim.appconfig import AppConfig
from cosim.safety import SafetyConfig


def intervals_s(count: float, t_u_s: float) -> float:
    """`count` update intervals of `t_u_s`, in seconds to the nanosecond (10 x 0.3 s is 3 s, not 3.0000000000000004)."""
    return round(count * t_u_s, 9)


@dataclass(frozen=True)
class Study:
    """The study's settings: the `informed` layer's choices, the decision timing, the freshness horizon, the
    relay server, the reward and how `experiments.train` starts and pools its tables."""

    yield_at: str = "stop_line"
    junction: str = "lanes"
    precedence: str = "radar"
    decision_s: float | None = 1.0
    credit: str = "shielded"
    freshness_updates: float = 10.0
    relay_to_server: str = "messages"
    reward: str = "flow_merge"
    initial_q: float = 10.0
    pooling: str = "last"

    @property
    def layer(self) -> SafetyConfig:
        """The `informed` layer with the study's choices."""
        return SafetyConfig(mode="informed", yield_at=self.yield_at, junction=self.junction,
                            precedence=self.precedence)

    def freshness_s(self, t_u_s: float) -> float:
        """The study's freshness horizon at update interval `t_u_s`: `freshness_updates` intervals."""
        return intervals_s(self.freshness_updates, t_u_s)

    @property
    def decision_label(self) -> str:
        """The study's decision timing as names say it (`AppConfig.decision_label`: `1s-shielded`)."""
        return AppConfig(decision_s=self.decision_s, credit=self.credit).decision_label


STUDY = Study()
