"""A learning check, not a timed test: a small bc trained briefly on one task's demos must solve some cases.

A change that breaks learning (the action coding, the gripper head, the windows, the processors) drops this to
zero; the floor is far below what the seeded run reaches, so the check does not flake on noise.
"""

import subprocess

import pytest

import lerobot_lfp

lerobot_lfp.register()

from lerobot_lfp.data.collect import collect, demo_specs  # noqa: E402
from lerobot_lfp.envs.configuration_playground import PlaygroundEnvConfig  # noqa: E402
from lerobot_lfp.evaluation.runner import evaluate, load_policy  # noqa: E402
from lerobot_lfp.lerobot_compat import eval_freq_arg  # noqa: E402

TASK = "push_red_button"
CASES = 6
FLOOR = 3  # of CASES validation cases; the same recipe in benchmarks/recipe_trials.py solved 6/6


@pytest.mark.slow
def test_small_bc_trained_briefly_clears_a_floor(tmp_path, bin_dir, subprocess_env):
    root = tmp_path / "demos"
    collect(demo_specs([TASK], 50, seed=0, cameras=(), image_size=32), root, "t/learn", workers=2, progress=False)
    out = tmp_path / "run"
    cmd = [str(bin_dir / "lerobot-lfp"), "train", "--policy.type=bc", f"--policy.task={TASK}", "--policy.device=cpu",
           "--policy.push_to_hub=false", "--dataset.repo_id=t/learn",
           f"--dataset.root={root}", "--dataset.video_backend=pyav", f"--output_dir={out}", "--steps=1000",
           "--batch_size=64", "--save_freq=1000", eval_freq_arg(0), "--log_freq=500", "--num_workers=0", "--seed=0",
           "--wandb.enable=false", "--lfp.holdout=0"]
    env = {**subprocess_env, "OMP_NUM_THREADS": "1"}  # a small GRU: one thread beats two fighting over 2 cores
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    loaded = load_policy(out / "checkpoints" / "last" / "pretrained_model", device="cpu")
    env_cfg = PlaygroundEnvConfig(task=TASK, cameras=[], split="val")
    result = evaluate(loaded, env_cfg, [TASK], CASES, seed=0, batch_size=CASES)
    successes = result["report"]["per_task"][TASK]["successes"]
    assert successes >= FLOOR, f"bc solved {successes}/{CASES} validation cases of {TASK} (floor {FLOOR})"
