"""The scripted expert succeeds on >= 95% of 20 seeds per task; one hour of play shows every task."""

import numpy as np
import pytest

from lerobot_lfp.envs.controller import EndEffectorController
from lerobot_lfp.envs.initial_state import apply_scene, sample_scene
from lerobot_lfp.envs.play_agent import play_event_counts
from lerobot_lfp.envs.scene import Scene
from lerobot_lfp.envs.tasks import TASKS
from lerobot_lfp.envs.test_cases import run_expert


@pytest.mark.parametrize("task", TASKS)
def test_expert_success_rate(task):
    scene = Scene()
    controller = EndEffectorController(scene)
    successes = 0
    for seed in range(20):
        rng = np.random.default_rng(seed)
        apply_scene(scene, controller, sample_scene(rng, task), rng)
        controller.reset()
        successes += run_expert(scene, controller, task, rng)[0]
    assert successes >= 19, f"{task}: expert succeeded on {successes}/20 seeds (need >= 95%)"


@pytest.mark.slow
def test_one_hour_of_play_covers_every_task():
    events, behaviours = play_event_counts(minutes=60, seed=0)
    missing = [t for t in TASKS if events[t] == 0]
    assert not missing, f"tasks never seen in one hour of play: {missing}; counts {dict(events)}"
    assert sum(behaviours.values()) > 500, "an hour of play should hold hundreds of behaviours"
