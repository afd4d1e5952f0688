"""The `mpc` policy type: a learned model of the desk from play, with model-predictive control toward the goal."""
