"""Data and checkpoints cross between the two LeRobots: written or trained under 0.4.4 (this venv) and read,
trained on or evaluated under 0.6.x (the Debian 13 root of `.ci/lerobot-0.6.sh`), and the reverse; and each
checkpoint, given the same observations under both, takes the same actions (tests/cross_version_actions.py).

Runs with LFP_CROSS_VERSION=1 only (`make test-cross-version`, which `.ci/run` runs after the 0.6 suite), and then a
missing root fails it rather than skipping it; the two suites skip it (inside the 0.6 root it cannot run).
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
RUNNER = REPO / ".ci" / "lerobot-0.6.sh"
WANTED = os.environ.get("LFP_CROSS_VERSION") == "1"


pytestmark = [
    pytest.mark.slow,
    pytest.mark.e2e,
    pytest.mark.skipif(sys.version_info >= (3, 12), reason="runs from the 0.4.4 side (Python 3.11)"),
    pytest.mark.skipif(not WANTED, reason="the cross-version test: `make test-cross-version` (LFP_CROSS_VERSION=1)"),
]

TRAIN = ["--policy.type=gcbc", "--policy.device=cpu", "--policy.push_to_hub=false", "--steps=20", "--batch_size=4",
         "--num_workers=0", "--save_freq=20", "--log_freq=10", "--wandb.enable=false", "--dataset.video_backend=pyav"]


def _collect(root: str, seed: int) -> list[str]:
    return ["lerobot-lfp", "collect", "play", "--minutes", "0.5", "--episode-minutes", "0.25", "--seed", str(seed),
            "--image-size", "32", "--workers", "1", "--no-progress", "--root", root,
            "--repo-id", "t/xv"]


def _train(root: str, out: str) -> list[str]:
    return ["lerobot-train", "--dataset.repo_id=t/xv", f"--dataset.root={root}", f"--output_dir={out}", *TRAIN]


def _eval(checkpoint: str, out: str) -> list[str]:
    return ["lerobot-eval", f"--policy.path={checkpoint}/checkpoints/last/pretrained_model", "--env.type=playground",
            "--env.task=open_drawer", "--env.image_size=32", "--env.episode_length=20",
            "--eval.n_episodes=2", "--eval.batch_size=2", f"--output_dir={out}", "--policy.device=cpu"]


def _on_044(cmd: list[str], env: dict, bin_dir: Path) -> None:
    proc = subprocess.run([str(bin_dir / cmd[0]), *cmd[1:]], cwd=REPO, env=env, capture_output=True, text=True,
                          timeout=900)
    assert proc.returncode == 0, f"0.4.4: {' '.join(cmd)}\n{proc.stderr[-3000:]}"


def _on_06(cmd: list[str]) -> None:
    proc = subprocess.run([str(RUNNER), *cmd], cwd=REPO, capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, f"0.6: {' '.join(cmd)}\n{proc.stdout[-1500:]}\n{proc.stderr[-3000:]}"


def _episodes(out: Path) -> int:
    info = json.loads((out / "eval_info.json").read_text())
    return int(info["overall"]["n_episodes"])


def _actions(checkpoint: str, out: str) -> list[str]:
    return ["python", "tests/cross_version_actions.py", f"{checkpoint}/checkpoints/last/pretrained_model", out]


def _same_actions(base: Path, name: str) -> None:
    """The two LeRobots' actions of one checkpoint from the same start, within float32 rounding."""
    import numpy as np

    old, new = (json.loads((base / f"actions_{name}_{v}.json").read_text()) for v in ("044", "06"))
    assert old["lerobot"].startswith("0.4") and new["lerobot"].startswith("0.6"), (old["lerobot"], new["lerobot"])
    a, b = np.asarray(old["actions"]), np.asarray(new["actions"])
    assert a.shape == b.shape == (5, 8)
    np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-5, err_msg=f"{name}: actions differ across LeRobots")


def test_datasets_and_checkpoints_cross_between_lerobot_044_and_06(bin_dir, subprocess_env):
    if not RUNNER.exists() or os.geteuid() != 0:
        pytest.fail("needs .ci/lerobot-0.6.sh and root (debootstrap, chroot, mount)")
    base = REPO / "outputs" / "cross_version"  # inside the tree: the 0.6 root sees it at /src
    shutil.rmtree(base, ignore_errors=True)
    rel = base.relative_to(REPO)
    try:
        _on_044(_collect(f"{rel}/play_044", 3), subprocess_env, bin_dir)
        _on_06(_collect(f"{rel}/play_06", 4))
        _on_044(_train(f"{rel}/play_06", f"{rel}/gcbc_044_on_06"), subprocess_env, bin_dir)
        _on_06(_train(f"{rel}/play_044", f"{rel}/gcbc_06_on_044"))
        _on_06(_eval(f"{rel}/gcbc_044_on_06", f"{rel}/eval_06_of_044"))
        _on_044(_eval(f"{rel}/gcbc_06_on_044", f"{rel}/eval_044_of_06"), subprocess_env, bin_dir)
        assert _episodes(base / "eval_06_of_044") == 2  # each LeRobot evaluates the other's checkpoint
        assert _episodes(base / "eval_044_of_06") == 2
        # The same checkpoint, the same observations, both LeRobots: the same actions.
        for name in ("gcbc_044_on_06", "gcbc_06_on_044"):
            _on_044(_actions(f"{rel}/{name}", f"{rel}/actions_{name}_044.json"), subprocess_env, bin_dir)
            _on_06(_actions(f"{rel}/{name}", f"{rel}/actions_{name}_06.json"))
            _same_actions(base, name)
    finally:
        shutil.rmtree(base, ignore_errors=True)
