"""The paper's numbers, as its text gives them, so that figures and tables can show them beside ours.

From "A Cooperative Federated Learning Mechanism for Collision Avoidance using Cellular and 802.11p based Radios
Opportunistically". Its no FL, V2I FL and V2X FL are our modes none, v2n and v2x; it has no oracle. Accidents
are per run, at the points its text gives for Figs. 5-7. x is in the sweep's unit: veh/h, m/s, or seconds of
simulated time. Fig. 7's sweep is stated as 5-30 min, yet the text gives a 45-minute point. The cumulative
rewards are at 1400 veh/h, 7.5 m/s and 5 min, where "on an average 292 vehicles [are] present". The text gives
no value of t_u.
"""

from __future__ import annotations

PAPER_MODES = ("none", "v2n", "v2x")
#: Accidents (no FL, V2I FL, V2X FL) by sweep and x.
ACCIDENTS: dict[str, dict[float, tuple[int, int, int]]] = {
    "flow_rate": {1000.0: (0, 0, 0), 1200.0: (1, 1, 0), 1800.0: (6, 4, 2)},
    "departure_speed": {7.5: (4, 1, 1), 20.0: (8, 4, 3)},
    "sim_time": {300.0: (4, 1, 1), 2700.0: (17, 4, 3)},
}
CUMULATIVE_REWARD: dict[str, int] = {"none": 1360, "v2n": 2142, "v2x": 2518}
VEHICLES_PRESENT = 292


def accident_points(sweep: str) -> dict[str, list[tuple[float, int]]]:
    """The paper's (x, accidents) points of one sweep, by mode, in x order. A sweep with no such numbers in
    the text (the reward point's accidents) gives {}."""
    points = sorted(ACCIDENTS.get(sweep, {}).items())
    return {mode: [(x, counts[k]) for x, counts in points] for k, mode in enumerate(PAPER_MODES)} if points else {}
