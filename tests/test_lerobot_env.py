"""The env inside LeRobot: `--env.type=playground` through make_env, preprocess_observation and lerobot-eval."""

import json
import subprocess

import pytest
from conftest import eval_videos

import lerobot_lfp

lerobot_lfp.register()


def test_env_config_builds_vector_env_and_goal_survives_preprocessing():
    from lerobot.envs.configs import EnvConfig
    from lerobot.envs.factory import make_env
    from lerobot.envs.utils import preprocess_observation

    cfg = EnvConfig.get_choice_class("playground")(task="push_red_button", image_size=32, episode_length=10)
    envs = make_env(cfg, n_envs=2)
    vec = envs["playground"][0]
    obs, _ = vec.reset(seed=[0, 1])
    batch = preprocess_observation(obs)
    assert batch["observation.state"].shape == (2, 30)
    assert batch["observation.robot_state"]["goal_state"].shape == (2, 30)
    assert batch["observation.images.goal_static"].shape == (2, 3, 32, 32)
    assert vec.call("task_description") == ("push_red_button", "push_red_button")
    vec.close()


def test_env_config_rejects_unknown_task():
    from lerobot.envs.configs import EnvConfig

    with pytest.raises(ValueError, match="unknown task 'make_tea'"):
        EnvConfig.get_choice_class("playground")(task="make_tea")


@pytest.fixture(scope="module")
def tiny_act_policy(tmp_path_factory):
    """A stock LeRobot policy (ACT, untrained, no pretrained backbone) sized for the playground."""
    from lerobot.envs.configs import EnvConfig
    from lerobot.policies.act.configuration_act import ACTConfig
    from lerobot.policies.factory import make_policy, make_pre_post_processors

    env_cfg = EnvConfig.get_choice_class("playground")(task="open_drawer", image_size=32)
    cfg = ACTConfig(
        pretrained_backbone_weights=None,
        device="cpu",
        push_to_hub=False,
        chunk_size=5,
        n_action_steps=5,
        dim_model=32,
        dim_feedforward=64,
        n_encoder_layers=1,
        n_decoder_layers=1,
    )
    policy = make_policy(cfg, env_cfg=env_cfg)
    pre, post = make_pre_post_processors(cfg, dataset_stats=None)
    out = tmp_path_factory.mktemp("act_policy")
    for thing in (policy, pre, post):
        thing.save_pretrained(out)
    return out


def test_lerobot_eval_runs_on_the_playground(tiny_act_policy, tmp_path, bin_dir, subprocess_env):
    out = tmp_path / "eval"
    cmd = [
        str(bin_dir / "lerobot-eval"),
        f"--policy.path={tiny_act_policy}",
        "--env.type=playground",
        "--env.task=all",
        "--env.image_size=32",
        "--env.episode_length=15",
        "--eval.n_episodes=2",
        "--eval.batch_size=2",
        "--policy.device=cpu",
        f"--output_dir={out}",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=subprocess_env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    info = json.loads((out / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 2
    # Untrained and 15 steps long, neither episode reaches its goal: both run to the env's limit, and their videos
    # show the policy acting on each of the 15 steps.
    assert info["overall"]["pc_success"] == 0 and info["overall"]["avg_sum_reward"] == 0
    assert eval_videos(out) == [15, 15]
