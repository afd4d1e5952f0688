"""The pixel variant of `mpc` (`--policy.image_keys=[...]`): its config's checks, training on real camera play
windows, planning toward a goal image, and real lerobot-train / lerobot-eval runs on 32 px play.

Whether it plans well on the desk needs a GPU-sized run (configs/mpc_pixels.json); these check that every part is
wired and learns: the reconstruction falls, the held-out metrics are reported, actions stay in the env's box."""

import json
import math
import subprocess

import pytest
import torch

import lerobot_lfp

lerobot_lfp.register()

from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata  # noqa: E402
from lerobot.policies.factory import make_policy, make_pre_post_processors  # noqa: E402

from lerobot_lfp.data.windows import InMemoryWindows  # noqa: E402
from lerobot_lfp.envs.controller import ACTION_HIGH, ACTION_LOW  # noqa: E402
from lerobot_lfp.policies.mpc.configuration_mpc import MPCConfig  # noqa: E402

CAMERA = "observation.images.static"
SMALL = {"ensemble_size": 2, "model_hidden_dims": (64,), "train_horizon": 3, "horizon": 3, "num_samples": 16,
         "num_elites": 4, "latent_dim": 16, "decoder_size": 16, "device": "cpu", "image_keys": [CAMERA]}


@pytest.mark.parametrize("fields,match", [
    ({"goal": "classifier", "goal_tasks": ["open_door"]}, "goal must be 'state'"),
    ({"prior_policy_path": "/some/lmp", "prior_state_scale": [1.0], "prior_state_shift": [0.0]}, "takes no plan prior"),
    ({"proprio_names": []}, "proprio_names must name"),
    ({"decoder_size": 12}, "decoder_size must be a power of two >= 8, got 12"),
    ({"latent_cost_weight": -1.0}, "latent_cost_weight"),
])
def test_pixel_config_refuses_bad_settings_by_name(fields, match):
    with pytest.raises(ValueError, match=match):
        MPCConfig(image_keys=[CAMERA], **fields)


def test_pixel_policy_refuses_cameras_and_proprio_names_the_dataset_lacks(image_root):
    meta = LeRobotDatasetMetadata("test/img", root=image_root)
    with pytest.raises(ValueError, match=r"image_keys \['observation.images.front'\] are not cameras"):
        make_policy(MPCConfig(**{**SMALL, "image_keys": ["observation.images.front"]}), ds_meta=meta)
    with pytest.raises(ValueError, match=r"proprio_names \['wrist_'\] match none"):
        make_policy(MPCConfig(**{**SMALL, "proprio_names": ["wrist_"]}), ds_meta=meta)


@pytest.fixture(scope="module")
def pixel_fitted(image_root):
    """A pixel mpc trained for 60 steps of 16 windows of real 32 px play, with a fixed batch of those windows."""
    torch.manual_seed(0)
    meta = LeRobotDatasetMetadata("test/img", root=image_root)
    policy = make_policy(MPCConfig(**SMALL), ds_meta=meta)
    pre, post = make_pre_post_processors(policy.config, dataset_stats=meta.stats)
    cfg = policy.config
    windows = InMemoryWindows.from_lerobot("test/img", image_root, image_keys=[CAMERA], kappa_low=cfg.kappa_low,
                                           kappa_high=cfg.kappa_high, window_frames=cfg.window_frames, seed=0)
    fixed = pre(windows.get_batch(range(32)))
    policy.train()
    first, _ = policy.forward(fixed)
    opt = torch.optim.Adam(policy.parameters(), lr=1e-3)
    for step in range(60):
        loss, _ = policy.forward(pre(windows.get_batch([(step * 16 + i) % len(windows) for i in range(16)])))
        opt.zero_grad()
        loss.backward()
        opt.step()
    return policy, fixed, float(first.detach()), (pre, post)


def test_pixel_model_learns_its_play_and_reports_held_out_metrics(pixel_fitted):
    policy, batch, first, _ = pixel_fitted
    with torch.no_grad():
        loss, _ = policy.forward(batch)
    assert float(loss) < 0.7 * first, (float(loss), first)  # mostly the reconstruction, which must fall
    assert policy.model.change_scale[:16].eq(1).all() and policy.model.change_scale[16:].gt(0).all()
    m = policy.validation_metrics(batch)
    assert {"val_model_error_h1", "val_no_change_error_h3", "val_reconstruction"} <= set(m)
    assert policy.model.change_scale.shape == (16 + len(policy.proprio_index),)


def test_pixel_planner_acts_inside_the_box_and_needs_the_goal_image(pixel_fitted):
    policy, batch, _, _ = pixel_fitted
    frames = batch[CAMERA]
    obs = {"observation.state": batch["observation.state"][:3, [0, -1]], CAMERA: frames[:3, [0, -1]],
           "observation.ee_pose": batch["observation.ee_pose"][:3, 0]}
    policy.reset()
    action = policy.select_action(obs)
    assert action.shape == (3, 8)
    assert (action >= torch.as_tensor(ACTION_LOW)).all() and (action <= torch.as_tensor(ACTION_HIGH)).all()
    # planning_ms plans for one env of its own and resets the planner after: the next step from these three envs
    # plans as from a fresh reset (same draws, same action), with no warm start or queue of its one env left over
    torch.manual_seed(0)
    policy.reset()
    fresh = policy.select_action(obs)
    ms = policy.planning_ms(repeats=2)
    assert math.isfinite(ms) and ms > 0
    torch.manual_seed(0)
    assert torch.equal(policy.select_action(obs), fresh)
    with pytest.raises(ValueError, match="stacked with its goal image"):
        policy.select_action({**obs, CAMERA: frames[:3, 0]})


def test_pixel_mpc_lerobot_train_then_lerobot_eval(image_root, tmp_path, bin_dir, subprocess_env):
    from conftest import eval_videos

    out = tmp_path / "run"
    small = [f"--policy.{k}={json.dumps(list(v)) if isinstance(v, tuple | list) else v}" for k, v in SMALL.items()]
    train = [str(bin_dir / "lerobot-train"), "--policy.type=mpc", "--dataset.repo_id=test/img",
             f"--dataset.root={image_root}", "--dataset.video_backend=pyav", "--steps=4", "--batch_size=4",
             "--num_workers=0", "--save_freq=4", f"--output_dir={out}", "--wandb.enable=false", *small]
    proc = subprocess.run(train, capture_output=True, text=True, env=subprocess_env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    model = out / "checkpoints" / "last" / "pretrained_model"
    saved = json.loads((model / "config.json").read_text())
    assert saved["type"] == "mpc" and saved["image_keys"] == [CAMERA]
    ev = [str(bin_dir / "lerobot-eval"), f"--policy.path={model}", "--env.type=playground",
          "--env.task=open_drawer", "--env.cameras=[\"static\"]", "--env.image_size=32", "--env.episode_length=4",
          "--eval.n_episodes=1", "--eval.batch_size=1", f"--output_dir={tmp_path / 'eval'}"]
    proc = subprocess.run(ev, capture_output=True, text=True, env=subprocess_env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert json.loads((tmp_path / "eval" / "eval_info.json").read_text())["overall"]["n_episodes"] == 1
    assert eval_videos(tmp_path / "eval") == [4]  # the planner acted on each of the episode's 4 steps


def test_state_only_commands_refuse_a_pixel_mpc_by_name(pixel_fitted, tmp_path):
    from lerobot_lfp.policies.mpc import fit_goal_classifiers, plan_prior, refit

    policy, _, _, processors = pixel_fitted
    policy.save_pretrained(tmp_path)
    for processor in processors:
        processor.save_pretrained(tmp_path)
    with pytest.raises(ValueError, match="the refit loop collects states only; .* is a pixel mpc"):
        refit.run_loop(str(tmp_path), str(tmp_path / "refit"), 1, ["open_drawer"], 1, 1, 1)
    with pytest.raises(ValueError, match="goal classifiers score states; .* is a pixel mpc"):
        fit_goal_classifiers.fit(str(tmp_path), str(tmp_path / "goals"))
    with pytest.raises(ValueError, match="a plan prior plans on states; .* is a pixel mpc"):
        plan_prior.attach(str(tmp_path), "/no/lmp", str(tmp_path / "prior"))
