"""The README's quick start runs as written: its block is read from README.md itself and run in an empty folder,
at a small size (less play, fewer steps and episodes), so a README command that breaks fails here."""

import re
import subprocess
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"

# (the README's text, the small size run here): each must occur exactly once, so the test notices an edit.
SMALL = [
    ("--minutes 60", "--minutes 1 --episode-minutes 0.5"),
    ("--steps=3000", "--steps=20"),
    ("--eval.n_episodes=2 --eval.batch_size=2", "--eval.n_episodes=1 --eval.batch_size=1"),
]


def quick_start() -> str:
    text = README.read_text()
    m = re.search(r"<!-- quickstart:start -->\n```bash\n(.*?)```\n<!-- quickstart:end -->", text, re.S)
    assert m, "README.md has no ```bash block between <!-- quickstart:start --> and <!-- quickstart:end -->"
    return m.group(1)


def small(script: str) -> str:
    for big, little in SMALL:
        assert script.count(big) == 1, f"the quick start should contain {big!r} once"
        script = script.replace(big, little)
    return script


def test_quick_start_block_is_plain_commands():
    lines = [ln for ln in quick_start().splitlines() if ln.strip()]
    assert lines and all(ln.startswith(("lerobot-lfp ", "  --")) for ln in lines), lines


@pytest.mark.e2e
@pytest.mark.slow
def test_readme_quick_start_runs(tmp_path, bin_dir, subprocess_env):
    env = dict(subprocess_env, OMP_NUM_THREADS="1")
    done = subprocess.run(["bash", "-euo", "pipefail", "-c", small(quick_start())], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=1800)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-4000:]
    model = tmp_path / "outputs/lmp/checkpoints/last/pretrained_model"
    assert (model / "config.json").is_file() and (model / "model.safetensors").is_file()
    tasks = (tmp_path / "outputs/eval/lmp/eval_tasks.md").read_text()
    assert "push_red_button" in tasks and "sweep_right" in tasks
    assert (tmp_path / "outputs/viz/push_red_button.rrd").stat().st_size > 0
    assert "push_red_button seed 0:" in done.stdout
