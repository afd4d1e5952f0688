"""A gym wrapper that keeps each seeded episode's commanded actions, for the retry analysis."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from lerobot_lfp.envs.task_wrapper import ExposeTask


class ActionLog(ExposeTask):
    """Stores `log[seed] = (actions (T, A), success)` when an episode started with `reset(seed=...)` ends.

    Episodes begun by the vector env's autoreset (no seed) are not the evaluation's and are not logged.
    """

    def __init__(self, env: gym.Env, log: dict) -> None:
        super().__init__(env)
        self.log = log
        self._seed: int | None = None
        self._actions: list[np.ndarray] = []

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._seed, self._actions = seed, []
        return self.env.reset(seed=seed, options=options)

    def step(self, action):
        out = self.env.step(action)
        self._actions.append(np.asarray(action, dtype=np.float32).copy())
        _, _, terminated, truncated, info = out
        if (terminated or truncated) and self._seed is not None:
            self.log[self._seed] = (np.stack(self._actions), bool(info.get("is_success", False)))
            self._seed = None
        return out
