"""What a sweep's run record on disk must hold before it is used: its checksum (if it has one), the run's
own spec, seed and configuration, and the fields the table is built from, with their types.

A record that fails is never used: the sweep runs it again and says so. Records written before checksums
existed (the committed ones) have none; they are held to the rest of the schema.
"""

from __future__ import annotations

import math
from numbers import Real
from typing import Any

from experiments.records import checksum_problem
from experiments.sweeps import RunSpec

#: The configuration fields (as paths into the record's `config`) that must be the spec's own: among them the
#: model its vehicles started from, which names every setting it was trained for (`experiments.models`).
CONFIG_FIELDS = (("seed",), ("traffic", "flow_rate_veh_h"), ("traffic", "departure_speed_m_s"),
                 ("kernel", "sim_time_s"), ("comm", "kind"), ("comm", "scenario"), ("app", "fedavg"),
                 ("app", "qlearning", "prior_path"))
COUNTS = ("loaded", "departed", "arrived", "accidents")


def _is_count(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def _is_number(value: object) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool)


def _at(tree: Any, path: tuple[str, ...]) -> Any:
    for name in path:
        tree = tree[name]
    return tree


def spec_of(record: object) -> RunSpec | None:
    """The run spec a record says it is of (None: it names none that could be)."""
    try:
        return RunSpec(**record["spec"])  # type: ignore[index]
    except (KeyError, TypeError, ValueError):  # (ValueError: outages that are not (start, end) numbers)
        return None


def record_problem(record: object, spec: RunSpec) -> str | None:
    """Why `record` cannot be used as the record of the run `spec` (None: it can)."""
    if not isinstance(record, dict):
        return f"not a JSON object but {type(record).__name__}"
    if (problem := checksum_problem(record)) is not None:
        return problem
    if record.get("status") not in ("ok", "failed"):
        return f"status {record.get('status')!r} is neither 'ok' nor 'failed'"
    if spec_of(record) != spec:
        return "its spec is not this run's"
    if record.get("seed") != spec.seed:
        return f"seed {record.get('seed')!r} is not this run's {spec.seed}"
    if record["status"] == "failed":
        return None if isinstance(record.get("error"), str) else "a failed run without its error"
    return _ok_problem(record, spec)


def _ok_problem(record: dict[str, Any], spec: RunSpec) -> str | None:
    expected = spec.run_config().to_dict()
    config = record.get("config")
    for path in CONFIG_FIELDS:
        try:
            if _at(config, path) != _at(expected, path):
                return f"config {'.'.join(path)} is not this run's"
        except (KeyError, TypeError):
            return f"config {'.'.join(path)} is missing"
    for name in COUNTS:
        if not _is_count(record.get(name)):
            return f"{name} {record.get(name)!r} is not a count"
    collisions = record.get("collisions")
    if not isinstance(collisions, list) or not all(isinstance(c, dict) and isinstance(c.get("lane"), str)
                                                   for c in collisions):
        return "collisions is not a list of accidents with their lanes"
    if record["accidents"] != len(collisions):
        return f"accidents {record['accidents']} is not the {len(collisions)} collisions listed"
    metrics = record.get("metrics")
    if not isinstance(metrics, dict):
        return "metrics is missing"
    for name in ("cumulative_reward", "merge_gap_known_share"):
        if not _is_number(metrics.get(name)):
            return f"metrics.{name} {metrics.get(name)!r} is not a number"
    if not _is_count(metrics.get("learners")):
        return f"metrics.learners {metrics.get('learners')!r} is not a count"
    wall_s = record.get("wall_s")
    if not _is_number(wall_s) or not math.isfinite(wall_s) or wall_s < 0:
        return f"wall_s {wall_s!r} is not a time"
    return None
