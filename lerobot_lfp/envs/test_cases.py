"""Seeded test cases: an initial scene and the goal the expert reaches from it (the paper's protocol).

A case is fully determined by (task, split, index): the seed of its random scene is derived from
them, the scripted expert is run from that scene until the task's oracle fires, and its final
observation is the goal. Test and validation cases use disjoint seeds, so tuning on validation
never touches the test cases.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_lfp.envs.controller import EndEffectorController
from lerobot_lfp.envs.expert import WaypointFollower, expert_plan
from lerobot_lfp.envs.initial_state import apply_scene, sample_scene
from lerobot_lfp.envs.scene import Scene, SceneState
from lerobot_lfp.envs.scene_goals import check_goal_kind, check_withdrawn_task, holds_withdrawn, withdraw
from lerobot_lfp.envs.tasks import TASKS, Snapshot, achieved, check_task_name, snapshot

# "train" seeds the expert demos, so no demo starts from a test or validation scene.
SPLIT_SEED_OFFSET = {"test": 0, "val": 1_000_003, "train": 2_000_029}
EXPERT_MAX_STEPS = 300
MAX_TRIES = 20  # scenes drawn before giving up on a case (the expert fails ~1 in 20 on its worst task)


@dataclass
class TestCase:
    task: str
    seed: int
    scene_params: dict
    initial: SceneState  # unperturbed start
    goal_state: np.ndarray  # observation.state when the expert succeeded (withdrawn: once its hand was at rest)
    expert_steps: int
    expert_actions: np.ndarray  # (T, 8), the actions that reached the goal (withdrawn: the withdrawal too)
    goals: str = "standard"


def case_seed(task: str, index: int, split: str = "test") -> int:
    if split not in SPLIT_SEED_OFFSET:
        raise ValueError(f"unknown split {split!r}; expected one of {sorted(SPLIT_SEED_OFFSET)}")
    if index < 0:
        raise ValueError(f"test case index must be >= 0, got {index}")
    return SPLIT_SEED_OFFSET[split] + 1000 * TASKS.index(check_task_name(task)) + index


def current_yaw(scene: Scene) -> float:
    r = scene.tcp_mat
    return float(np.arctan2(r[1, 0], r[0, 0]))


def run_expert(scene: Scene, controller: EndEffectorController, task: str, rng: np.random.Generator,
               max_steps: int = EXPERT_MAX_STEPS) -> tuple[bool, np.ndarray]:
    """Run the scripted expert from the current scene until the oracle fires; (success, actions)."""
    ok, actions, _ = follow_expert(scene, controller, task, rng, max_steps)
    return ok, np.asarray(actions)


def follow_expert(scene: Scene, controller: EndEffectorController, task: str, rng: np.random.Generator,
                  max_steps: int = EXPERT_MAX_STEPS, start: Snapshot | None = None):
    """`run_expert` with the oracle judged from `start` (default: the scene now) and the expert's follower
    returned too, so a caller can carry on with the rest of its plan: (success, actions as a list, follower)."""
    start = snapshot(scene) if start is None else start
    follower = WaypointFollower(expert_plan(task, scene, rng), scene.tcp_pos, current_yaw(scene), 0.0)
    actions = []
    for _ in range(max_steps):
        actions.append(follower.action(scene))
        controller.step(actions[-1])
        if achieved(task, start, snapshot(scene)):
            return True, actions, follower
    return False, actions, follower


def make_test_case(scene: Scene, controller: EndEffectorController, task: str, index: int,
                   split: str = "test", goals: str = "standard") -> TestCase:
    """Build case `index` of `task`; leaves the scene at the goal.

    `goals="withdrawn"`: the expert then finishes its plan and withdraws its arm to the rest pose, and the goal is
    captured there (`envs.scene_goals`); a scene whose change does not survive that is redrawn.
    """
    if check_goal_kind(goals) == "compound":
        raise ValueError("compound goals are cases of their own (envs.scene_goals.compound_case), not a task's")
    if goals == "withdrawn":
        check_withdrawn_task(task)
    seed = case_seed(task, index, split)
    rng = np.random.default_rng(seed)
    for _ in range(MAX_TRIES):
        params = sample_scene(rng, task)
        apply_scene(scene, controller, params, rng)
        controller.reset()
        initial = scene.get_state()
        start = snapshot(scene)
        ok, actions, follower = follow_expert(scene, controller, task, rng, start=start)
        if ok and goals == "withdrawn":
            more, at_rest = withdraw(scene, controller, follower)
            actions += more
            ok = holds_withdrawn(task, start, scene, at_rest)
        if ok:
            return TestCase(task, seed, params, initial, scene.observation_state(), len(actions), np.asarray(actions),
                            goals)
    raise RuntimeError(f"the expert failed {MAX_TRIES} scenes in a row for {task} case {index} ({split}, "
                       f"{goals} goals)")
