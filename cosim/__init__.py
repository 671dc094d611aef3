"""The co-simulation kernel and the vehicles: clock, SUMO bridge, lifecycle hooks, applications."""
