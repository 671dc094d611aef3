"""What a sweep's run record on disk must hold before it is used: its checksum (if it has one), the run's
own spec, seed and configuration, and the fields the table is built from, with their types.

A record that fails is never used: the sweep runs it again and says so. Every record written since checksums
exist carries one; only records of the schema from before them (ok, without `traffic` and `accidents_by_cause`:
the 940 committed ones made before checksums) are accepted without, held to the rest of the schema. That
allowance is due to go once the kept presets' records are regenerated (every committed record then has a
checksum): from then a record without one is refused.
"""

from __future__ import annotations

import math
from numbers import Real
from typing import Any

from experiments.records import CHECKSUM, checksum_problem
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
    """A finite int or float (not a bool, which JSON and Python would both let pass as one)."""
    return isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)


def _is_share(value: object) -> bool:
    return _is_number(value) and 0.0 <= value <= 1.0  # type: ignore[operator]


def _before_checksums(record: dict[str, Any]) -> bool:
    """Whether `record` has the schema of the records made before checksums: ok, with no road log causes and
    no traffic summary (both came after)."""
    return record.get("status") == "ok" and "traffic" not in record and "accidents_by_cause" not in record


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
    if CHECKSUM not in record and not _before_checksums(record):
        return "no checksum (only records made before checksums existed may lack one)"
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
    return _number_problem(record, metrics)


def _number_problem(record: dict[str, Any], metrics: dict[str, Any]) -> str | None:
    """Why a number the table is built from is not of its kind (a finite number, a share in [0, 1], a count)."""
    if not _is_number(metrics.get("cumulative_reward")):
        return f"metrics.cumulative_reward {metrics.get('cumulative_reward')!r} is not a finite number"
    shares = ("merge_gap_known_share", *(("safety_override_share",) if "safety_override_share" in metrics else ()))
    for name in shares:
        if not _is_share(metrics.get(name)):
            return f"metrics.{name} {metrics.get(name)!r} is not a share in [0, 1]"
    if not _is_count(metrics.get("learners")):
        return f"metrics.learners {metrics.get('learners')!r} is not a count"
    wall_s = record.get("wall_s")
    if not _is_number(wall_s) or wall_s < 0:
        return f"wall_s {wall_s!r} is not a time"
    causes = record.get("accidents_by_cause", {})
    if not isinstance(causes, dict) or not all(_is_count(n) for n in causes.values()):
        return "accidents_by_cause is not counts by cause"
    traffic = record.get("traffic", {})
    if not isinstance(traffic, dict) or not all(_is_number(v) and v >= 0 for v in traffic.values()):
        return "traffic is not finite numbers >= 0"
    return None
