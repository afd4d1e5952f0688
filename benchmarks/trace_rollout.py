"""The rollout loop the trace scripts share (reach_trace.py, rotation_trace.py): one seeded case at a time, one env,
the policy's own pre- and post-processors, with hooks that see each command and each step's scene.

Why one place: a probe that reads the scene after the step that ends an episode sees the next episode's scene (the
vector env resets on that step), and each copy of the loop had to know it.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from lerobot.utils.random_utils import set_seed

from lerobot_lfp.evaluation.runner import load_policy, policy_action, task_rollout_env


def trace_arguments(doc: str, tasks: tuple[str, ...], cases: int = 8, split: str = "val") -> argparse.Namespace:
    """The trace scripts' command line: a checkpoint, one of `tasks` (the first by default), how many seeded cases
    of which split, and torch's seed at each case's start."""
    ap = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--task", default=tasks[0], choices=tasks)
    ap.add_argument("--cases", type=int, default=cases)
    ap.add_argument("--split", default=split)
    ap.add_argument("--torch-seed", type=int, default=0, help="torch's seed at each case's start (lmp's plan draws)")
    ap.add_argument("--plan-sampling", choices=("sample", "mean"), default=None,
                    help="lmp only: override the checkpoint's plan_sampling (its proposal's draws or mean)")
    return ap.parse_args()


@dataclass
class GripCommands:
    """One case's gripper commands: how often they flipped between open and closed, and the first close's step."""

    flips: int = 0
    first_close: int | None = None
    last: bool | None = None

    def see(self, step: int, action: np.ndarray) -> bool:
        """Note this step's command (the action's last entry, closed above 0.5); True at the first close."""
        grip = float(action[0, -1]) > 0.5
        if self.last is not None and grip != self.last:
            self.flips += 1
        self.last = grip
        if grip and self.first_close is None:
            self.first_close = step
            return True
        return False


@dataclass
class Rollouts:
    """A checkpoint and one env on a task's seeded cases."""

    loaded: Any
    cfg: Any
    venv: Any
    env_pre: Any
    env_post: Any

    @property
    def scene(self):
        return self.venv.envs[0].unwrapped.scene

    @classmethod
    def open(cls, checkpoint: str, task: str, split: str, plan_sampling: str | None = None) -> Rollouts:
        torch.set_num_threads(1)
        loaded = load_policy(checkpoint, device="cpu")
        if plan_sampling is not None:
            if not hasattr(loaded.policy.config, "plan_sampling"):
                raise ValueError(f"--plan-sampling {plan_sampling}: the policy at {checkpoint} has no latent plan")
            loaded.policy.config.plan_sampling = plan_sampling
        return cls(loaded, *task_rollout_env(loaded, task, 1, split))

    def reset(self, seed: int, torch_seed: int = 0) -> dict:
        """Case `seed`'s start, the policy reset and torch seeded with `torch_seed` (lmp draws its plans: another
        seed is another draw of the same case)."""
        set_seed(torch_seed)
        self.loaded.policy.reset()
        obs, _ = self.venv.reset(seed=[seed])
        return obs

    def run(self, obs: dict, on_action: Callable[[int, np.ndarray], None] | None = None,
            on_step: Callable[[int], None] | None = None) -> tuple[bool, int]:
        """Roll the case out from `obs` to its end: (success, steps). `on_action(step, action)` sees each
        command before it is sent; `on_step(step)` runs after each step that did not end the episode (the scene is
        still this case's)."""
        step = 0
        for step in range(1, self.cfg.episode_length + 1):
            action = policy_action(self.loaded, self.venv, obs, self.env_pre, self.env_post)
            if on_action is not None:
                on_action(step, action)
            obs, reward, terminated, truncated, _ = self.venv.step(action)
            if terminated[0] or truncated[0]:
                return bool(reward[0] > 0), step
            if on_step is not None:
                on_step(step)
        return False, step
