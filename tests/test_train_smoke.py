"""Real `lerobot-train` runs of the four policy types (20 steps each), in-training eval on the playground, and
a run killed mid-way that `--resume=true` continues from its last checkpoint."""

import json
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from lerobot_lfp.lerobot_compat import eval_freq_arg

TINY = ["--policy.rnn_hidden_dim=32", "--policy.rnn_layers=1", "--policy.state_hidden_dims=[32]",
        "--policy.num_mixtures=2", "--policy.device=cpu"]


@pytest.fixture(scope="module")
def datasets(small_play, small_demos, tmp_path_factory) -> Path:
    """A folder with the shared play (`play`, t/play) and demos (`demos`, t/demos), linked."""
    base = tmp_path_factory.mktemp("train")
    (base / "play").symlink_to(small_play, target_is_directory=True)
    (base / "demos").symlink_to(small_demos, target_is_directory=True)
    return base


def _train_cmd(bin_dir: Path, kind: str, root: Path, repo: str, out: Path, steps: int, *extra: str) -> list[str]:
    return [str(bin_dir / "lerobot-train"), f"--policy.type={kind}", f"--dataset.repo_id={repo}",
            f"--dataset.root={root}", f"--steps={steps}", "--batch_size=4", "--num_workers=0", "--log_freq=10",
            f"--save_freq={steps}", f"--output_dir={out}", "--wandb.enable=false", *TINY, *extra]


def _last_step(out: Path) -> int:
    state = out / "checkpoints" / "last" / "training_state" / "training_step.json"
    return json.loads(state.read_text())["step"]


@pytest.mark.parametrize("kind", ["lmp", "gcbc", "bc", "mtbc"])
def test_lerobot_train_20_steps(kind, datasets, tmp_path, bin_dir, subprocess_env):
    root, repo = (datasets / "play", "t/play") if kind in ("lmp", "gcbc") else (datasets / "demos", "t/demos")
    extra = []
    if kind == "lmp":  # in-training evaluation on the playground, state only
        extra = ["--env.type=playground", "--env.task=all", "--env.cameras=[]", "--env.episode_length=10",
                 eval_freq_arg(20), "--eval.n_episodes=1", "--eval.batch_size=1"]
    out = tmp_path / "run"
    proc = subprocess.run(_train_cmd(bin_dir, kind, root, repo, out, 20, *extra), capture_output=True, text=True,
                          env=subprocess_env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert _last_step(out) == 20
    model = out / "checkpoints" / "last" / "pretrained_model"
    config = json.loads((model / "config.json").read_text())
    assert config["type"] == kind and (model / "model.safetensors").exists()
    assert (model / "policy_preprocessor.json").exists()
    if kind == "lmp":
        assert list((out / "eval").rglob("*.mp4")), "in-training evaluation wrote no rollout video"


@pytest.mark.slow
def test_killed_training_resumes_from_last_checkpoint(datasets, tmp_path, bin_dir, subprocess_env):
    out = tmp_path / "run"
    cmd = _train_cmd(bin_dir, "gcbc", datasets / "play", "t/play", out, 2000, "--save_freq=10")
    cmd = [c for c in cmd if c != "--save_freq=2000"]
    child = subprocess.Popen(cmd, env=subprocess_env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    state = out / "checkpoints" / "000010" / "training_state" / "training_step.json"
    deadline = time.time() + 300
    while not state.exists() and time.time() < deadline and child.poll() is None:
        time.sleep(0.1)
    time.sleep(0.5)
    child.send_signal(signal.SIGKILL)
    child.wait()
    killed_at = _last_step(out)  # the last checkpoint before the kill: 10 or, on a fast machine, a later one
    assert killed_at >= 10
    target = killed_at + 20
    resumed = subprocess.run(
        [str(bin_dir / "lerobot-train"),
         f"--config_path={out}/checkpoints/last/pretrained_model/train_config.json", "--resume=true",
         f"--steps={target}"], capture_output=True, text=True, env=subprocess_env, timeout=600)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert _last_step(out) == target
    assert (out / "checkpoints" / f"{killed_at + 10:06d}").exists() and (out / "checkpoints" / f"{target:06d}").exists()


def test_accelerate_launch_two_cpu_processes(datasets, tmp_path, bin_dir, subprocess_env):
    """How users scale out: `accelerate launch` runs lerobot-train data-parallel (here 2 CPU processes, gloo)."""
    out = tmp_path / "run"
    env = {**subprocess_env, "CUDA_VISIBLE_DEVICES": ""}
    cmd = [str(bin_dir / "accelerate"), "launch", "--multi_gpu", "--num_processes=2", "--num_machines=1",
           "--mixed_precision=no", "--dynamo_backend=no", "--main_process_port=29531",
           *_train_cmd(bin_dir, "gcbc", datasets / "play", "t/play", out, 10)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Effective batch size: 4 x 2 = 8" in proc.stderr + proc.stdout
    assert _last_step(out) == 10


def test_lerobot_lfp_train_fast_path_takes_lerobot_train_arguments(datasets, tmp_path, bin_dir, subprocess_env):
    """`lerobot-lfp train` = lerobot-train's loop and arguments with the in-memory window sampler."""
    out = tmp_path / "run"
    cmd = _train_cmd(bin_dir, "lmp", datasets / "play", "t/play", out, 20, "--lfp.holdout=0.5", "--lfp.val_freq=10")
    cmd[0] = str(bin_dir / "lerobot-lfp")
    cmd.insert(1, "train")
    proc = subprocess.run(cmd, capture_output=True, text=True, env=subprocess_env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert _last_step(out) == 20
    # One of the two play episodes is held out; its windows are scored every 10 steps under both plans.
    rows = [json.loads(line) for line in (out / "validation.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows] == [10, 20]
    for key in ("val_action_loss", "val_action_loss_proposal", "val_kl", "val_gripper_accuracy"):
        assert all(np.isfinite(r[key]) for r in rows), key
    assert 0.0 <= rows[-1]["val_gripper_accuracy"] <= 1.0
    assert "validation step=20" in proc.stderr + proc.stdout
    assert "Training:" not in proc.stderr  # no progress-bar redraws when the output is not a terminal
    bad = subprocess.run([str(bin_dir / "lerobot-lfp"), "train", "--policy.type=act", "--dataset.repo_id=t/play",
                          f"--dataset.root={datasets / 'play'}", f"--output_dir={tmp_path / 'bad'}",
                          "--policy.push_to_hub=false", "--steps=1"],
                         capture_output=True, text=True, env=subprocess_env, timeout=600)
    assert bad.returncode != 0 and "serves windows to" in bad.stderr
