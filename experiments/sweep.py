"""`python -m experiments.sweep flow_rate|departure_speed|sim_time|reward|all`: the paper's Figs. 5-7.

Every (mode, federation, x, seed) is an independent task on Dask distributed: a LocalCluster of one
single-threaded process worker per core by default (libsumo runs one simulation per process), or an existing
cluster with `--scheduler tls://host:8786`. Each finished run is written atomically to
`<out>/runs/<sweep>/<key>.json` as it arrives, so an interrupted sweep keeps every finished run; running the
same command again skips what is on disk. A run that raises, or whose worker is killed twice, is recorded as
failed with its error and does not stop the sweep (`--retry-failed` re-runs those; the summary line counts
them); a full disk stops it. One sweep at a time writes into a folder (`experiments.folder_lock`). A record
that is not valid (unreadable, not the run's, not matching its checksum) is never used: the run is done
again and the record reported. Then the tidy table `<out>/<sweep>.csv` (one row per run: the runs asked for,
and any other run of the sweep already in the folder, such as a `--fedavg qtable` variant) and the figure.
With `--bs-outage` / `--server-outage` every radio run of the sweep has those outages (its key and the
table's `outages` column name them; its seed is the fault-free run's), and the figure, drawn from those runs
only, gets the outages' name.
"""

from __future__ import annotations

import errno
import json
import os
import sys
import traceback
from collections import Counter
from collections.abc import Sequence
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from cosim.reward import REWARD_FORMS
from cosim.road_log import CAUSES
from cosim.safety import SAFETY_MODES
from cosim.simulation import run_to
from experiments.atomic import atomic_file
from experiments.cli import ArgumentParser, UsageError, check_intervals, check_output, interval, number, run_cli
from experiments.cluster import connect
from experiments.configs import (
    add_decision_options,
    add_layer_options,
    add_relay_option,
    decision_from_args,
    layer_from_args,
    update_interval,
)
from experiments.folder_lock import folder_lock
from experiments.models import DEFAULT_T_U_S
from experiments.plot import figure_path, plot_safety, plot_sweep, safety_path
from experiments.record_check import record_problem, spec_of
from experiments.records import provenance, write_record
from experiments.study import STUDY
from experiments.sweeps import QUICK_SEEDS, QUICK_SIM_TIME_S, SWEEPS, RunSpec, plan
from scenarios.merge import ROAD_SECTIONS, road_section

#: Accidents per section of the road (`scenarios.merge.road_section` of the lane they happened on).
SECTION_COLUMNS = tuple(f"accidents_{section}" for section in ROAD_SECTIONS.values())
#: Accidents per cause (`cosim.road_log`): car following, merge conflict known / unknown to the vehicles.
CAUSE_COLUMNS = tuple(f"accidents_{cause}" for cause in CAUSES)
#: Throughput, so that a road that jams does not look safer (from the record's `traffic`).
TRAFFIC_COLUMNS = ("accidents_per_1000_departed", "insertion_backlog", "mean_speed_m_s")
COLUMNS = ("sweep", "mode", "fedavg", "safety", "reward", "prior", "t_u_s", "freshness_s", "decision",
           "relay_to_server", "outages", "x", "seed_index",
           "seed", "flow_rate_veh_h", "departure_speed_m_s", "sim_time_s", "status", "accidents", *SECTION_COLUMNS,
           *CAUSE_COLUMNS, "cumulative_reward", "departed", "arrived", *TRAFFIC_COLUMNS, "learners",
           "merge_gap_known_share", "safety_override_share", "wall_s", "error")


def simulate(specs: list[RunSpec]) -> list[dict[str, Any]]:
    """The records of one group of specs (on a worker; see `groups`): one run to the latest time, read at
    each. A run that raises comes back as failed records, not an exception."""
    try:
        results = run_to(specs[-1].run_config(), [spec.sim_time_s for spec in specs])
    except Exception as exc:
        error = "".join(traceback.format_exception_only(exc)).strip()
        return [{"status": "failed", "spec": asdict(spec), "seed": spec.seed, "error": error} for spec in specs]
    return [{"status": "ok", "spec": asdict(spec), "seed": spec.seed, **result.to_record()}
            for spec, result in zip(specs, results, strict=True)]


def groups(specs: list[RunSpec]) -> list[list[RunSpec]]:
    """The specs as the runs that make them, each group by increasing time: the `one_run` specs that differ
    in their time only are one run read at each time; every other spec is a run of its own."""
    runs: dict[RunSpec, list[RunSpec]] = {}
    for spec in specs:
        runs.setdefault(replace(spec, x=0.0, sim_time_s=0.0) if spec.one_run else spec, []).append(spec)
    return [sorted(group, key=lambda spec: spec.sim_time_s) for group in runs.values()]


#: Why a record cannot be written that every later one shares: the sweep stops (one line) instead of running on.
DISK_FULL = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)
#: Upper bounds of --seeds and --workers: beyond them the plan or the cluster alone would exhaust the machine.
MAX_SEEDS = 1000
MAX_WORKERS = 1024
#: Rough wall time of a run per simulated second, relative to `none` (measured on the flow_rate sweep).
MODE_COST = {"none": 1.0, "oracle": 1.5, "v2n": 3.5, "v2x": 7.0}


def expected_cost(spec: RunSpec) -> float:
    """A run's relative wall time, for the order of submission only (results never depend on it)."""
    return spec.sim_time_s * MODE_COST.get(spec.mode, 7.0) * (2.0 if spec.fedavg == "qtable" else 1.0)


def record_path(out: Path, spec: RunSpec) -> Path:
    return out / "runs" / spec.sweep / f"{spec.key}.json"


class InvalidRecord(Exception):
    """A record file that cannot be used: names the file and why."""


def load_record(out: Path, spec: RunSpec) -> dict[str, Any] | None:
    """The record of `spec`, or None if it has none yet; InvalidRecord if the file is not a valid record of it."""
    path = record_path(out, spec)
    if not path.exists():
        return None
    record = read_record(path)
    problem = "unreadable or not JSON" if record is None else record_problem(record, spec)
    if problem is not None:
        raise InvalidRecord(f"{path}: {problem}")
    return record


def read_record(path: Path) -> Any:
    """A record file's JSON, or None if the file is missing, unreadable or not UTF-8 JSON."""
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_bytes().decode())
    except (OSError, ValueError):  # UnicodeDecodeError and JSONDecodeError are ValueErrors
        return None


def row(spec: RunSpec, record: dict[str, Any]) -> dict[str, Any]:
    """One tidy CSV row of a run record."""
    metrics = record.get("metrics", {})
    values = {**asdict(spec), "outages": spec.outages, "decision": spec.decision, "seed": spec.seed,
              "status": record["status"], "error": record.get("error", ""),
              "accidents": record.get("accidents"), "cumulative_reward": metrics.get("cumulative_reward"),
              "departed": record.get("departed"), "arrived": record.get("arrived"),
              "learners": metrics.get("learners"), "merge_gap_known_share": metrics.get("merge_gap_known_share"),
              "safety_override_share": metrics.get("safety_override_share"), "wall_s": record.get("wall_s")}
    by_cause = record.get("accidents_by_cause", {})  # (none in records made before the road log)
    values |= {column: by_cause.get(cause) for column, cause in zip(CAUSE_COLUMNS, CAUSES, strict=True)}
    values |= {column: record.get("traffic", {}).get(column) for column in TRAFFIC_COLUMNS}
    sections = Counter(road_section(c["lane"]) for c in record["collisions"]) if "collisions" in record else None
    values |= {column: None if sections is None else sections[s]
               for column, s in zip(SECTION_COLUMNS, ROAD_SECTIONS.values(), strict=True)}
    return {c: values[c] for c in COLUMNS}


def run_sweep(specs: list[RunSpec], out: Path, client: Any, *, retry_failed: bool = False,
              progress: bool = True) -> tuple[int, list[tuple[RunSpec, str]]]:
    """Run every spec not already on disk; return (runs done now, failed runs with their errors)."""
    from distributed import as_completed

    todo = []
    for spec in specs:
        try:
            record = load_record(out, spec)
        except InvalidRecord as exc:
            print(f"invalid record {exc}: run again", file=sys.stderr)
            record = None
        if record is None or (retry_failed and record["status"] == "failed"):
            todo.append(spec)
    runs = sorted(groups(todo), key=lambda group: expected_cost(group[-1]), reverse=True)  # longest first
    prov = provenance()
    done, failed = 0, []
    bar = tqdm(total=len(specs), initial=len(specs) - len(todo), unit="run", disable=not progress,
               desc=specs[0].sweep if specs else "sweep", file=sys.stderr)
    futures = {client.submit(simulate, group, pure=False, key=f"{group[-1].sweep}-{group[-1].key}"): group
               for group in runs}
    try:
        for future in as_completed(futures):
            group = futures[future]
            try:
                records = future.result()
            except Exception as exc:
                records = [{"status": "failed", "spec": asdict(spec), "seed": spec.seed, "error": repr(exc)}
                           for spec in group]
            for spec, record in zip(group, records, strict=True):
                try:
                    write_record(record_path(out, spec), {**record, **prov})
                except OSError as exc:  # reported with the failures; the other runs go on, unless the disk is full
                    if exc.errno in DISK_FULL:
                        raise OSError(exc.errno, f"cannot write {record_path(out, spec)}: {exc.strerror}: the "
                                      f"{done} records written before are kept") from None
                    record = {"status": "failed", "error": f"cannot write {record_path(out, spec)}: {exc}"}
                done += 1
                if record["status"] == "failed":
                    failed.append((spec, record["error"]))
                bar.update()
            bar.set_postfix(finished=done, failed=len(failed))
    finally:
        bar.close()
        client.cancel(list(futures))
    return done, failed


def aggregate(specs: list[RunSpec], out: Path) -> pd.DataFrame:
    """The tidy table, one row per run, written to `<out>/<sweep>.csv`: every run of the sweep in the
    folder, the runs of `specs` and any other (e.g. a federation variant run by an earlier command), so
    that re-running the default command never drops them from the table and the figure. `attrs` holds
    how many of `specs` are there and ok (`planned_ok`) or failed (`planned_failed`), how many other runs
    the table has, and the records left out as invalid (`invalid`: "<path>: <why>")."""
    planned = {spec.key: spec for spec in specs}
    rows, planned_found, planned_ok, invalid = [], 0, 0, []
    paths = sorted((out / "runs" / specs[0].sweep).glob("*.json")) if specs else []
    for path in paths:
        spec = planned.get(path.stem) or spec_of(read_record(path))
        if spec is None or spec.key != path.stem or spec.sweep != path.parent.name:
            continue  # not a run record of this sweep (e.g. notes)
        try:
            record = load_record(out, spec)
        except InvalidRecord as exc:
            invalid.append(str(exc))
            continue
        if record is None:
            continue  # removed since the folder was listed
        rows.append(row(spec, record))
        if spec.key in planned:
            planned_found += 1
            planned_ok += record["status"] == "ok"
    # One row order whatever the command (so the CSV does not change when the same runs are re-aggregated).
    table = pd.DataFrame(rows, columns=list(COLUMNS))
    order = ["x", "mode", "fedavg", "safety", "reward", "prior", "t_u_s", "freshness_s", "decision", "relay_to_server",
             "outages", "seed_index"]
    table = table.sort_values(order, kind="stable", ignore_index=True)
    if specs:
        with atomic_file(out / f"{specs[0].sweep}.csv") as csv:
            table.to_csv(csv, index=False)
    table.attrs.update(planned_ok=planned_ok, planned_failed=planned_found - planned_ok,
                       others=len(rows) - planned_found, invalid=invalid)
    return table


def failed_note(table: pd.DataFrame, retried: bool) -> str:
    """What the summary line says of the runs recorded as failed, and how to run them again."""
    failed = table.attrs["planned_failed"]
    if not failed:
        return ""
    return f", {failed} failed" + (" again under --retry-failed" if retried else
                                   " (run them again with --retry-failed)")


def figure_variant(spec: RunSpec, prior: str) -> dict[str, str | float]:
    """The variant a sweep's figures draw and are named by: its runs' columns, with the prior as asked (a
    layer's own `trained-<layer>` is `trained` in the specs)."""
    return {"safety": spec.safety, "reward": spec.reward, "prior": prior, "outages": spec.outages,
            "t_u_s": spec.t_u_s, "freshness_s": spec.freshness_s, "decision": spec.decision,
            "relay_to_server": spec.relay_to_server}


def parser() -> ArgumentParser:
    p = ArgumentParser(prog="python -m experiments.sweep", description=__doc__)
    p.add_argument("sweep", help=f"{', '.join(SWEEPS)} or all")
    p.add_argument("--seeds", type=number(1, MAX_SEEDS, integer=True), default=None,
                   help=f"seeds per point (default 10, at most {MAX_SEEDS})")
    p.add_argument("--modes", default="none,v2n,v2x,oracle", help="comma-separated modes")
    p.add_argument("--fedavg", default="scalars",
                   help="federation(s) of the modes with FL, comma-separated: scalars (Algorithm 2), qtable "
                   "(QAvg), none (each learner alone, with the mode's radios, knowledge and safety layer)")
    p.add_argument("--safety", default="informed",
                   help=f"safety layer of the runs: {', '.join(SAFETY_MODES)} (default informed)")
    add_layer_options(p)
    add_decision_options(p)
    p.add_argument("--reward", default=STUDY.reward, help=f"reward form: {', '.join(REWARD_FORMS)} (default "
                   f"{STUDY.reward}, Flow's merge reward, which the committed models are trained with; capped is the "
                   "paper's Eq. (1), behind which the fleet learns to stand still)")
    p.add_argument("--prior", default="trained", help="what every vehicle starts from: trained (the default: "
                   "results/models/<mode>_<fedavg>_<safety>_<reward>[_tu<t_u>][_fresh<S>s][_<decision>][_relay-<setting>]"
                   ".npz of experiments.train, e.g. "
                   "v2x_scalars_informed-stopline-lanes-radar_flow_merge_1s-shielded_relay-messages.npz for the "
                   "defaults), "
                   "trained-<safety> (that model trained behind another safety layer, as safety.png compares layers) "
                   "or none (an empty table)")
    p.add_argument("--t-u", type=update_interval, default=DEFAULT_T_U_S,
                   help=f"update interval t_u, s (a multiple of the 0.1 s SUMO step; default {DEFAULT_T_U_S:g})")
    p.add_argument("--bs-outage", type=interval, action="append", default=[], metavar="START:END",
                   help="every LTE base station down from START to END s in every radio run (repeatable)")
    p.add_argument("--server-outage", type=interval, action="append", default=[], metavar="START:END",
                   help="the relay server down from START to END s in every radio run (repeatable)")
    add_relay_option(p)
    p.add_argument("--values", default=None, help="comma-separated x values instead of the paper's")
    p.add_argument("--long", action="store_true", help="sim_time: add the 45 min point")
    p.add_argument("--workers", type=number(1, MAX_WORKERS, integer=True), default=os.cpu_count() or 1,
                   help=f"local process workers (default: one per core, at most {MAX_WORKERS})")
    p.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--out", type=Path, default=Path("results"), help="results folder (default results)")
    p.add_argument("--quick", action="store_true", help=f"{QUICK_SEEDS} seeds, {QUICK_SIM_TIME_S:g} s runs")
    p.add_argument("--retry-failed", action="store_true", help="run again the runs recorded as failed")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _floats(option: str, text: str | None) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"argument {option}: {text!r} is not a comma-separated list of numbers") from None
    return values


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    names = list(SWEEPS) if args.sweep == "all" else [args.sweep]
    if any(n not in SWEEPS for n in names):
        raise UsageError(f"sweep {args.sweep!r} is unknown: expected one of {', '.join(SWEEPS)}, all")
    modes = tuple(m.strip() for m in args.modes.split(","))
    fedavgs = tuple(f.strip() for f in args.fedavg.split(","))
    values = _floats("--values", args.values)
    seeds = int(args.seeds) if args.seeds is not None else (QUICK_SEEDS if args.quick else 10)
    layer = layer_from_args(args, mode=args.safety).label
    plans = {}
    for name in names:  # every value is validated before anything runs or is written
        sweep = SWEEPS[name]
        quick_values = (QUICK_SIM_TIME_S, 2 * QUICK_SIM_TIME_S) if args.quick and name == "sim_time" else None
        specs = plan(sweep, seeds=seeds, modes=modes, fedavgs=fedavgs, values=values or quick_values,
                     sim_time_s=QUICK_SIM_TIME_S if args.quick else None, long=args.long,
                     safety=layer, reward=args.reward, prior=args.prior, t_u_s=args.t_u,
                     **decision_from_args(args, args.t_u), relay_to_server=args.relay_to_server,
                     bs_outages_s=tuple(args.bs_outage), server_outages_s=tuple(args.server_outage))
        shortest = min(spec.sim_time_s for spec in specs)
        check_intervals("--bs-outage", args.bs_outage, shortest)
        check_intervals("--server-outage", args.server_outage, shortest)
        if args.quick:
            specs = [RunSpec(**{**asdict(s), "sweep": f"{name}-quick"}) for s in specs]
        plans[name] = specs
    for name, specs in plans.items():  # before the cluster starts or anything runs
        for path in (record_path(args.out, specs[0]), args.out / f"{specs[0].sweep}.csv",
                     figure_path(SWEEPS[name], specs[0].sweep, args.out, figure_variant(specs[0], args.prior)),
                     *([safety_path(args.out, figure_variant(specs[0], args.prior))] if name == "reward" else [])):
            check_output("--out", path)
    with folder_lock(args.out, "--out"):  # before the cluster: a second sweep into the folder stops at once
        return run_plans(args, plans)


def run_plans(args: Any, plans: dict[str, list[RunSpec]]) -> int:
    """Run and aggregate each sweep's specs, print its summary line and the runs that failed."""
    client = connect(args.scheduler, int(args.workers))
    failures, invalid = [], []
    try:
        for name, specs in plans.items():
            _, failed = run_sweep(specs, args.out, client, retry_failed=args.retry_failed,
                                  progress=not args.no_progress)
            failures += failed
            table = aggregate(specs, args.out)
            invalid += table.attrs["invalid"]
            variant = figure_variant(specs[0], args.prior)
            # The sweep's own figure draws its runs: a layer's own `trained-<layer>` is `trained` in them.
            figure = plot_sweep(SWEEPS[name], table, args.out, {**variant, "prior": specs[0].prior})
            if name == "reward" and not args.quick and (safety := plot_safety(table, args.out, variant)):
                figure = f"{figure}, {safety}"
            ok = table.attrs["planned_ok"]
            others = f" (and {table.attrs['others']} other runs of the sweep)" if table.attrs["others"] else ""
            print(f"{specs[0].sweep}: {ok}/{len(specs)} runs ok{failed_note(table, args.retry_failed)}{others} -> "
                  f"{args.out / (specs[0].sweep + '.csv')}, {figure}")
    finally:
        client.close()
    for spec, error in failures:
        print(f"failed: {spec.sweep}/{spec.key}: {error.splitlines()[-1] if error else ''}", file=sys.stderr)
    for problem in invalid:
        print(f"invalid record {problem}: left out", file=sys.stderr)
    return 1 if failures or invalid else 0


if __name__ == "__main__":
    sys.exit(run_cli("experiments.sweep", main))
