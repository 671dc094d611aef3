"""The paper's highway merge (Table II), generated with SUMO's own netconvert.

A highway of `highway_left_m` before the merge point and `highway_right_m` after it; an
on-ramp of `ramp_m` joining at the merge point at `merge_angle_deg` (the Flow project's
merge network shape). Edge lengths are pinned with netconvert's `length` attribute so
they equal Table II exactly, whatever the junction geometry cuts from the drawn shape.
Departures are Poisson (`period="exp(rate)"`, SUMO's random departures), seeded by the
run's `--seed`; the generated files do not depend on the seed.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import shutil
import subprocess
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import sumo

from radios.config import ConfigError, check_int, check_non_negative, check_positive, check_range

SUMO_VERSION = "1.28.0"
HIGHWAY_LEFT = "highway_left"
HIGHWAY_RIGHT = "highway_right"
RAMP = "ramp"
MERGE_JUNCTION = "merge"
NET_FILE = "merge.net.xml"
ROUTE_FILE = "merge.rou.xml"
HIGHWAY_FLOW = "highway"
RAMP_FLOW = "ramp"
VEHICLE_TYPE = "car"
#: Flows are open-ended; a run ends at its own sim_time.
FLOW_END_S = 86_400
#: The sections of the road, by the edge a lane belongs to; `junction` is the merge junction's internal lanes.
ROAD_SECTIONS = {RAMP: "ramp", HIGHWAY_LEFT: "highway_before", MERGE_JUNCTION: "junction",
                 HIGHWAY_RIGHT: "highway_after"}
#: Upper bounds of the physical parameters (docs/reproducibility.md lists them): beyond them netconvert or a SUMO step
#: fails or all but hangs (a flow of 1e9 veh/h inserts 27,000 vehicles a step).
MAX_FLOW_VEH_H_PER_LANE = 10_000.0  # over four times a lane's capacity
MAX_LENGTH_M = 100_000.0  # each road section, and a vehicle or a gap
MAX_LANES = 8
MAX_SPEED_M_S = 100.0
MAX_ACCEL_M_S2 = 20.0  # about 2 g


def road_section(lane_id: str) -> str | None:
    """The section of the road a SUMO lane id lies on (None: not a lane of this network).

    Lane ids are `<edge>_<index>`; the internal lanes of a junction are `:<junction>_<link>_<index>`.
    """
    edge = lane_id[1:].split("_", 1)[0] if lane_id.startswith(":") else lane_id.rsplit("_", 1)[0]
    return ROAD_SECTIONS.get(edge)


@dataclass(frozen=True)
class MergeConfig:
    """Road and traffic of the merge scenario; defaults are the paper's Table II."""

    highway_left_m: float = 600.0
    highway_right_m: float = 200.0
    ramp_m: float = 300.0
    merge_angle_deg: float = 45.0
    highway_lanes: int = 1
    ramp_lanes: int = 1
    speed_limit_m_s: float = 30.0
    highway_flow_veh_h: float = 2250.0
    highway_departure_speed_m_s: float = 15.0
    flow_rate_veh_h: float = 1400.0
    departure_speed_m_s: float = 7.5
    max_accel_m_s2: float = 1.5
    max_decel_m_s2: float = 1.5
    max_speed_m_s: float = 20.0
    vehicle_length_m: float = 5.0
    min_gap_m: float = 2.5

    def __post_init__(self) -> None:
        for name in ("highway_left_m", "highway_right_m", "ramp_m", "speed_limit_m_s", "max_accel_m_s2",
                     "max_decel_m_s2", "max_speed_m_s", "vehicle_length_m"):
            check_positive(name, getattr(self, name))
        for name, high in (("highway_left_m", MAX_LENGTH_M), ("highway_right_m", MAX_LENGTH_M),
                           ("ramp_m", MAX_LENGTH_M), ("vehicle_length_m", MAX_LENGTH_M),
                           ("min_gap_m", MAX_LENGTH_M), ("speed_limit_m_s", MAX_SPEED_M_S),
                           ("max_speed_m_s", MAX_SPEED_M_S), ("max_accel_m_s2", MAX_ACCEL_M_S2),
                           ("max_decel_m_s2", MAX_ACCEL_M_S2)):
            check_range(name, getattr(self, name), 0.0, high)
        check_range("merge_angle_deg", self.merge_angle_deg, 5.0, 85.0)
        for name in ("highway_lanes", "ramp_lanes"):
            check_int(name, getattr(self, name), 1)
            if getattr(self, name) > MAX_LANES:
                raise ConfigError(name, getattr(self, name), f"an integer in [1, {MAX_LANES}]")
        for name, lanes in (("highway_flow_veh_h", self.highway_lanes), ("flow_rate_veh_h", self.ramp_lanes)):
            check_range(name, getattr(self, name), 0.0, MAX_FLOW_VEH_H_PER_LANE * lanes)
        for name in ("highway_departure_speed_m_s", "departure_speed_m_s"):
            value = getattr(self, name)
            check_non_negative(name, value)
            if value > self.max_speed_m_s:
                raise ConfigError(name, value, f"a speed in [0, {self.max_speed_m_s:g}] m/s (the vehicles' max speed)")

    def cache_key(self) -> str:
        """A short digest of everything the generated files depend on."""
        text = json.dumps({"sumo": SUMO_VERSION, "generator": 1, **asdict(self)}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class MergeFiles:
    """The generated SUMO inputs of one MergeConfig."""

    net_file: Path
    route_file: Path


def default_cache_dir() -> Path:
    """Where generated scenario files go: $COSIM_CACHE, else ~/.cache/cosim-v2x."""
    return Path(os.environ.get("COSIM_CACHE", Path.home() / ".cache" / "cosim-v2x"))


def _nodes_xml(cfg: MergeConfig) -> str:
    angle = math.radians(cfg.merge_angle_deg)
    ramp_x = cfg.highway_left_m - cfg.ramp_m * math.cos(angle)
    ramp_y = -cfg.ramp_m * math.sin(angle)
    return (
        "<nodes>\n"
        '  <node id="highway_start" x="0" y="0" type="priority"/>\n'
        f'  <node id="{MERGE_JUNCTION}" x="{cfg.highway_left_m:.3f}" y="0" type="priority"/>\n'
        f'  <node id="highway_end" x="{cfg.highway_left_m + cfg.highway_right_m:.3f}" y="0" type="priority"/>\n'
        f'  <node id="ramp_start" x="{ramp_x:.3f}" y="{ramp_y:.3f}" type="priority"/>\n'
        "</nodes>\n"
    )


def _edges_xml(cfg: MergeConfig) -> str:
    def edge(eid: str, src: str, dst: str, length: float, lanes: int, priority: int) -> str:
        return (f'  <edge id="{eid}" from="{src}" to="{dst}" length="{length:.3f}" numLanes="{lanes}" '
                f'speed="{cfg.speed_limit_m_s:g}" priority="{priority}"/>\n')

    return (
        "<edges>\n"
        + edge(HIGHWAY_LEFT, "highway_start", MERGE_JUNCTION, cfg.highway_left_m, cfg.highway_lanes, 2)
        + edge(HIGHWAY_RIGHT, MERGE_JUNCTION, "highway_end", cfg.highway_right_m, cfg.highway_lanes, 2)
        + edge(RAMP, "ramp_start", MERGE_JUNCTION, cfg.ramp_m, cfg.ramp_lanes, 1)
        + "</edges>\n"
    )


def _flow_xml(fid: str, route: str, rate_veh_h: float, speed_m_s: float) -> str:
    if rate_veh_h == 0:
        return ""
    return (f'  <flow id="{fid}" type="{VEHICLE_TYPE}" route="{route}" begin="0" end="{FLOW_END_S}" '
            f'period="exp({rate_veh_h / 3600.0:.9g})" departLane="free" departSpeed="{speed_m_s:g}"/>\n')


def _routes_xml(cfg: MergeConfig) -> str:
    return (
        "<routes>\n"
        f'  <vType id="{VEHICLE_TYPE}" accel="{cfg.max_accel_m_s2:g}" decel="{cfg.max_decel_m_s2:g}" '
        f'maxSpeed="{cfg.max_speed_m_s:g}" length="{cfg.vehicle_length_m:g}" minGap="{cfg.min_gap_m:g}" '
        'carFollowModel="Krauss"/>\n'
        f'  <route id="{HIGHWAY_FLOW}" edges="{HIGHWAY_LEFT} {HIGHWAY_RIGHT}"/>\n'
        f'  <route id="{RAMP_FLOW}" edges="{RAMP} {HIGHWAY_RIGHT}"/>\n'
        + _flow_xml(HIGHWAY_FLOW, HIGHWAY_FLOW, cfg.highway_flow_veh_h, cfg.highway_departure_speed_m_s)
        + _flow_xml(RAMP_FLOW, RAMP_FLOW, cfg.flow_rate_veh_h, cfg.departure_speed_m_s)
        + "</routes>\n"
    )


def netconvert_path() -> str:
    """The netconvert binary shipped by the eclipse-sumo wheel."""
    return os.path.join(sumo.SUMO_HOME, "bin", "netconvert")


#: The file in each cache folder naming what built it (`build_digest`) and the SHA-256 of every file SUMO reads.
MANIFEST = "manifest.json"


def netconvert_command() -> list[str]:
    return [netconvert_path(), "--node-files", "merge.nod.xml", "--edge-files", "merge.edg.xml",
            "--output-file", NET_FILE, "--no-turnarounds", "true", "--no-warnings", "true"]


def build_digest(cfg: MergeConfig) -> str:
    """The SHA-256 of what builds the files of `cfg`: SUMO's version, the plain XML this module writes and the
    netconvert command (so a change of the generator's code rebuilds the cache, whatever its folder's key)."""
    text = json.dumps([SUMO_VERSION, _nodes_xml(cfg), _edges_xml(cfg), _routes_xml(cfg), netconvert_command()[1:]])
    return hashlib.sha256(text.encode()).hexdigest()


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def cached_whole(folder: Path, key: str) -> bool:
    """Whether `folder` holds the whole output of the build of digest `key` (`build_digest`): its manifest names
    that build and each file SUMO reads still has the digest it was built with (not truncated, not edited)."""
    try:
        manifest = json.loads((folder / MANIFEST).read_bytes().decode())
        digests = manifest["files"]
        return (manifest["key"] == key and set(digests) == {NET_FILE, ROUTE_FILE}
                and all(_sha256(folder / name) == digest for name, digest in digests.items()))
    except (OSError, ValueError, KeyError, TypeError):
        return False


def build_merge(cfg: MergeConfig, cache_dir: Path | None = None) -> MergeFiles:
    """Generate (or reuse from the cache) the network and routes of `cfg`.

    Files go to `<cache>/merge-<key>/` with a manifest of their digests; the folder is built in a temporary
    sibling and renamed into place, so parallel runs never see a half-written network. A cached folder whose
    manifest or files do not match (tampered, truncated, from an interrupted older version) is moved aside and
    built again, never used.
    """
    root = cache_dir or default_cache_dir()
    key = build_digest(cfg)
    target = root / f"merge-{cfg.cache_key()}"
    files = MergeFiles(target / NET_FILE, target / ROUTE_FILE)
    if cached_whole(target, key):
        return files
    root.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=".merge-", dir=root))
    try:
        _generate(cfg, work)
        (work / MANIFEST).write_text(json.dumps({"key": key, "files": {name: _sha256(work / name)
                                                                       for name in (NET_FILE, ROUTE_FILE)}}))
        _put_in_place(work, target, key)
    finally:
        if work.exists():
            shutil.rmtree(work, ignore_errors=True)
    return files


def _generate(cfg: MergeConfig, work: Path) -> None:
    """Write the plain XML inputs and run netconvert in `work`."""
    (work / "merge.nod.xml").write_text(_nodes_xml(cfg))
    (work / "merge.edg.xml").write_text(_edges_xml(cfg))
    (work / ROUTE_FILE).write_text(_routes_xml(cfg))
    (work / "config.json").write_text(json.dumps(asdict(cfg), indent=1, sort_keys=True))
    done = subprocess.run(netconvert_command(), cwd=work, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"netconvert failed building the merge network: {done.stderr.strip()}")


def _put_in_place(work: Path, target: Path, key: str) -> None:
    """Rename the built folder `work` to `target`, moving a broken one there aside first; another process that
    put a whole one there first wins (its files are identical)."""
    if target.exists() and not cached_whole(target, key):
        aside = Path(tempfile.mkdtemp(prefix=f".{target.name}-broken-", dir=target.parent))
        with contextlib.suppress(OSError):  # (another process moved it first)
            target.rename(aside / target.name)
        shutil.rmtree(aside, ignore_errors=True)
    try:
        work.rename(target)
    except OSError:  # another process won the race
        if not cached_whole(target, key):
            raise
