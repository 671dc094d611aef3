"""Scenarios by versioned id (Gymnasium's registry idea, minus its machinery)."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from radios.config import ConfigError
from scenarios.merge import MergeConfig

#: Versioned id -> the frozen config of that scenario.
SCENARIOS: dict[str, MergeConfig] = {
    "merge-table2-v1": MergeConfig(),
}
DEFAULT_SCENARIO = "merge-table2-v1"


def make(scenario_id: str = DEFAULT_SCENARIO, **overrides: Any) -> MergeConfig:
    """The config of `scenario_id` with `overrides` applied (validated)."""
    if scenario_id not in SCENARIOS:
        raise ConfigError("scenario", scenario_id, "one of " + ", ".join(SCENARIOS))
    base = SCENARIOS[scenario_id]
    unknown = set(overrides) - set(base.__dataclass_fields__)
    if unknown:
        raise ConfigError("scenario override", sorted(unknown)[0], "a field of " + type(base).__name__)
    return replace(base, **overrides)
