"""Pictures, videos and rerun recordings of the playground (rollouts and dataset episodes)."""
