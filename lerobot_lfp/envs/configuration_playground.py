"""`--env.type=playground` for lerobot-eval and lerobot-train's in-training evaluation."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_IMAGES, OBS_STATE

from lerobot_lfp.envs.chains import CHAIN_LENGTH
from lerobot_lfp.envs.controller import ACTION_DIM
from lerobot_lfp.envs.playground_env import CAMERAS, check_env_goals
from lerobot_lfp.envs.registration import gym_id
from lerobot_lfp.envs.scene import STATE_DIM
from lerobot_lfp.envs.scene_goals import COMPOUND_TASK, COMPOUND_TASKS_PER_GOAL


@EnvConfig.register_subclass("playground")
@dataclass
class PlaygroundEnvConfig(EnvConfig):
    """The play desk. `task`: one of the 18 tasks, `all` (seed s -> task s % 18), `play`, or `chain` (seed s ->
    chain case s: five goals in turn, `episode_length` steps at most for each).

    `goals`: how each case's goal is made (`envs.scene_goals`): "standard" (when the expert's oracle fires, its hand
    at the object), "withdrawn" (the same change, the expert's arm back at a rest pose; `task` one of the 15 tasks
    whose change persists without the hand, or `all` for all 15) or "compound" (two tasks' changes in one goal; seed s
    -> compound case s, `episode_length` steps for each of the two).

    `cameras=[]` gives a state-only env. The goal travels as extra `pixels` entries
    (`goal_<camera>`) and as `robot_state.goal_state` (see `playground_env`).
    """

    task: str | None = "all"
    fps: int = 30
    episode_length: int = 300
    cameras: list[str] = field(default_factory=lambda: list(CAMERAS))
    image_size: int = 128
    perturbation: float = 0.0
    split: str = "test"
    goals: str = "standard"
    render_mode: str = "rgb_array"
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_env_goals(self.task or "", self.goals)
        unknown = [c for c in self.cameras if c not in CAMERAS]
        if unknown:
            raise ValueError(f"unknown camera(s) {unknown}; expected a subset of {list(CAMERAS)}")
        self.features = {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(ACTION_DIM,)),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(STATE_DIM,)),
        }
        self.features_map = {ACTION: ACTION, "agent_pos": OBS_STATE}
        for cam in self.cameras:
            self.features[f"pixels/{cam}"] = PolicyFeature(
                type=FeatureType.VISUAL, shape=(self.image_size, self.image_size, 3)
            )
            self.features_map[f"pixels/{cam}"] = f"{OBS_IMAGES}.{cam}"

    @property
    def package_name(self) -> str:
        return "lerobot_lfp.envs.registration"

    @property
    def gym_id(self) -> str:
        return gym_id(self.env_task)

    @property
    def env_task(self) -> str:
        """The env's task: `task`, or "compound" for compound goals (which `task=all` stands for)."""
        return check_env_goals(self.task or "all", self.goals)

    @property
    def gym_kwargs(self) -> dict:
        # `episode_steps`, not gym.make's max_episode_steps: gym.make would keep that for a TimeLimit the env cannot
        # see. A chain may take episode_length steps for each of its five subtasks.
        chain = self.task == "chain"
        per_goal = CHAIN_LENGTH if chain else COMPOUND_TASKS_PER_GOAL if self.env_task == COMPOUND_TASK else 1
        return {
            "cameras": tuple(self.cameras),
            "image_size": self.image_size,
            "episode_steps": self.episode_length * per_goal,
            **({"subtask_steps": self.episode_length} if chain else {}),
            "perturbation": self.perturbation,
            "split": self.split,
            "goals": self.goals,
            "render_mode": self.render_mode,
        }
