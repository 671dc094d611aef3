"""The only module that talks to SUMO: start, step, read subscriptions, apply speeds, close.

Every libsumo error is re-raised as `SumoError` saying what was being done and for which
vehicle, with SUMO's own text. libsumo holds one simulation per process.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import libsumo

from cosim.kinematics import VEHICLE_VARS, Kinematics, read_kinematics
from radios.units import NS_PER_S, s_to_ns

_SIM_VARS = (libsumo.VAR_DEPARTED_VEHICLES_IDS, libsumo.VAR_ARRIVED_VEHICLES_IDS,
             libsumo.VAR_LOADED_VEHICLES_IDS)
#: Speed modes (SUMO TraCI docs, "speed mode" of the vehicle value change command). Unchecked: every
#: check off (bits 0-4 clear) and right of way inside junctions disregarded (bit 5), so unsafe actions
#: really collide. Safe speed: bit 0 only, every commanded speed capped at the car-following safe speed
#: (Flow's "obey_safe_speed").
UNCHECKED_SPEED_MODE = 0b100000
SAFE_SPEED_MODE = 0b000001


class _StderrCapture:
    """Capture what SUMO's C++ core writes to file descriptor 2 (its error text) into `text`."""

    def __enter__(self) -> _StderrCapture:
        sys.stderr.flush()
        self._file = tempfile.TemporaryFile(mode="w+b")
        self._saved_fd = os.dup(2)
        os.dup2(self._file.fileno(), 2)
        self.text = ""
        return self

    def __exit__(self, *exc: object) -> None:
        os.dup2(self._saved_fd, 2)
        os.close(self._saved_fd)
        self._file.seek(0)
        self.text = " ".join(self._file.read().decode(errors="replace").split())
        self._file.close()


class SumoError(RuntimeError):
    """SUMO refused something; the message says what was being done and SUMO's reason."""


@dataclass(frozen=True)
class CollisionEvent:
    """One collision as SUMO reports it (counted once even if reported again)."""

    time_ns: int
    collider: str
    victim: str
    kind: str
    lane: str
    lane_pos_m: float
    x_m: float
    y_m: float
    collider_speed_m_s: float
    victim_speed_m_s: float


@dataclass(frozen=True)
class StepResult:
    """What one SUMO step produced; `arrived` are the vehicles that reached their destination."""

    loaded: tuple[str, ...]
    departed: tuple[str, ...]
    arrived: tuple[str, ...]
    collisions: tuple[CollisionEvent, ...]
    kinematics: Kinematics




class SumoBridge:
    """A libsumo simulation of one net + routes, stepped by the kernel."""

    _active: SumoBridge | None = None

    def __init__(self, net_file: Path, route_file: Path, *, step_ns: int, seed: int, min_gap_m: float,
                 leader_lookahead_m: float, extra_args: Sequence[str] = ()) -> None:
        self.net_file = Path(net_file)
        self.route_file = Path(route_file)
        self.step_ns = step_ns
        self.seed = seed
        self.min_gap_m = min_gap_m
        self.leader_lookahead_m = leader_lookahead_m
        self.extra_args = tuple(extra_args)
        self._seen_collisions: set[frozenset[str]] = set()
        self._collided: set[str] = set()

    def command(self) -> list[str]:
        """The SUMO command line this bridge starts.

        Teleporting is off (`--time-to-teleport -1`): by default SUMO lifts a vehicle that has waited 300 s
        off the road and sets it down further on, and while it is off the road its subscription reads
        INVALID_DOUBLE_VALUE (-2^30) for speed and position, which the learners and the road log would take
        as kinematics. A run shorter than 300 s cannot reach the timer, so only longer runs change.
        """
        return [
            "sumo", "--net-file", str(self.net_file), "--route-files", str(self.route_file),
            "--step-length", f"{self.step_ns / NS_PER_S:.9g}", "--seed", str(self.seed),
            "--collision.action", "remove", "--collision.check-junctions", "true",
            "--collision.mingap-factor", "0", "--time-to-teleport", "-1", "--no-step-log", "true",
            "--no-warnings", "true", "--duration-log.disable", "true", *self.extra_args,
        ]

    def start(self) -> None:
        """Start SUMO; raise SumoError with SUMO's text if it refuses."""
        if SumoBridge._active is not None:
            raise SumoError("starting a second simulation: libsumo runs one simulation per process")
        with _StderrCapture() as sumo_said:
            try:
                libsumo.start(self.command())
                libsumo.simulation.subscribe(_SIM_VARS)
                failure = None
            except (libsumo.TraCIException, libsumo.FatalTraCIError) as exc:
                failure = exc
        if failure is not None:
            self._close_quietly()
            raise SumoError(f"SUMO refused to start: {sumo_said.text or failure}") from failure
        SumoBridge._active = self

    @staticmethod
    def _fail(doing: str, exc: Exception) -> SumoError:
        return SumoError(f"SUMO refused {doing}: {exc}")

    def time_ns(self) -> int:
        """SUMO's own clock in integer nanoseconds."""
        return s_to_ns(libsumo.simulation.getTime())

    def step(self, time_ns: int) -> StepResult:
        """Advance SUMO one step to `time_ns` and read everything the kernel publishes."""
        try:
            libsumo.simulation.step()
        except libsumo.TraCIException as exc:
            raise self._fail(f"to step to t={time_ns / NS_PER_S:g} s", exc) from exc
        sim = libsumo.simulation.getSubscriptionResults()
        departed = tuple(sim[libsumo.VAR_DEPARTED_VEHICLES_IDS])
        for vid in departed:
            self._subscribe(vid)
        collisions = self._new_collisions(time_ns)
        # SUMO lists vehicles removed by a collision as arrived too; they are reported as collided only.
        arrived = tuple(v for v in sim[libsumo.VAR_ARRIVED_VEHICLES_IDS] if v not in self._collided)
        kin = read_kinematics(libsumo.vehicle.getAllSubscriptionResults(), time_ns, self.min_gap_m)
        return StepResult(tuple(sim[libsumo.VAR_LOADED_VEHICLES_IDS]), departed, arrived, collisions, kin)

    def _subscribe(self, vid: str) -> None:
        try:
            libsumo.vehicle.subscribe(vid, VEHICLE_VARS, parameters={libsumo.VAR_LEADER: self.leader_lookahead_m})
        except libsumo.TraCIException as exc:
            raise self._fail(f"to subscribe to vehicle {vid!r}", exc) from exc

    def _new_collisions(self, time_ns: int) -> tuple[CollisionEvent, ...]:
        events = []
        for c in libsumo.simulation.getCollisions():
            pair = frozenset((c.collider, c.victim))
            if pair in self._seen_collisions:
                continue
            self._seen_collisions.add(pair)
            self._collided.update(pair)
            x, y = self._lane_xy(c.lane, c.pos)
            events.append(CollisionEvent(time_ns, c.collider, c.victim, c.type, c.lane, c.pos, x, y,
                                         c.colliderSpeed, c.victimSpeed))
        return tuple(events)

    @staticmethod
    def _lane_xy(lane: str, pos_m: float) -> tuple[float, float]:
        edge, _, index = lane.rpartition("_")
        try:
            return libsumo.simulation.convert2D(edge, pos_m, int(index))
        except (libsumo.TraCIException, ValueError):
            return float("nan"), float("nan")

    def set_speed_mode(self, vehicle_ids: Iterable[str], mode: int) -> None:
        """Set SUMO's speed mode (which safety checks apply) of each vehicle."""
        for vid in vehicle_ids:
            try:
                libsumo.vehicle.setSpeedMode(vid, mode)
            except libsumo.TraCIException as exc:
                raise self._fail(f"to set the speed mode of vehicle {vid!r}", exc) from exc

    def set_speeds(self, vehicle_ids: Sequence[str], speeds_m_s: Iterable[float]) -> None:
        """Command each vehicle's speed for the next step (libsumo.vehicle.setSpeed)."""
        set_speed = libsumo.vehicle.setSpeed
        for vid, speed in zip(vehicle_ids, speeds_m_s, strict=True):
            try:
                set_speed(vid, speed)
            except libsumo.TraCIException as exc:
                raise self._fail(f"to set the speed of vehicle {vid!r} to {speed:.3f} m/s", exc) from exc

    def close(self) -> None:
        """Close SUMO (idempotent)."""
        if SumoBridge._active is self:
            SumoBridge._active = None
            self._close_quietly()

    @staticmethod
    def _close_quietly() -> None:
        with contextlib.suppress(libsumo.TraCIException, libsumo.FatalTraCIError):
            libsumo.close()

    def __enter__(self) -> SumoBridge:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
