"""Twin room, experiments: scenarios, the closed loop in simulated time, metrics, recordings."""
