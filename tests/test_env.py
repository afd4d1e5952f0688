"""The gymnasium env: API, determinism, goals, success, perturbation and bad input."""

import gymnasium as gym
import numpy as np
import pytest

import lerobot_lfp
from lerobot_lfp.envs.playground_env import PlaygroundEnv
from lerobot_lfp.envs.scene import STATE_DIM, STATE_INDEX
from lerobot_lfp.envs.tasks import TASKS

lerobot_lfp.register()


def test_gym_make_and_spaces():
    env = gym.make("lerobot_lfp/playground-open_drawer", cameras=())
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert obs["agent_pos"].shape == (STATE_DIM,)
    assert info == {"is_success": False, "task": "open_drawer"}
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs) and "is_success" in info
    assert env.unwrapped.metadata["render_fps"] == 30
    env.close()


@pytest.mark.parametrize("cameras", [(), ("static", "gripper")])
def test_gymnasium_env_checker_passes(cameras):
    """gymnasium's own checker, which also catches observations that share arrays between calls."""
    from gymnasium.utils.env_checker import check_env

    env = PlaygroundEnv(task="push_red_button", cameras=cameras, image_size=32)
    check_env(env, skip_render_check=False)
    first = env.reset(seed=0)[0]
    if cameras:
        first["pixels"]["goal_static"][:] = 0  # a consumer editing one observation ...
        after = env.step(env.action_space.sample())[0]
        assert after["pixels"]["goal_static"].any()  # ... leaves the next one's goal as it was
    env.close()


def test_reset_is_deterministic_and_seeds_differ():
    env = PlaygroundEnv(task="grasp_lift", cameras=())
    a = env.reset(seed=3)[0]["agent_pos"]
    b = env.reset(seed=3)[0]["agent_pos"]
    c = env.reset(seed=4)[0]["agent_pos"]
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_replaying_expert_actions_succeeds_and_terminates():
    env = PlaygroundEnv(task="push_blue_button", cameras=())
    obs, _ = env.reset(seed=1)
    goal = obs["robot_state"]["goal_state"]
    assert goal[STATE_INDEX["light_blue"]] != obs["agent_pos"][STATE_INDEX["light_blue"]]
    for action in env.test_case.expert_actions:
        obs, reward, terminated, truncated, info = env.step(action)
        if terminated:
            break
    assert terminated and info["is_success"] and reward == 1.0


def test_zero_like_actions_do_not_succeed_and_time_out():
    env = PlaygroundEnv(task="open_sliding", cameras=(), episode_steps=40)
    obs, _ = env.reset(seed=0)
    hold = np.concatenate([obs["agent_pos"][:7], [0.0]])
    for _ in range(40):
        obs, reward, terminated, truncated, info = env.step(hold)
    assert not terminated and truncated and not info["is_success"]


def test_all_cycles_tasks_by_seed():
    env = PlaygroundEnv(task="all", cameras=())
    seen = []
    for seed in range(3):
        env.reset(seed=seed)
        seen.append(env.task_description)
    assert seen == list(TASKS[:3])


def test_cameras_and_goal_images():
    env = PlaygroundEnv(task="open_drawer", image_size=48)
    obs, _ = env.reset(seed=0)
    assert set(obs["pixels"]) == {"static", "gripper", "goal_static", "goal_gripper"}
    for img in obs["pixels"].values():
        assert img.shape == (48, 48, 3) and img.dtype == np.uint8
    assert not np.array_equal(obs["pixels"]["static"], obs["pixels"]["goal_static"])
    assert env.render().shape == (48, 48, 3)
    env.close()


@pytest.mark.parametrize("distance", [0.1, 0.4])
def test_perturbation_moves_the_start(distance):
    plain = PlaygroundEnv(task="grasp_lift", cameras=())
    moved = PlaygroundEnv(task="grasp_lift", cameras=(), perturbation=distance)
    p0 = plain.reset(seed=2)[0]["agent_pos"][:3]
    p1 = moved.reset(seed=2)[0]["agent_pos"][:3]
    assert np.linalg.norm(p1 - p0) == pytest.approx(distance, abs=0.03)
    np.testing.assert_array_equal(plain.test_case.goal_state, moved.test_case.goal_state)


def test_validation_cases_differ_from_test_cases():
    a = PlaygroundEnv(task="grasp_lift", cameras=(), split="test").reset(seed=0)[0]["agent_pos"]
    b = PlaygroundEnv(task="grasp_lift", cameras=(), split="val").reset(seed=0)[0]["agent_pos"]
    assert not np.allclose(a, b)


def test_bad_input_gives_clear_errors():
    with pytest.raises(ValueError, match="unknown task 'fly'"):
        PlaygroundEnv(task="fly")
    with pytest.raises(ValueError, match="unknown camera"):
        PlaygroundEnv(cameras=("top",))
    with pytest.raises(ValueError, match=r"perturbation 0.5 m is outside \[0, 0.4\]"):
        PlaygroundEnv(perturbation=0.5)
    env = PlaygroundEnv(task="play", cameras=())
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action has shape \(7,\), expected \(8,\)"):
        env.step(np.zeros(7))
    bad = np.array([0.4, 0.0, 0.2, 0, 1, 0, 0, np.nan])
    with pytest.raises(ValueError, match="NaN"):
        env.step(bad)
    with pytest.raises(ValueError, match="zero norm"):
        env.step(np.array([0.4, 0.0, 0.2, 0, 0, 0, 0, 0.0]))



def test_the_configs_episode_length_is_where_the_env_and_lerobots_rollout_stop():
    """gym.make would keep a max_episode_steps for a TimeLimit the env cannot see (it stopped at its default 300)."""
    from lerobot_lfp.envs.configuration_playground import PlaygroundEnvConfig

    cfg = PlaygroundEnvConfig(task="open_drawer", cameras=[], episode_length=310)
    env = gym.vector.SyncVectorEnv([lambda: gym.make(cfg.gym_id, disable_env_checker=True, **cfg.gym_kwargs)])
    assert env.call("_max_episode_steps") == (310,)
    env.reset(seed=[0])
    action = np.array([[0.4, 0.0, 0.3, 0.0, 1.0, 0.0, 0.0, 0.0]], dtype=np.float32)  # hover, top-down, open
    steps, truncated = 0, [False]
    while not truncated[0] and steps < 400:
        _, _, terminated, truncated, _ = env.step(action)
        steps += 1
        assert not terminated[0]
    assert steps == 310
    env.close()
