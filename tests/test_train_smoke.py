"""Real `lerobot-train` runs of the four policy types (20 steps each), in-training eval on the playground, a run
killed mid-way that `--resume=true` continues to where the uninterrupted run is, and two accelerate ranks."""

import json
import re
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import torch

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


def _weights(path: Path) -> dict:
    from safetensors.torch import load_file

    return {k.removeprefix("module."): v for k, v in load_file(str(path)).items()}


def _logged_loss(output: str, step: int) -> str:
    """lerobot-train's logged loss at `step` (its log line `step:N ... loss:X`, the mean since the last log)."""
    found = re.findall(rf"\bstep:{step}\b.*?\bloss:(\S+)", output)
    assert found, f"no log line for step {step} in:\n{output[-3000:]}"
    return found[-1]


@pytest.mark.slow
def test_killed_training_resumes_where_the_uninterrupted_run_would_be(tmp_path, bin_dir, subprocess_env):
    """A run killed after a checkpoint and resumed with `--resume=true` reaches the weights and the loss that a run
    never stopped has at the same step: resume restores the weights, Adam's moments and the step count.

    LeRobot's resume starts the data order anew (a fresh shuffle, not the interrupted epoch's rest), so the data
    order is taken out of the comparison: one batch is the whole dataset (82 windows of one 90-frame episode,
    batch 128) and every window has the same kappa (kappa_low = kappa_high), so a step's gradient is the same
    whatever the order, up to floating-point summation order. A constant learning rate, as the schedule is
    stretched over `--steps`, which the two runs set differently."""
    from lerobot_lfp.data.collect import collect, play_specs

    root = tmp_path / "play"
    collect(play_specs(0.05, seed=3, episode_minutes=0.05, cameras=(), image_size=32), root, "t/tiny", workers=1,
            progress=False)
    fixed = ["--batch_size=128", "--policy.kappa_low=8", "--policy.kappa_high=8", "--policy.lr_schedule=constant"]

    def train(out: Path, steps: int, save_freq: int) -> list[str]:
        cmd = _train_cmd(bin_dir, "gcbc", root, "t/tiny", out, steps)
        return [c for c in cmd if not c.startswith(("--batch_size=", "--save_freq="))] + [
            *fixed, f"--save_freq={save_freq}"]

    killed = tmp_path / "killed"
    child = subprocess.Popen(train(killed, 2000, 10), env=subprocess_env, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    state = killed / "checkpoints" / "000010" / "training_state" / "training_step.json"
    deadline = time.time() + 300
    while not state.exists() and time.time() < deadline and child.poll() is None:
        time.sleep(0.1)
    time.sleep(0.5)
    child.send_signal(signal.SIGKILL)
    child.wait()
    killed_at = _last_step(killed)  # the last checkpoint before the kill: 10 or, on a fast machine, a later one
    assert killed_at >= 10 and killed_at % 10 == 0
    target = killed_at + 10
    resumed = subprocess.run(
        [str(bin_dir / "lerobot-train"),
         f"--config_path={killed}/checkpoints/last/pretrained_model/train_config.json", "--resume=true",
         f"--steps={target}"], capture_output=True, text=True, env=subprocess_env, timeout=600)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert _last_step(killed) == target
    assert (killed / "checkpoints" / f"{target:06d}").exists()

    straight = tmp_path / "straight"
    ref = subprocess.run(train(straight, target, target), capture_output=True, text=True, env=subprocess_env,
                         timeout=600)
    assert ref.returncode == 0, ref.stderr[-3000:]
    assert _logged_loss(resumed.stdout + resumed.stderr, target) == _logged_loss(ref.stdout + ref.stderr, target)
    after_resume = _weights(killed / "checkpoints" / f"{target:06d}" / "pretrained_model" / "model.safetensors")
    uninterrupted = _weights(straight / "checkpoints" / f"{target:06d}" / "pretrained_model" / "model.safetensors")
    assert after_resume.keys() == uninterrupted.keys()
    for key, value in uninterrupted.items():
        torch.testing.assert_close(after_resume[key], value, rtol=1e-4, atol=1e-5, msg=key)
    at_kill = _weights(killed / "checkpoints" / f"{killed_at:06d}" / "pretrained_model" / "model.safetensors")
    assert any(not torch.equal(at_kill[k], v) for k, v in uninterrupted.items())  # the resumed steps trained


RANK_DUMP = Path(__file__).with_name("accelerate_ranks.py")


def test_accelerate_launch_two_cpu_processes_that_hold_the_same_weights(datasets, tmp_path, bin_dir,
                                                                           subprocess_env):
    """How users scale out: `accelerate launch` runs lerobot-train data-parallel (here 2 CPU processes, gloo).
    Each rank writes its own weights after every step (tests/accelerate_ranks.py, lerobot-train's main with its
    step observed); after the last step the two ranks hold the same weights, which are the checkpoint's."""
    out = tmp_path / "run"
    env = {**subprocess_env, "CUDA_VISIBLE_DEVICES": "", "LFP_RANK_WEIGHTS": str(tmp_path / "ranks")}
    train = _train_cmd(bin_dir, "gcbc", datasets / "play", "t/play", out, 10)
    cmd = [str(bin_dir / "accelerate"), "launch", "--multi_gpu", "--num_processes=2", "--num_machines=1",
           "--mixed_precision=no", "--dynamo_backend=no", "--main_process_port=29531", str(RANK_DUMP), *train[1:]]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Effective batch size: 4 x 2 = 8" in proc.stderr + proc.stdout
    assert _last_step(out) == 10
    ranks = [_weights(tmp_path / "ranks" / f"rank{r}.safetensors") for r in (0, 1)]
    saved = _weights(out / "checkpoints" / "last" / "pretrained_model" / "model.safetensors")
    assert ranks[0].keys() == ranks[1].keys() and set(saved) <= set(ranks[0])
    for key, value in ranks[0].items():
        assert torch.equal(value, ranks[1][key]), f"rank 1's {key} differs from rank 0's"
    for key, value in saved.items():
        assert torch.equal(value, ranks[0][key]), f"the checkpoint's {key} differs from the ranks'"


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
