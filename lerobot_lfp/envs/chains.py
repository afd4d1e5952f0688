"""Seeded chains of five goals (CALVIN's long-horizon protocol), solvable by construction.

A chain case is fully determined by (split, index): from a random start scene, five different tasks are drawn one
after another among those whose preconditions hold in the scene the previous one left, and the scripted expert runs
each until its oracle fires. The scene when it fires is that subtask's goal, and the next task starts from there: so
every chain is one the expert finished in order. A chain the expert cannot finish is redrawn from the same seed's
random stream. Validation and test chains use seeds disjoint from each other and from the single-task cases.

Between subtasks the expert ends its behaviour as the play operator does (`_tidy_up`): it finishes its plan (a
release, a retreat) and sets a block it still holds down where it is, so the next subtask starts, as in CALVIN,
with an empty gripper. Those steps count towards the next subtask's 300 (the env hands the next goal over when the
oracle fires). And each goal changes only its own subtask's part of the desk (the block, the door, the drawer or one
light) beyond that, as every single-task case's goal does: a task whose expert run also moves another part (a drawer
pushed on the way) is not drawn there, and the next candidate is tried from the same scene. Why: an expert that
stops at each oracle carries a block it holds into the next subtask, and 57% of the later goals of the 100 test
chains then change a part besides their own; lmp reaches 52% of those against 72% of the others, while mtbc, which
sees no goal, does not lose on them (docs/evaluation.md#chains).

Cases are cached per (split, index) in the process: the validation of several checkpoints replays the same chains.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import mujoco
import numpy as np

from lerobot_lfp.envs.controller import EndEffectorController
from lerobot_lfp.envs.desk_parts import side_effects
from lerobot_lfp.envs.expert import Style, Waypoint, WaypointFollower, set_down_waypoints
from lerobot_lfp.envs.initial_state import apply_scene, sample_scene
from lerobot_lfp.envs.scene import Scene, SceneState
from lerobot_lfp.envs.tasks import TASKS, Snapshot, achieved, in_shelf, snapshot
from lerobot_lfp.envs.test_cases import SPLIT_SEED_OFFSET, current_yaw, follow_expert

CHAIN_LENGTH = 5
CHAIN_SEED_OFFSET = 5_000_000  # above every single-task case seed (< 2.1M)
SUBTASK_MAX_STEPS = 300  # per subtask, for the expert here and for the policy in the env
MAX_TRIES = 50  # chains drawn from one seed before giving up
TIDY_MAX_STEPS = 150  # per stage of the expert's tidy-up after a subtask (the rest of its plan; a set-down)


@dataclass(frozen=True)
class ChainCase:
    split: str
    index: int
    seed: int
    initial: SceneState  # the start scene
    tasks: tuple[str, ...]  # the five subtasks, in order
    goal_scenes: tuple[SceneState, ...]  # the scene when each subtask's oracle fired (renders its goal images)
    goal_states: tuple[np.ndarray, ...]  # observation.state at those moments
    expert_steps: tuple[int, ...]
    expert_actions: tuple[np.ndarray, ...]  # (T_k, 8) per subtask: replayed from `initial`, they finish the chain
    tidy_steps: tuple[int, ...]  # the first tidy_steps[k] of expert_actions[k] end subtask k - 1's behaviour


def chain_seed(index: int, split: str = "test") -> int:
    if split not in SPLIT_SEED_OFFSET:
        raise ValueError(f"unknown split {split!r}; expected one of {sorted(SPLIT_SEED_OFFSET)}")
    if index < 0:
        raise ValueError(f"chain index must be >= 0, got {index}")
    return CHAIN_SEED_OFFSET + SPLIT_SEED_OFFSET[split] + index


class _SavedScene:
    """The whole simulation state (MuJoCo's data and the scene's own arrays), to try a subtask and take it back."""

    def __init__(self, scene: Scene) -> None:
        self.data = mujoco.MjData(scene.model)
        mujoco.mj_copyData(self.data, scene.model, scene.data)
        self.arrays = (scene.lights.copy(), scene.pressed.copy(), scene.joint_command.copy())

    def restore(self, scene: Scene) -> None:
        mujoco.mj_copyData(scene.data, scene.model, self.data)
        scene.lights[:], scene.pressed[:], scene.joint_command[:] = self.arrays
        scene.apply_lamp_colors()


def feasible_tasks(scene: Scene) -> list[str]:
    """The tasks whose preconditions hold in the scene as it is (the play operator's affordances, by task)."""
    from lerobot_lfp.envs.play_agent import affordances

    possible = set(affordances(scene))
    if "grasp_lift" in possible:
        tilt = snapshot(scene).block.tilt
        if tilt < 20:
            possible.add("grasp_upright")
        elif tilt > 70:
            possible.add("grasp_flat")
    return [t for t in TASKS if t in possible]


def draw_chain(scene: Scene, controller: EndEffectorController, index: int, split: str = "test") -> ChainCase:
    """Build chain `index` of `split` in `scene` (left at the last goal); RuntimeError if no draw is solvable."""
    seed = chain_seed(index, split)
    rng = np.random.default_rng(seed)
    for _ in range(MAX_TRIES):
        apply_scene(scene, controller, sample_scene(rng), rng)
        controller.reset()
        initial = scene.get_state()
        tasks, goal_scenes, goal_states, steps, actions_of, tidy_steps = [], [], [], [], [], []
        handover, tidy, tidy_snapshots = snapshot(scene), [], []
        for k in range(CHAIN_LENGTH):
            found = _next_subtask(scene, controller, [t for t in feasible_tasks(scene) if t not in tasks], rng,
                                  handover, tidy_snapshots, SUBTASK_MAX_STEPS - len(tidy))
            if found is None:
                break
            task, actions, follower = found
            tasks.append(task)
            goal_scenes.append(scene.get_state())
            goal_states.append(scene.observation_state())
            actions_of.append(np.asarray(tidy + actions))
            steps.append(len(actions_of[-1]))
            tidy_steps.append(len(tidy))
            handover = snapshot(scene)
            if k < CHAIN_LENGTH - 1:
                tidy, tidy_snapshots = _tidy_up(scene, controller, follower)
        if len(tasks) == CHAIN_LENGTH:
            return ChainCase(split, index, seed, initial, tuple(tasks), tuple(goal_scenes), tuple(goal_states),
                             tuple(steps), tuple(actions_of), tuple(tidy_steps))
    raise RuntimeError(f"no solvable chain in {MAX_TRIES} draws for chain {index} ({split})")


def _next_subtask(scene: Scene, controller: EndEffectorController, options: list[str], rng: np.random.Generator,
                  handover: Snapshot, tidy_snapshots: list[Snapshot], budget: int):
    """Try the options in a random order from the current scene; keep the first the expert finishes within
    `budget` steps without side effects and without its oracle (judged from `handover`, as the env does) firing
    while the expert tidied up; the others are taken back. (task, actions, the expert's follower) or None."""
    before = scene.observation_state()
    saved = _SavedScene(scene)
    for i in rng.permutation(len(options)):
        task = options[int(i)]
        if any(achieved(task, handover, s) for s in tidy_snapshots):
            continue
        ok, actions, follower = follow_expert(scene, controller, task, rng, budget, start=handover)
        if ok and not side_effects(before, scene.observation_state(), task):
            return task, actions, follower
        saved.restore(scene)
    return None


def _tidy_up(scene: Scene, controller: EndEffectorController, follower: WaypointFollower):
    """End the subtask as the play operator ends a behaviour: the rest of the expert's plan (a release, a retreat),
    then a block still held set down where it is and the hand lifted clear. (actions, a snapshot after each)."""
    actions, snapshots = [], []

    def follow(f: WaypointFollower) -> None:
        for _ in range(TIDY_MAX_STEPS):
            if f.done:
                return
            actions.append(f.action(scene))
            controller.step(actions[-1])
            snapshots.append(snapshot(scene))

    follow(follower)
    if snapshot(scene).block.held:
        b, yaw = scene.block_pos, current_yaw(scene)
        support = scene.shelf_floor_z if in_shelf(scene, b) else 0.0
        carry = float(scene.tcp_pos[2])
        down = set_down_waypoints(scene, Style(), b[:2], yaw, carry, support)
        clear = Waypoint(np.array([b[0], b[1], carry + Style().approach_height]), yaw, 0.0, Style().speed)
        follow(WaypointFollower(down + [clear], scene.tcp_pos, yaw, 1.0))
    return actions, snapshots


@lru_cache(maxsize=256)
def chain_case(index: int, split: str = "test") -> ChainCase:
    """Chain `index` of `split`, drawn once per process (in a scene of its own)."""
    scene = Scene()
    return draw_chain(scene, EndEffectorController(scene), index, split)
