"""Scene goals: goals that show the desk to reach, not the hand at its work.

A standard case's goal is the observation when the expert's oracle fires, its hand still at the object, so a
policy can reach it by following the goal's hand pose. Two other kinds of goal take the hand out of the picture:

* `withdrawn`: the standard case's expert runs its task, finishes its plan (a release, a lift) and then withdraws
  the arm to a rest pose with the gripper open (`expert.skill_withdraw`); the goal is captured there. Only the
  tasks whose change persists without the hand (`WITHDRAWN_TASKS`: not the grasps). A case whose change does not
  survive the withdrawal (the oracle, judged from the start scene, no longer holds) is redrawn from the same seed's
  random stream, so case i of a task is standard case i's scene wherever the first draw survives.
* `compound`: two tasks' changes in one goal. From a random scene the expert does one task, finishes its plan, then
  a second task on another part of the desk (the block, the door, the drawer or one light), and withdraws; each
  skill must change only its own part, so the second cannot undo the first. Odd cases change a light (one of the
  two is a button), even cases none, so both halves are measured apart (`CompoundCase.with_lamp`). Success: both
  oracles hold against the start scene at once. The hand is withdrawn in these goals too: a hand left at the second
  task's object would point at that task alone, and "make the desk look like this" has no hand in it.

Seeds: withdrawn cases share the standard cases' (task, split, index) seeds; compound cases have their own range,
split by split as everywhere (`SPLIT_SEED_OFFSET`), so validation and test never share a case.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from lerobot_lfp.envs.controller import EndEffectorController
from lerobot_lfp.envs.desk_parts import changed_parts, task_part
from lerobot_lfp.envs.expert import REST_POS, Style, WaypointFollower, skill_withdraw
from lerobot_lfp.envs.initial_state import apply_scene, sample_scene
from lerobot_lfp.envs.scene import Scene, SceneState
from lerobot_lfp.envs.tasks import TASKS, Snapshot, achieved, snapshot

GOAL_KINDS = ("standard", "withdrawn", "compound")
# The tasks whose result stays when the hand leaves: all but the grasps (their oracle needs the block held).
WITHDRAWN_TASKS: tuple[str, ...] = tuple(t for t in TASKS if not t.startswith("grasp_"))
COMPOUND_TASK = "compound"  # the env's task name for compound goals
COMPOUND_TASKS_PER_GOAL = 2  # the env gives a compound goal this many times its episode length
COMPOUND_SEED_OFFSET = 6_000_000  # above every single-task and chain seed
FINISH_MAX_STEPS = 150  # steps for the rest of the expert's plan after its oracle fires
WITHDRAW_MAX_STEPS = 200  # steps for the withdrawal to the rest pose
REST_TOLERANCE = 0.03  # m: the hand counts as withdrawn this close to REST_POS
MAX_TRIES = 50  # compound draws from one seed before giving up


def check_goal_kind(goals: str) -> str:
    if goals not in GOAL_KINDS:
        raise ValueError(f"unknown goal kind {goals!r}; expected one of {GOAL_KINDS}")
    return goals


def check_withdrawn_task(task: str) -> str:
    if task not in WITHDRAWN_TASKS:
        raise ValueError(f"task {task!r} has no withdrawn-hand goal (its result needs the hand); expected one of: "
                         f"{', '.join(WITHDRAWN_TASKS)}")
    return task


def run_follower(scene: Scene, controller: EndEffectorController, follower: WaypointFollower, max_steps: int
                 ) -> list[np.ndarray]:
    """Step `follower` until it is done or `max_steps` run out; the actions taken."""
    actions = []
    for _ in range(max_steps):
        if follower.done:
            break
        actions.append(follower.action(scene))
        controller.step(actions[-1])
    return actions


def withdraw(scene: Scene, controller: EndEffectorController, follower: WaypointFollower) -> tuple[list, bool]:
    """Finish the expert's plan, then withdraw the arm to the rest pose, open. (actions, whether the hand got
    there)."""
    actions = run_follower(scene, controller, follower, FINISH_MAX_STEPS)
    retreat = WaypointFollower(skill_withdraw(Style(), follower.pos, follower.yaw), follower.pos, follower.yaw,
                               follower.grip)
    actions += run_follower(scene, controller, retreat, WITHDRAW_MAX_STEPS)
    return actions, bool(retreat.done and np.linalg.norm(scene.tcp_pos - REST_POS) < REST_TOLERANCE)


def holds_withdrawn(task: str, start: Snapshot, scene: Scene, reached_rest: bool) -> bool:
    """Whether a withdrawn goal scene is a valid goal: the hand at rest and the task's oracle still true."""
    return reached_rest and achieved(task, start, snapshot(scene))


# ----- compound goals -----------------------------------------------------------------------------
@dataclass(frozen=True)
class CompoundCase:
    split: str
    index: int
    seed: int
    initial: SceneState  # the start scene
    tasks: tuple[str, str]  # the two tasks, in the order the expert did them
    goal_scene: SceneState  # after both, the hand withdrawn (renders the goal images)
    goal_state: np.ndarray  # observation.state there
    expert_actions: np.ndarray  # (T, 8): replayed from `initial`, they make the goal scene

    @property
    def parts(self) -> tuple[str, str]:
        return tuple(task_part(t) for t in self.tasks)

    @property
    def with_lamp(self) -> bool:
        return any(p.startswith("light_") for p in self.parts)


def compound_seed(index: int, split: str = "test") -> int:
    from lerobot_lfp.envs.test_cases import SPLIT_SEED_OFFSET

    if split not in SPLIT_SEED_OFFSET:
        raise ValueError(f"unknown split {split!r}; expected one of {sorted(SPLIT_SEED_OFFSET)}")
    if index < 0:
        raise ValueError(f"compound case index must be >= 0, got {index}")
    return COMPOUND_SEED_OFFSET + SPLIT_SEED_OFFSET[split] + index


def compound_achieved(tasks: tuple[str, ...], start: Snapshot, now: Snapshot) -> bool:
    """Every change of the goal holds (each task's oracle against the start scene)."""
    return all(achieved(t, start, now) for t in tasks)


def draw_compound(scene: Scene, controller: EndEffectorController, index: int, split: str = "test") -> CompoundCase:
    """Build compound case `index` of `split` in `scene` (left at the goal); RuntimeError if no draw works."""
    from lerobot_lfp.envs.chains import _SavedScene, feasible_tasks
    from lerobot_lfp.envs.test_cases import follow_expert

    seed = compound_seed(index, split)
    lamp = index % 2 == 1  # odd cases change a light, even ones none (a light's change reads unlike a part's)
    rng = np.random.default_rng(seed)
    for _ in range(MAX_TRIES):
        apply_scene(scene, controller, sample_scene(rng), rng)
        controller.reset()
        initial, start, start_state = scene.get_state(), snapshot(scene), scene.observation_state()
        tasks, actions, follower = [], [], None
        for k in range(2):
            done_parts = {task_part(t) for t in tasks}
            options = [t for t in feasible_tasks(scene) if t in WITHDRAWN_TASKS and task_part(t) not in done_parts
                       and (lamp or not t.startswith("push_"))]
            if lamp and k == 1 and not any(p.startswith("light_") for p in done_parts):
                options = [t for t in options if t.startswith("push_")]
            before, saved = scene.observation_state(), _SavedScene(scene)
            for i in rng.permutation(len(options)):
                task = options[int(i)]
                ok, steps, f = follow_expert(scene, controller, task, rng)
                steps += run_follower(scene, controller, f, FINISH_MAX_STEPS)
                if ok and f.done and changed_parts(before, scene.observation_state()) <= {task_part(task)}:
                    tasks.append(task)
                    actions += steps
                    follower = f
                    break
                saved.restore(scene)
            else:
                break
        if len(tasks) < 2:
            continue
        steps, at_rest = withdraw(scene, controller, follower)
        actions += steps
        expected = {task_part(t) for t in tasks}
        if (at_rest and compound_achieved(tuple(tasks), start, snapshot(scene))
                and changed_parts(start_state, scene.observation_state()) == expected):
            return CompoundCase(split, index, seed, initial, (tasks[0], tasks[1]), scene.get_state(),
                                scene.observation_state(), np.asarray(actions))
    raise RuntimeError(f"no compound goal in {MAX_TRIES} draws for compound case {index} ({split})")


@lru_cache(maxsize=512)
def compound_case(index: int, split: str = "test") -> CompoundCase:
    """Compound case `index` of `split`, drawn once per process (in a scene of its own): the validation of several
    checkpoints replays the same cases."""
    scene = Scene()
    return draw_compound(scene, EndEffectorController(scene), index, split)
