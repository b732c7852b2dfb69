"""Analysis of trajectories: eq-28 fit, linearised modes, regimes, rigid-body validation."""
