"""Goal-conditioned evaluation on the playground's seeded test cases, per task, through LeRobot's rollout."""
