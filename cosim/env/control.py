"""The kernel's controller inside an RL environment: the fleet's application, with the caller's actions.

The application runs Algorithm 1 unchanged at every t_u (observe, reward, send; at each decision, every t_u
or every `AppConfig.decision_s`, federate and choose); then, instead of driving at once, this controller
defers the decision so that the environment
can hand the observation to its caller and take the caller's actions in place of the learners' own
(`FleetApplication.command`); learners the caller gives no action keep their own. Everything else
(adoption, the informed safety layer's cap, SUMO's speed mode) is the application's.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cosim.application import FleetApplication, Update
from cosim.kinematics import Kinematics


class CallerControl:
    """Defers each update's decision to the caller; `max_learners` caps how many vehicles ever learn."""

    def __init__(self, app: FleetApplication, max_learners: int | None = None) -> None:
        self.app = app
        self.max_learners = max_learners
        self._decided_ns = -1  # the update time whose actions are settled

    @property
    def speed_mode(self) -> int:
        return self.app.speed_mode

    def adopt(self, vehicle_ids: Sequence[str]) -> Sequence[str]:
        """The application's adoption; once `max_learners` learned, departing vehicles stay SUMO's."""
        if self.max_learners is not None and self.app.totals.learners >= self.max_learners:
            return ()
        room = len(vehicle_ids) if self.max_learners is None else self.max_learners - self.app.totals.learners
        return self.app.adopt(vehicle_ids[:room])

    @property
    def pending(self) -> Update | None:
        """The update whose decision waits for the caller (None: nothing to decide now)."""
        update = self.app.last_update
        if update is None or update.time_ns == self._decided_ns or update.time_ns != self.app.kernel.now_ns:
            return None
        return update

    def decide(self, slots: np.ndarray, accel_m_s2: np.ndarray, action: np.ndarray) -> None:
        """Settle the pending update: the caller's actions for `slots`, the learners' own for the others."""
        update = self.pending
        if update is None:
            raise RuntimeError("decide() with no update pending")
        if slots.size:
            self.app.command(slots, accel_m_s2, action)
        self._decided_ns = update.time_ns

    def accelerations(self, kin: Kinematics) -> tuple[np.ndarray, np.ndarray] | None:
        """None while an update waits for the caller; then the application's accelerations (safety layer incl.)."""
        if self.pending is not None:
            return None
        return self.app.accelerations(kin)
