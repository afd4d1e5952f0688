"""lmp and gcbc on a LeRobotDataset of another robot (a 5-D state, a 2-D velocity action): `lerobot-train` with the
defaults trains, each playground-only setting that cannot apply is named on one line, the checkpoint records what
it used and drives toward a goal through the goal API; action sizes are kept whole, and the playground's own data
keeps the recipe."""

import json
import subprocess

import numpy as np
import pytest
import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
from lerobot.utils.constants import ACTION

import lerobot_lfp
from lerobot_lfp.data.collect import dataset_features
from lerobot_lfp.goals import GoalPolicy, goal_from_dataset
from lerobot_lfp.policies.common.action_codec import ActionCodec
from lerobot_lfp.policies.common.dataset_fit import fit_config_to_dataset, fit_to_dataset

lerobot_lfp.register()

REPO = "t/other_robot"
STATE = {"dtype": "float32", "shape": (5,), "names": ["x", "y", "vx", "vy", "heading"]}


def write_point_robot(root, episodes: int = 2, length: int = 210) -> LeRobotDataset:
    """Play of a point mass pushed by random accelerations: 5-D state, 2-D action, no gripper, no objects."""
    features = {"observation.state": STATE, "action": {"dtype": "float32", "shape": (2,), "names": ["ax", "ay"]}}
    dataset = LeRobotDataset.create(REPO, fps=10, features=features, root=root, use_videos=False)
    rng = np.random.default_rng(0)
    for _ in range(episodes):
        s = np.zeros(5, np.float32)
        for _ in range(length):
            a = rng.uniform(-1, 1, 2).astype(np.float32)
            dataset.add_frame({"observation.state": s.copy(), "action": a, "task": "play"})
            s[2:4] = 0.8 * s[2:4] + 0.1 * a
            s[:2] += s[2:4]
            s[4] = np.arctan2(s[3], s[2])
        dataset.save_episode()
    dataset.finalize()
    return dataset


@pytest.fixture(scope="module")
def other_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("other") / "data"
    write_point_robot(root)
    return root


def _meta(tmp_path, name, features):
    return LeRobotDatasetMetadata.create(f"t/{name}", fps=10, features=features, root=tmp_path / name, use_videos=False)


def _fitted(kind, meta):
    """The config lerobot-train would build for `meta`, fitted as the policy fits it."""
    config = PreTrainedConfig.get_choice_class(kind)(device="cpu")
    return config, fit_config_to_dataset(config, meta)


@pytest.mark.parametrize("kind", ["lmp", "gcbc"])
def test_lerobot_train_with_the_defaults_on_another_robot(kind, other_root, tmp_path, bin_dir, subprocess_env):
    out = tmp_path / "run"
    cmd = [
        str(bin_dir / "lerobot-train"),
        f"--policy.type={kind}",
        f"--dataset.repo_id={REPO}",
        f"--dataset.root={other_root}",
        "--steps=2",
        "--batch_size=2",
        "--num_workers=0",
        "--save_freq=2",
        f"--output_dir={out}",
        "--wandb.enable=false",
        "--policy.device=cpu",
        "--policy.policy_mlp_dims=[32,32]",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=subprocess_env, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    named = [line for line in proc.stderr.splitlines() if "cannot apply" in line]
    assert len(named) == 3, named
    assert any("action_space='relative' cannot apply: relative actions need the action" in line for line in named)
    assert any("gripper_head='binary' cannot apply" in line and "names none" in line for line in named)
    assert any("window_sampling='scene_change' cannot apply" in line for line in named)
    model = out / "checkpoints" / "last" / "pretrained_model"
    config = json.loads((model / "config.json").read_text())
    assert (config["action_space"], config["gripper_head"], config["window_sampling"]) == (
        "absolute",
        "continuous",
        "uniform",
    )
    assert config["short_window_share"] == 0.0 and config["normalization_mapping"]["ACTION"] == "MIN_MAX"

    meta = LeRobotDatasetMetadata(REPO, root=other_root)
    policy = GoalPolicy.from_pretrained(model, dataset_features=meta.features)
    policy.reset(goal=goal_from_dataset(REPO, root=other_root, episode=1, frame=-1))
    action = policy.step({"observation.state": np.zeros(5, np.float32)})
    assert action.shape == (2,) and np.isfinite(action).all()
    low, high = (np.asarray(meta.stats[ACTION][k]) for k in ("min", "max"))
    assert (action >= low - 1e-4).all() and (action <= high + 1e-4).all()  # min-max decoded into the data's range


def test_an_action_past_dim_8_is_kept_whole_and_the_named_gripper_keeps_its_head(tmp_path):
    names = ["j0", "j1", "j2", "j3", "j4", "j5", "j6", "gripper", "base_x", "base_y"]
    meta = _meta(
        tmp_path, "mobile", {"observation.state": STATE, "action": {"dtype": "float32", "shape": (10,), "names": names}}
    )
    config, lines = _fitted("lmp", meta)
    assert (config.action_space, config.gripper_head) == ("absolute", "binary")
    assert len(lines) == 2 and not any("gripper_head" in line for line in lines)
    codec = ActionCodec("absolute", True, 1.0, 1.0, 10)
    action = torch.linspace(-0.9, 0.9, 10).repeat(3, 1)
    action[:, 7] = torch.tensor([1.0, -1.0, 1.0])  # min-max normalised gripper: closed, open, closed
    continuous, gripper = codec.encode(action, None)
    assert continuous.shape == (3, 9) and torch.equal(gripper, torch.tensor([1.0, 0.0, 1.0]))
    decoded = codec.decode(continuous, (gripper * 2 - 1)[:, None], None)  # the logit: > 0 closed
    torch.testing.assert_close(decoded, action)


def test_a_gripper_named_elsewhere_is_said_and_the_head_made_continuous(tmp_path):
    names = [
        "shoulder_pan.pos",
        "shoulder_lift.pos",
        "elbow_flex.pos",
        "wrist_flex.pos",
        "wrist_roll.pos",
        "gripper.pos",
    ]  # LeRobot's SO-100 arm
    meta = _meta(
        tmp_path,
        "so100",
        {
            "observation.state": {**STATE, "shape": (6,), "names": names},
            "action": {"dtype": "float32", "shape": (6,), "names": names},
        },
    )
    config, lines = _fitted("gcbc", meta)
    assert config.gripper_head == "continuous"
    assert any("named at action dim 7; the dataset's names it at dim 5" in line for line in lines)


def test_the_playgrounds_data_keeps_the_recipe(tmp_path):
    meta = _meta(tmp_path, "desk", dataset_features((), 32))
    config, lines = _fitted("lmp", meta)
    assert lines == []
    assert (config.action_space, config.gripper_head, config.window_sampling, config.relative_targets) == (
        "relative",
        "binary",
        "scene_change",
        "standard",
    )
    assert config.short_window_share == 0.5


def test_a_checkpoint_built_for_another_dataset_is_refused_in_one_line(tmp_path):
    meta = _meta(tmp_path, "desk", dataset_features((), 32))
    config, _ = _fitted("lmp", meta)
    other = _meta(
        tmp_path,
        "point",
        {"observation.state": STATE, "action": {"dtype": "float32", "shape": (2,), "names": ["ax", "ay"]}},
    )
    with pytest.raises(ValueError, match=r"trained on features .*\(30,\).*the dataset gives .*\(5,\)"):
        fit_to_dataset(config, other)
