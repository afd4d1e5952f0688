"""Each task oracle fires when the expert does the task, and not when the arm idles or moves at random."""

import numpy as np
import pytest

from lerobot_lfp.data.collect import random_actions
from lerobot_lfp.envs.controller import EndEffectorController
from lerobot_lfp.envs.initial_state import apply_scene, sample_scene
from lerobot_lfp.envs.scene import Scene
from lerobot_lfp.envs.tasks import TASKS, achieved, achieved_tasks, snapshot, yaw_change
from lerobot_lfp.envs.test_cases import run_expert


@pytest.fixture(scope="module")
def sim():
    scene = Scene()
    return scene, EndEffectorController(scene)


def _start(sim, task, seed):
    scene, controller = sim
    rng = np.random.default_rng(seed)
    apply_scene(scene, controller, sample_scene(rng, task), rng)
    controller.reset()
    return rng


@pytest.mark.parametrize("task", TASKS)
def test_expert_triggers_oracle(sim, task):
    hits = 0
    for seed in (101, 202, 303):
        rng = _start(sim, task, seed)
        ok, actions = run_expert(*sim, task, rng)
        hits += ok
        assert len(actions) > 5, "a task that is done before the arm moves was not a real test"
    assert hits >= 2, f"{task}: the expert achieved it from only {hits} of 3 seeds"


@pytest.mark.parametrize("task", TASKS)
def test_idle_does_not_trigger(sim, task):
    scene, controller = sim
    for seed in (11, 12):
        _start(sim, task, seed)
        start = snapshot(scene)
        hold = np.concatenate([scene.tcp_pos, [0, 1, 0, 0], [0.0]]).astype(np.float32)
        hold[3:7] = scene.observation_state()[3:7]
        for _ in range(60):
            controller.step(hold)
            assert not achieved(task, start, snapshot(scene)), f"{task} fired while the arm held still"


@pytest.mark.parametrize("task", TASKS)
def test_random_motion_does_not_trigger(sim, task):
    scene, controller = sim
    for seed in (21, 22):
        rng = _start(sim, task, seed)
        start = snapshot(scene)
        for action in random_actions(scene, rng, 90):
            controller.step(action)
            assert not achieved(task, start, snapshot(scene)), f"{task} fired during random motion (seed {seed})"


def test_oracles_need_a_start_state_that_differs(sim):
    scene, _ = sim
    _start(sim, None, 5)
    now = snapshot(scene)
    assert achieved_tasks(now, now) == []


def test_yaw_change_sign(sim):
    scene, _ = sim
    _start(sim, "rotate_left", 3)
    a = snapshot(scene)
    b = scene.block_quat
    q = np.array([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])  # +90 deg about z
    import mujoco

    out = np.empty(4)
    mujoco.mju_mulQuat(out, q, b)
    scene.data.qpos[scene.block_qpos + 3 : scene.block_qpos + 7] = out
    mujoco.mj_forward(scene.model, scene.data)
    assert yaw_change(a.block, snapshot(scene).block) == pytest.approx(90.0, abs=1e-6)


def test_unknown_task_is_rejected():
    from lerobot_lfp.envs.tasks import check_task_name

    with pytest.raises(ValueError, match="unknown task 'open_fridge'.*grasp_lift"):
        check_task_name("open_fridge")
