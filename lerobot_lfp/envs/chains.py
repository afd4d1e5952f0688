"""Seeded chains of five goals (CALVIN's long-horizon protocol), solvable by construction.

A chain case is fully determined by (split, index): from a random start scene, five different tasks are drawn one
after another among those whose preconditions hold in the scene the previous one left, and the scripted expert runs
each until its oracle fires. The scene when it fires is that subtask's goal, and the next task starts from there: so
every chain is one the expert finished in order. A chain the expert cannot finish is redrawn from the same seed's
random stream. Validation and test chains use seeds disjoint from each other and from the single-task cases.

Cases are cached per (split, index) in the process: the validation of several checkpoints replays the same chains.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from lerobot_lfp.envs.controller import EndEffectorController
from lerobot_lfp.envs.initial_state import apply_scene, sample_scene
from lerobot_lfp.envs.scene import Scene, SceneState
from lerobot_lfp.envs.tasks import TASKS, snapshot
from lerobot_lfp.envs.test_cases import SPLIT_SEED_OFFSET, run_expert

CHAIN_LENGTH = 5
CHAIN_SEED_OFFSET = 5_000_000  # above every single-task case seed (< 2.1M)
SUBTASK_MAX_STEPS = 300  # per subtask, for the expert here and for the policy in the env
MAX_TRIES = 50  # chains drawn from one seed before giving up


@dataclass(frozen=True)
class ChainCase:
    split: str
    index: int
    seed: int
    initial: SceneState  # the start scene
    tasks: tuple[str, ...]  # the five subtasks, in order
    goal_scenes: tuple[SceneState, ...]  # the scene when the expert finished each subtask (renders its goal images)
    goal_states: tuple[np.ndarray, ...]  # observation.state at those moments
    expert_steps: tuple[int, ...]
    expert_actions: tuple[np.ndarray, ...]  # (T_k, 8) per subtask: replayed from `initial`, they finish the chain


def chain_seed(index: int, split: str = "test") -> int:
    if split not in SPLIT_SEED_OFFSET:
        raise ValueError(f"unknown split {split!r}; expected one of {sorted(SPLIT_SEED_OFFSET)}")
    if index < 0:
        raise ValueError(f"chain index must be >= 0, got {index}")
    return CHAIN_SEED_OFFSET + SPLIT_SEED_OFFSET[split] + index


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
        tasks, goal_scenes, goal_states, steps, actions_of = [], [], [], [], []
        for _ in range(CHAIN_LENGTH):
            options = [t for t in feasible_tasks(scene) if t not in tasks]
            if not options:
                break
            task = options[int(rng.integers(len(options)))]
            ok, actions = run_expert(scene, controller, task, rng, SUBTASK_MAX_STEPS)
            if not ok:
                break
            tasks.append(task)
            goal_scenes.append(scene.get_state())
            goal_states.append(scene.observation_state())
            steps.append(len(actions))
            actions_of.append(actions)
        if len(tasks) == CHAIN_LENGTH:
            return ChainCase(split, index, seed, initial, tuple(tasks), tuple(goal_scenes), tuple(goal_states),
                             tuple(steps), tuple(actions_of))
    raise RuntimeError(f"no solvable chain in {MAX_TRIES} draws for chain {index} ({split})")


@lru_cache(maxsize=256)
def chain_case(index: int, split: str = "test") -> ChainCase:
    """Chain `index` of `split`, drawn once per process (in a scene of its own)."""
    scene = Scene()
    return draw_chain(scene, EndEffectorController(scene), index, split)
