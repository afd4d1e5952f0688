"""The play desk as a gymnasium env, in the observation layout LeRobot's eval loop understands.

Observation (a dict):
- ``agent_pos``: the `observation.state` vector (see `scene.STATE_NAMES`);
- ``pixels``: ``{camera: HxWx3 uint8}`` for each enabled camera, plus ``goal_<camera>``: the goal image;
- ``robot_state``: ``{"goal_state": goal observation.state}``.
LeRobot 0.4.4's `preprocess_observation` keeps exactly these keys (it drops any other), so the goal
reaches a policy as ``observation.images.goal_<camera>`` and ``observation.robot_state["goal_state"]``.

``task`` is one of the 18 tasks (each reset is one seeded test case: seed -> case index), ``"all"``
(seed s runs task ``TASKS[s % 18]``, case ``s // 18``), ``"play"`` (random scene, no goal, no
success; the goal entries then hold the start observation), or ``"chain"`` (seed s runs chain case s of
`envs.chains`: five goals in turn, the next given once the current subtask's oracle fires, judged against the scene
when that goal was given; at most ``subtask_steps`` steps per subtask; reward 1 per finished subtask, so
LeRobot's ``sum_reward`` is the chain's length, and ``is_success`` means all five), or ``"compound"`` (seed s runs
compound case s of `envs.scene_goals`: one goal holding two tasks' changes, a success once both hold).

``goals`` picks how a task's goal is made (`envs.scene_goals`): ``"standard"`` (the observation when the expert's
oracle fires), ``"withdrawn"`` (the same change, captured once the expert's arm is back at a rest pose, open; the 15
tasks of ``WITHDRAWN_TASKS``, which ``"all"`` then cycles through) or ``"compound"`` (task ``"compound"``).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from lerobot_lfp.envs.chains import CHAIN_LENGTH, ChainCase, chain_case
from lerobot_lfp.envs.controller import ACTION_HIGH, ACTION_LOW, EndEffectorController
from lerobot_lfp.envs.initial_state import MAX_PERTURBATION, apply_scene, sample_scene
from lerobot_lfp.envs.scene import STATE_DIM, Scene, SceneState
from lerobot_lfp.envs.scene_goals import (
    COMPOUND_TASK,
    WITHDRAWN_TASKS,
    CompoundCase,
    check_goal_kind,
    check_withdrawn_task,
    compound_achieved,
    compound_case,
)
from lerobot_lfp.envs.tasks import TASKS, achieved, check_task_name, snapshot
from lerobot_lfp.envs.test_cases import TestCase, make_test_case

CAMERAS = ("static", "gripper")
SPECIAL_TASKS = ("all", "play", "chain", COMPOUND_TASK)


def check_env_task(task: str) -> str:
    if task in SPECIAL_TASKS:
        return task
    try:
        return check_task_name(task)
    except ValueError:
        raise ValueError(f"unknown task {task!r}; expected one of {list(SPECIAL_TASKS)} or of: "
                         f"{', '.join(TASKS)}") from None


def check_env_goals(task: str, goals: str) -> str:
    """The env's task for `goals`: "compound" goals run task "compound" ("all" stands for it); withdrawn goals exist
    for WITHDRAWN_TASKS ("all" cycles through them). A clear error for any other pairing."""
    task = check_env_task(task)
    if check_goal_kind(goals) == "compound":
        if task not in ("all", COMPOUND_TASK):
            raise ValueError(f"goals='compound' runs task {COMPOUND_TASK!r} (two tasks per goal); got task {task!r}")
        return COMPOUND_TASK
    if task == COMPOUND_TASK:
        raise ValueError(f"task {COMPOUND_TASK!r} needs goals='compound', got goals={goals!r}")
    if goals == "withdrawn":
        if task in ("play", "chain"):
            raise ValueError(f"goals='withdrawn' makes single-task goals; task {task!r} has none of its own")
        if task != "all":
            check_withdrawn_task(task)
    return task


class PlaygroundEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, task: str = "all", cameras: tuple[str, ...] | list[str] = CAMERAS, image_size: int = 128,
                 episode_steps: int = 300, perturbation: float = 0.0, split: str = "test",
                 render_mode: str = "rgb_array", ik_iterations: int = 2, subtask_steps: int = 300,
                 goals: str = "standard") -> None:
        self.goals = "compound" if task == COMPOUND_TASK else check_goal_kind(goals)  # the task names its goals
        self.task = check_env_goals(task, self.goals)
        self.cameras = tuple(cameras)
        unknown = [c for c in self.cameras if c not in CAMERAS]
        if unknown:
            raise ValueError(f"unknown camera(s) {unknown}; expected a subset of {list(CAMERAS)}")
        if image_size < 16:
            raise ValueError(f"image_size must be >= 16 pixels, got {image_size}")
        if not 0.0 <= perturbation <= MAX_PERTURBATION:
            raise ValueError(f"perturbation {perturbation} m is outside [0, {MAX_PERTURBATION}] m")
        if self.task in ("chain", COMPOUND_TASK) and perturbation > 0:
            raise ValueError(f"{self.task} cases start from their own seeded scene; perturbation must be 0 for task "
                             f"{self.task!r}")
        if render_mode != "rgb_array":
            raise ValueError(f"render_mode {render_mode!r} is not supported; expected 'rgb_array'")
        self.image_size = image_size
        self.perturbation = perturbation
        self.split = split
        self.render_mode = render_mode
        # Truncation is the env's own (not a gym.make TimeLimit, whose limit the env cannot see); LeRobot's rollout
        # reads this attribute for its step limit.
        if episode_steps < 1:
            raise ValueError(f"episode_steps must be >= 1, got {episode_steps}")
        self._max_episode_steps = episode_steps
        if subtask_steps < 1:
            raise ValueError(f"subtask_steps must be >= 1, got {subtask_steps}")
        self._subtask_max_steps = subtask_steps  # task "chain": the steps each subtask may take
        self.scene = Scene()
        self.controller = EndEffectorController(self.scene, iterations=ik_iterations)
        self._renderer = None
        self.action_space = spaces.Box(ACTION_LOW, ACTION_HIGH, dtype=np.float32)
        state_space = spaces.Box(-np.inf, np.inf, (STATE_DIM,), dtype=np.float32)
        obs = {"agent_pos": state_space, "robot_state": spaces.Dict({"goal_state": state_space})}
        if self.cameras:
            img = spaces.Box(0, 255, (image_size, image_size, 3), dtype=np.uint8)
            cams = {c: img for c in self.cameras} | {f"goal_{c}": img for c in self.cameras}
            obs["pixels"] = spaces.Dict(cams)
        self.observation_space = spaces.Dict(obs)
        self.current_task = TASKS[0] if self.task == "all" else self.task
        self.test_case: TestCase | None = None
        self.chain_case: ChainCase | None = None
        self.compound_case: CompoundCase | None = None
        self.chain_done = 0  # subtasks of the current chain finished so far
        self._chain_goal_images: list[dict[str, np.ndarray]] = []
        self._subtask_steps = 0
        self._goal_state = np.zeros(STATE_DIM, dtype=np.float32)
        self._goal_images: dict[str, np.ndarray] = {}
        self._start = None
        self._steps = 0

    # ----- gymnasium API ---------------------------------------------------------------------------
    @property
    def task_description(self) -> str:
        """LeRobot passes this string to policies as the episode's `task`."""
        return self.current_task

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        if seed is None:
            seed = int(self.np_random.integers(0, 2**31 - 1))
        task = check_env_goals(options.get("task", self.task), self.goals)
        self.chain_case, self.chain_done, self._subtask_steps = None, 0, 0
        self.compound_case = None
        if task == "chain":
            return self._reset_chain(seed)
        if task == COMPOUND_TASK:
            return self._reset_compound(seed)
        if task == "all":
            cycle = WITHDRAWN_TASKS if self.goals == "withdrawn" else TASKS
            task, index = cycle[seed % len(cycle)], seed // len(cycle)
        else:
            index = seed
        self.current_task = task
        perturbation = float(options.get("perturbation", self.perturbation))
        rng = np.random.default_rng([seed, 7])
        if task == "play":
            self.test_case = None
            apply_scene(self.scene, self.controller, sample_scene(rng), rng, perturbation)
            self.controller.reset()
            self._goal_state = self.scene.observation_state()
            self._goal_images = self._render_cameras()
        else:
            self.test_case = make_test_case(self.scene, self.controller, task, index, self.split, self.goals)
            self._goal_state = self.test_case.goal_state
            self._goal_images = self._render_cameras()
            if perturbation > 0:
                apply_scene(self.scene, self.controller, self.test_case.scene_params, rng, perturbation)
            else:
                self.scene.set_state(self.test_case.initial)
            self.controller.reset()
        self._start = snapshot(self.scene)
        self._steps = 0
        return self._observation(), {"is_success": False, "task": self.current_task}

    def reset_to_state(self, state: SceneState, task: str | None = None) -> dict:
        """Restart the episode from a saved scene state (goal unchanged); returns the observation."""
        if task is not None:
            self.current_task = check_env_task(task)
        self.scene.set_state(state)
        self.controller.reset()
        self._start = snapshot(self.scene)
        self._steps = 0
        return self._observation()

    def step(self, action: np.ndarray):
        self.controller.step(action)
        self._steps += 1
        if self.chain_case is not None:
            return self._step_chain()
        if self.compound_case is not None:
            success = compound_achieved(self.compound_case.tasks, self._start, snapshot(self.scene))
        else:
            success = self.current_task != "play" and achieved(self.current_task, self._start, snapshot(self.scene))
        truncated = self._steps >= self._max_episode_steps
        info = {"is_success": bool(success), "task": self.current_task}
        return self._observation(), float(success), bool(success), bool(truncated), info

    def render(self) -> np.ndarray:
        return self._render("static")

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ----- compound goals --------------------------------------------------------------------------
    def _reset_compound(self, seed: int):
        case = compound_case(seed, self.split)
        self.test_case, self.compound_case, self.current_task = None, case, COMPOUND_TASK
        self._goal_state = np.asarray(case.goal_state, dtype=np.float32)
        self.scene.set_state(case.goal_scene)
        self._goal_images = self._render_cameras()
        self.scene.set_state(case.initial)
        self.controller.reset()
        self._start = snapshot(self.scene)
        self._steps = 0
        return self._observation(), {"is_success": False, "task": self.current_task}

    # ----- chains ----------------------------------------------------------------------------------
    def _reset_chain(self, seed: int):
        case = chain_case(seed, self.split)
        self.chain_case = case
        self._chain_goal_images = []
        if self.cameras:  # each subtask's goal images, rendered from the scene the expert left
            for goal in case.goal_scenes:
                self.scene.set_state(goal)
                self._chain_goal_images.append(self._render_cameras())
        self.scene.set_state(case.initial)
        self.controller.reset()
        self._steps = 0
        self._give_subtask(0)
        return self._observation(), self._chain_info()

    def _give_subtask(self, k: int) -> None:
        """Make subtask k the goal: its oracle is judged against the scene from now on."""
        case = self.chain_case
        self.current_task = case.tasks[k]
        self._goal_state = np.asarray(case.goal_states[k], dtype=np.float32)
        self._goal_images = self._chain_goal_images[k] if self._chain_goal_images else {}
        self._start = snapshot(self.scene)
        self._subtask_steps = 0

    def _step_chain(self):
        self._subtask_steps += 1
        finished = achieved(self.current_task, self._start, snapshot(self.scene))
        if finished:
            self.chain_done += 1
            if self.chain_done < CHAIN_LENGTH:
                self._give_subtask(self.chain_done)
        complete = self.chain_done == CHAIN_LENGTH
        truncated = not complete and (self._subtask_steps >= self._subtask_max_steps
                                      or self._steps >= self._max_episode_steps)
        return self._observation(), float(finished), complete, bool(truncated), self._chain_info()

    def _chain_info(self) -> dict:
        return {"is_success": self.chain_done == CHAIN_LENGTH, "task": self.current_task,
                "chain_length": self.chain_done}

    # ----- helpers ---------------------------------------------------------------------------------
    def _observation(self) -> dict:
        obs = {"agent_pos": self.scene.observation_state(), "robot_state": {"goal_state": self._goal_state.copy()}}
        if self.cameras:
            pixels = self._render_cameras()
            # A fresh copy each step: a consumer that edits one observation must not edit the goal of the next.
            pixels.update({f"goal_{c}": img.copy() for c, img in self._goal_images.items()})
            obs["pixels"] = pixels
        return obs

    def _render_cameras(self) -> dict[str, np.ndarray]:
        return {c: self._render(c) for c in self.cameras}

    def _render(self, camera: str) -> np.ndarray:
        if self._renderer is None:
            import mujoco

            self._renderer = mujoco.Renderer(self.scene.model, self.image_size, self.image_size)
        self._renderer.update_scene(self.scene.data, camera)
        return self._renderer.render().copy()
