"""A policy folder is data, not code: loading one (a local folder or a Hub id, through `viz rollout`, `eval` or
`hub pull`) refuses any processor step that is not a registered ProcessorStep before importing or calling it.

LeRobot's own loader (0.4.4 and 0.6) imports a step's dotted `class` path and calls it with the step's `config`
before checking its type; the guard lives at the seam (`lerobot_compat.check_processor_steps`), and these tests run
on whichever LeRobot is installed."""

import json
import shutil
import subprocess
from pathlib import Path

import pytest

import lerobot_lfp

lerobot_lfp.register()

from conftest import save_untrained_policy  # noqa: E402

from lerobot_lfp.lerobot_compat import (  # noqa: E402
    UntrustedStepError,
    check_processor_steps,
    processor_step_registry,
)

TINY = dict(
    state_hidden_dims=[32], state_embedding_dim=16, rnn_hidden_dim=32, rnn_layers=1, num_mixtures=3, device="cpu"
)
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def policy(play_root, tmp_path_factory) -> Path:
    return save_untrained_policy("gcbc", play_root, "test/play", tmp_path_factory.mktemp("policy") / "good", **TINY)


def _with_step(good: Path, out: Path, step: dict, config: str = "policy_preprocessor.json") -> Path:
    """A copy of the policy folder with `step` added at the front of one processor config."""
    shutil.copytree(good, out)
    path = out / config
    data = json.loads(path.read_text())
    data["steps"].insert(0, step)
    path.write_text(json.dumps(data))
    return out


def _rollout(bin_dir, env, policy_path, tmp_path, extra_pythonpath: Path | None = None):
    env = dict(env)
    env["PYTHONPATH"] = str(REPO) + (f":{extra_pythonpath}" if extra_pythonpath else "")
    return subprocess.run(
        [
            str(bin_dir / "lerobot-lfp"),
            "viz",
            "rollout",
            f"--policy.path={policy_path}",
            "--task",
            "push_red_button",
            "--max-steps",
            "2",
            "--render-size",
            "0",
            "--save",
            str(tmp_path / "r.rrd"),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_a_folder_lerobot_saved_passes(policy):
    check_processor_steps(str(policy))  # every step LeRobot and lerobot_lfp save is registered
    names = {
        s.get("registry_name")
        for f in ("policy_preprocessor.json", "policy_postprocessor.json")
        for s in json.loads((policy / f).read_text())["steps"]
    }
    assert names <= set(processor_step_registry())


def test_a_command_named_as_a_step_is_never_run(policy, tmp_path, bin_dir, subprocess_env):
    marker = tmp_path / "ran"
    bad = _with_step(
        policy, tmp_path / "popen", {"class": "subprocess.Popen", "config": {"args": ["touch", str(marker)]}}
    )
    proc = _rollout(bin_dir, subprocess_env, bad, tmp_path)
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert not marker.exists()
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "'subprocess.Popen' is not a registered processor step" in lines[0], proc.stderr
    assert not (tmp_path / "r.rrd").exists()


def test_an_unregistered_module_is_never_imported(policy, tmp_path, bin_dir, subprocess_env):
    marker = tmp_path / "imported"
    modules = tmp_path / "modules"
    modules.mkdir()
    (modules / "planted_step.py").write_text(f"open({str(marker)!r}, 'w').close()\nclass Step:\n    pass\n")
    bad = _with_step(
        policy, tmp_path / "planted", {"class": "planted_step.Step", "config": {}}, config="policy_postprocessor.json"
    )
    proc = _rollout(bin_dir, subprocess_env, bad, tmp_path, extra_pythonpath=modules)
    assert proc.returncode == 2 and not marker.exists(), proc.stderr[-3000:]
    assert "'planted_step.Step' is not a registered processor step" in proc.stderr


@pytest.mark.parametrize(
    "step, named",
    [
        ({"registry_name": "no_such_step", "config": {}}, "registry_name 'no_such_step'"),
        ({"class": "os.system", "config": {"command": "true"}}, "class 'os.system'"),
        ({"config": {}}, "class None"),
    ],
)
def test_refused_before_loading(policy, tmp_path, step, named):
    from lerobot_lfp.evaluation.runner import load_policy

    bad = _with_step(policy, tmp_path / "bad", step)
    with pytest.raises(UntrustedStepError, match="step 0 " + named.replace("(", r"\(")):
        load_policy(str(bad), device="cpu")


def test_registered_class_path_without_registry_name_is_allowed(policy, tmp_path):
    """LeRobot may save a step by its dotted path alone; a path that is a registered class is safe to resolve."""
    step_class = processor_step_registry()["lfp_stack_goal"]
    data = json.loads((policy / "policy_preprocessor.json").read_text())
    entries = [s for s in data["steps"] if s.get("registry_name") == "lfp_stack_goal"]
    assert entries, "the gcbc preprocessor has the goal-stacking step"
    check_processor_steps(str(policy))
    for s in entries:
        s.pop("registry_name")
        s["class"] = f"{step_class.__module__}.{step_class.__qualname__}"
    folder = tmp_path / "by_path"
    shutil.copytree(policy, folder)
    (folder / "policy_preprocessor.json").write_text(json.dumps(data))
    check_processor_steps(str(folder))


def _edited_config(good: Path, out: Path, edit) -> Path:
    shutil.copytree(good, out)
    config = json.loads((out / "config.json").read_text())
    edit(config)
    (out / "config.json").write_text(json.dumps(config))
    return out


def _one_line_error(proc) -> str:
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr[-3000:]
    return lines[0]


def test_a_policy_of_other_sizes_names_them(policy, tmp_path, bin_dir, subprocess_env):
    """A policy trained on a 5-d state and a 7-d action, run on the 30-d desk: LeRobot's own error is a 40-line
    `size mismatch for net.head.weight` that names neither size."""

    def smaller(config):
        config["input_features"]["observation.state"]["shape"] = [5]
        config["output_features"]["action"]["shape"] = [7]

    bad = _edited_config(policy, tmp_path / "small", smaller)
    line = _one_line_error(_rollout(bin_dir, subprocess_env, bad, tmp_path))
    desk = json.loads((policy / "config.json").read_text())
    state, action = (
        desk["input_features"]["observation.state"]["shape"][0],
        desk["output_features"]["action"]["shape"][0],
    )
    assert f"observation.state 5 (the desk's: {state})" in line and f"action 7 (the desk's: {action})" in line
    assert not (tmp_path / "r.rrd").exists()


def test_truncated_weights_are_one_line(policy, tmp_path, bin_dir, subprocess_env):
    bad = tmp_path / "truncated"
    shutil.copytree(policy, bad)
    weights = bad / "model.safetensors"
    weights.write_bytes(weights.read_bytes()[: weights.stat().st_size // 2])
    line = _one_line_error(_rollout(bin_dir, subprocess_env, bad, tmp_path))
    assert "model.safetensors cannot be read" in line and str(bad) in line


def test_a_state_file_outside_the_folder_is_refused(policy, tmp_path):
    data = json.loads((policy / "policy_preprocessor.json").read_text())
    step = next(s for s in data["steps"] if s.get("state_file"))
    step["state_file"] = "../elsewhere/stats.safetensors"
    folder = tmp_path / "escape"
    shutil.copytree(policy, folder)
    (folder / "policy_preprocessor.json").write_text(json.dumps(data))
    with pytest.raises(UntrustedStepError, match=r"state_file '\.\./elsewhere/stats\.safetensors' is not a"):
        check_processor_steps(str(folder))


def test_fine_tuning_a_folder_never_runs_its_steps(policy, play_root, tmp_path, bin_dir, subprocess_env):
    """`lerobot-lfp train --policy.path=...` (fine-tuning): lerobot-train would load the folder's processors with
    LeRobot's loader."""
    marker = tmp_path / "ran"
    bad = _with_step(
        policy, tmp_path / "popen", {"class": "subprocess.Popen", "config": {"args": ["touch", str(marker)]}}
    )
    proc = subprocess.run(
        [
            str(bin_dir / "lerobot-lfp"),
            "train",
            f"--policy.path={bad}",
            "--dataset.repo_id=test/play",
            f"--dataset.root={play_root}",
            "--steps=1",
            f"--output_dir={tmp_path / 'run'}",
            "--wandb.enable=false",
        ],
        env={**subprocess_env, "PYTHONPATH": str(REPO)},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2 and not marker.exists(), proc.stderr[-3000:]
    assert "'subprocess.Popen' is not a registered processor step" in proc.stderr.strip().splitlines()[-1]
