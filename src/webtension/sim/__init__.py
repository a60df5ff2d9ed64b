"""The nonlinear line simulator and its sampled-data engine."""
