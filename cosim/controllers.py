"""Who drives a vehicle: SUMO's car-following model, or the simulation through accelerations.

A controller adopts some of the departing vehicles; the kernel sets the controller's SUMO speed
mode on those (which of SUMO's safety checks still apply) and, every step, applies the
accelerations the controller returns as a commanded speed v + a * step (never below 0) through
`vehicle.setSpeed`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from cosim.kinematics import Kinematics


class Controller(Protocol):
    """Drives the vehicles it adopts by accelerations, under SUMO speed mode `speed_mode`."""

    speed_mode: int

    def adopt(self, vehicle_ids: Sequence[str]) -> Sequence[str]:
        """Of the vehicles departing now, the ones this controller drives."""
        ...

    def accelerations(self, kin: Kinematics) -> tuple[np.ndarray, np.ndarray] | None:
        """Rows of `kin` to drive this step and their accelerations (m/s^2); None defers the decision
        (the kernel stops advancing and asks again, see `Kernel.advance`)."""
        ...


class SumoDriven:
    """The default: SUMO's Krauss model drives every vehicle with its safety checks on."""

    speed_mode = 31  # SUMO's default: every check on (never applied: nothing is adopted)

    def adopt(self, vehicle_ids: Sequence[str]) -> Sequence[str]:
        return ()

    def accelerations(self, kin: Kinematics) -> tuple[np.ndarray, np.ndarray]:
        return np.empty(0, dtype=np.intp), np.empty(0)
