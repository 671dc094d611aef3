"""The full configuration of one run, serialisable to JSON and stored with its results."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from cosim.appconfig import AppConfig, CommConfig
from cosim.kernel import KernelConfig
from radios.config import ConfigError, check_choice, check_int, check_time_s
from radios.units import s_to_ns
from scenarios.merge import MergeConfig
from scenarios.registry import DEFAULT_SCENARIO, SCENARIOS


@dataclass(frozen=True)
class RunConfig:
    """Scenario, traffic, kernel, vehicles, communication and seed of one run.

    With `app` None every vehicle is driven by SUMO (Krauss, safety checks on) and nothing is sent.
    """

    scenario: str = DEFAULT_SCENARIO
    traffic: MergeConfig = field(default_factory=MergeConfig)
    kernel: KernelConfig = field(default_factory=KernelConfig)
    seed: int = 0
    app: AppConfig | None = None
    comm: CommConfig = field(default_factory=lambda: CommConfig(kind="none"))

    def __post_init__(self) -> None:
        check_int("seed", self.seed, 0)
        check_choice("scenario", self.scenario, SCENARIOS)
        # Every time of the run must fit the kernel's integer nanoseconds (checked here, where the kernel's and
        # the application's settings meet, before anything converts them).
        check_time_s("sim_time_s", self.kernel.sim_time_s)
        check_time_s("step_s", self.kernel.step_s)
        if self.app is not None:
            check_time_s("t_u_s", self.app.t_u_s)
            check_time_s("freshness_s", self.app.freshness_s)
        if self.app is not None and s_to_ns(self.app.t_u_s) % self.kernel.step_ns:
            raise ConfigError("t_u_s", self.app.t_u_s, f"a multiple of the SUMO step ({self.kernel.step_s:g} s)")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)
