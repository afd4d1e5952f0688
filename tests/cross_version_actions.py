"""The actions one checkpoint takes from one seeded playground start, written as JSON: what
tests/test_cross_version.py runs under each LeRobot (0.4.4 here, 0.6 in the root of `.ci/lerobot-0.6.sh`) on the
same checkpoint, to compare them.

    python tests/cross_version_actions.py CHECKPOINT OUT.json

The policy acts by its likeliest action (`action_sampling="mode"`), so the actions depend on the weights, the
processors and the observation alone, not on a random stream; it steps the env with them for a few steps (the
goal, the state and the cameras as lerobot-eval's rollout feeds them, through `evaluation.runner.policy_action`)."""

import json
import sys

import lerobot_lfp

TASK, SEED, STEPS = "open_drawer", 0, 5


def actions(checkpoint: str) -> list[list[float]]:
    import torch
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.envs.factory import make_env_pre_post_processors

    from lerobot_lfp.envs.configuration_playground import PlaygroundEnvConfig
    from lerobot_lfp.evaluation.runner import load_policy, make_task_env, policy_action, policy_cameras

    lerobot_lfp.register()
    cfg = PreTrainedConfig.from_pretrained(checkpoint)
    if hasattr(cfg, "action_sampling"):
        cfg.action_sampling = "mode"
    loaded = load_policy(checkpoint, device="cpu", policy_cfg=cfg)
    cameras, size = policy_cameras(loaded.config)
    env_cfg = PlaygroundEnvConfig(task=TASK, cameras=cameras, image_size=size or 32)
    env_pre, env_post = make_env_pre_post_processors(env_cfg=env_cfg, policy_cfg=loaded.config)
    venv = make_task_env(env_cfg, TASK, 1)
    obs, _ = venv.reset(seed=[SEED])
    loaded.policy.reset()
    torch.manual_seed(0)
    taken = []
    for _ in range(STEPS):
        action = policy_action(loaded, venv, obs, env_pre, env_post)
        taken.append(action[0].astype(float).tolist())
        obs, *_ = venv.step(action)
    venv.close()
    return taken


if __name__ == "__main__":
    import lerobot

    checkpoint, out = sys.argv[1:3]
    with open(out, "w") as f:
        json.dump({"lerobot": lerobot.__version__, "task": TASK, "seed": SEED, "actions": actions(checkpoint)}, f)
