"""Evaluation on the seeded test cases: success comes from the task oracles through LeRobot's own rollout."""

import json
import subprocess

import gymnasium as gym
import numpy as np
import pytest
import torch
from torch import nn

import lerobot_lfp

lerobot_lfp.register()

from lerobot.configs.policies import PreTrainedConfig  # noqa: E402
from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: E402
from lerobot.envs.factory import make_env  # noqa: E402
from lerobot.policies.factory import make_policy, make_pre_post_processors  # noqa: E402
from lerobot.policies.pretrained import PreTrainedPolicy  # noqa: E402
from lerobot.processor import PolicyProcessorPipeline  # noqa: E402
from lerobot.processor.converters import policy_action_to_transition, transition_to_policy_action  # noqa: E402

from lerobot_lfp.envs.configuration_playground import PlaygroundEnvConfig  # noqa: E402
from lerobot_lfp.envs.registration import gym_id  # noqa: E402
from lerobot_lfp.envs.tasks import TASKS  # noqa: E402
from lerobot_lfp.evaluation.retries import GRASP_TASKS, attempts, retry_summary  # noqa: E402
from lerobot_lfp.evaluation.runner import (  # noqa: E402
    LoadedPolicy,
    check_env_matches_policy,
    check_policy_path,
    evaluate,
    load_policy,
    tasks_for,
)
from lerobot_lfp.evaluation.stats import task_report, wilson_interval  # noqa: E402
from lerobot_lfp.lerobot_compat import add_env_task  # noqa: E402
from lerobot_lfp.policies.gcbc.configuration_gcbc import GCBCConfig  # noqa: E402

TINY = dict(state_hidden_dims=[32], state_embedding_dim=16, rnn_hidden_dim=32, rnn_layers=1, device="cpu",
            action_head="mse")
REPLAY_TASKS = ["push_red_button", "open_drawer", "close_sliding"]


def _checkpoint(root, repo: str, out, kind: str = "gcbc", zero_head: bool = False, **overrides):
    """A tiny policy saved the way lerobot-train saves one (policy + processors in one directory)."""
    cfg = PreTrainedConfig.get_choice_class(kind)(**{**TINY, **overrides})
    ds = LeRobotDataset(repo, root=root)
    policy = make_policy(cfg, ds_meta=ds.meta)
    if zero_head:  # normalized action 0 everywhere: the middle of the dataset's action range
        for p in policy.net.head.parameters():
            nn.init.zeros_(p)
    pre, post = make_pre_post_processors(policy.config, dataset_stats=ds.meta.stats)
    for thing in (policy, pre, post):
        thing.save_pretrained(out)
    return out


@pytest.fixture(scope="module")
def state_root(small_play):
    """The shared state-only play (conftest's small_play, repo id t/play)."""
    return small_play


@pytest.fixture(scope="module")
def camera_root(camera_play):
    """The shared play with the static camera (conftest's camera_play, repo id t/play)."""
    return camera_play


@pytest.fixture(scope="module")
def zero_ckpt(state_root, tmp_path_factory):
    return _checkpoint(state_root, "t/play", tmp_path_factory.mktemp("ev") / "zero", zero_head=True)


class ReplayPolicy(PreTrainedPolicy):
    """Replays fixed action sequences, one per env of the batch (the last action is held after the end)."""

    config_class = GCBCConfig
    name = "replay"
    samples_at_run_time = False

    def __init__(self, actions: list[np.ndarray]) -> None:
        super().__init__(GCBCConfig(device="cpu"))
        self.actions = actions
        self.t = 0

    def get_optim_params(self) -> dict:
        return {}

    def forward(self, batch):
        raise NotImplementedError("replays only")

    def predict_action_chunk(self, batch) -> torch.Tensor:
        return self.select_action(batch)[:, None]

    def reset(self) -> None:
        self.t = 0

    def select_action(self, batch) -> torch.Tensor:
        rows = [a[min(self.t, len(a) - 1)] for a in self.actions]
        self.t += 1
        return torch.as_tensor(np.stack(rows), dtype=torch.float32)


def _identity_loaded(policy) -> LoadedPolicy:
    pre = PolicyProcessorPipeline(steps=[])
    post = PolicyProcessorPipeline(steps=[], to_transition=policy_action_to_transition,
                                   to_output=transition_to_policy_action)
    return LoadedPolicy("replay", policy, pre, post)


def _expert_actions(task: str, seed: int) -> np.ndarray:
    env = gym.make(gym_id(task), cameras=(), split="test")
    env.reset(seed=seed)
    actions = env.unwrapped.test_case.expert_actions.copy()
    env.close()
    return actions


def test_replaying_the_experts_actions_succeeds_and_holding_still_does_not():
    env_cfg = PlaygroundEnvConfig(task="all", cameras=[])
    for task in REPLAY_TASKS:
        expert = _expert_actions(task, seed=0)
        ok = evaluate(_identity_loaded(ReplayPolicy([expert])), env_cfg, [task], 1, seed=0, batch_size=1)
        assert ok["report"]["per_task"][task]["success"] == 1.0, task
        still = evaluate(_identity_loaded(ReplayPolicy([expert[:1]])), env_cfg, [task], 1, seed=0, batch_size=1)
        assert still["report"]["per_task"][task]["success"] == 0.0, task
    # Another case's actions from this case's start do not reach this goal.
    wrong = _expert_actions("open_drawer", seed=1)
    r = evaluate(_identity_loaded(ReplayPolicy([wrong])), env_cfg, ["push_red_button"], 1, seed=0, batch_size=1)
    assert r["report"]["per_task"]["push_red_button"]["success"] == 0.0


def test_lerobot_lfp_eval_writes_per_task_success_with_intervals(zero_ckpt, tmp_path, bin_dir, subprocess_env):
    out = tmp_path / "eval"
    cmd = [str(bin_dir / "lerobot-lfp"), "eval", f"--policy.path={zero_ckpt}", "--env.type=playground",
           "--env.task=all", "--env.cameras=[]", "--env.episode_length=40", "--eval.n_episodes=1",
           "--eval.batch_size=1", f"--output_dir={out}", f"--rerun={tmp_path / 'eval.rrd'}"]
    r = subprocess.run(cmd, env=subprocess_env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Running rollout" not in r.stderr  # lerobot-eval's per-step bars stay out of a log file
    info = json.loads((out / "eval_info.json").read_text())
    report = info["report"]
    assert list(report["per_task"]) == list(TASKS)
    assert all(v["episodes"] == 1 and 0 <= v["ci95"][0] <= v["success"] <= v["ci95"][1] <= 1
               for v in report["per_task"].values())
    # A policy whose output is the middle of the action range holds the arm still: no button, door, drawer
    # or block task can be achieved from the test starts.
    for task in ("push_red_button", "open_drawer", "put_in_shelf", "grasp_lift"):
        assert report["per_task"][task]["success"] == 0.0
    assert report["average"]["tasks"] == 18 and report["average"]["episodes"] == 18
    assert len(info["per_task"]) == 18 and info["per_task"][0]["metrics"]["seeds"] == [1000]
    assert "average (18 tasks)" in (out / "eval_tasks.md").read_text()
    assert len(list((out / "videos").rglob("*.mp4"))) == 18
    # --rerun: the first episode of every task, in a file rerun's own reader loads.
    import rerun.dataframe as rdf

    rec = rdf.load_recording(str(tmp_path / "eval.rrd"))
    ends = rec.view(index="frame", contents="events/episode").select().read_all().to_pydict()
    texts = [t[0] for t in ends["/events/episode:TextLog:text"]]
    assert sum("starts" in t for t in texts) == 18 and sum("ends after 40 steps" in t for t in texts) == 18
    assert any(t.endswith("task put_in_shelf") for t in texts)


def test_eval_bad_inputs_give_clear_errors(state_root, camera_root, tmp_path, bin_dir, subprocess_env):
    cam = load_policy(_checkpoint(camera_root, "t/play", tmp_path / "cam"))
    state = load_policy(_checkpoint(state_root, "t/play", tmp_path / "state"))
    with pytest.raises(ValueError, match=r"trained with cameras \['static'\].*state only"):
        check_env_matches_policy(cam.config, PlaygroundEnvConfig(cameras=[]))
    with pytest.raises(ValueError, match="state only"):
        check_env_matches_policy(state.config, PlaygroundEnvConfig(cameras=["static"], image_size=32))
    with pytest.raises(ValueError, match="32 px"):
        check_env_matches_policy(cam.config, PlaygroundEnvConfig(cameras=["static"], image_size=64))
    with pytest.raises(ValueError, match="unknown task 'fly'|'fly'"):
        PlaygroundEnvConfig(task="fly")
    with pytest.raises(ValueError, match="'fly'"):
        tasks_for(state.config, "fly")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        check_policy_path(tmp_path / "nope")
    # The state-only policy refuses camera observations even outside our eval (e.g. stock lerobot-eval).
    batch = {"observation.state": torch.zeros(1, 2, 30), "observation.images.static": torch.zeros(1, 2, 3, 32, 32)}
    state.policy.reset()
    with pytest.raises(ValueError, match="trained on state only"):
        state.policy.select_action(batch)
    # The same errors from the command line, with exit code 2.
    base = [str(bin_dir / "lerobot-lfp"), "eval", "--env.type=playground", "--eval.n_episodes=1",
            "--eval.batch_size=1", f"--output_dir={tmp_path / 'o'}"]
    for args, message in (([f"--policy.path={tmp_path / 'nope'}"], "does not exist"),
                          ([f"--policy.path={tmp_path / 'cam'}", "--env.cameras=[]"], "trained with cameras"),
                          ([f"--policy.path={tmp_path / 'state'}", "--env.task=fly"], "fly")):
        r = subprocess.run(base + args, env=subprocess_env, capture_output=True, text=True, timeout=300)
        assert r.returncode != 0 and message in r.stderr, (args, r.stderr[-2000:])


def test_bc_is_evaluated_on_its_own_task(state_root, tmp_path):
    bc = PreTrainedConfig.get_choice_class("bc")(**TINY, task="open_drawer")
    assert tasks_for(bc, "all") == ["open_drawer"]
    with pytest.raises(ValueError, match="does one task"):
        tasks_for(PreTrainedConfig.get_choice_class("bc")(**TINY), "all")
    with pytest.raises(ValueError, match="'fly'"):
        PreTrainedConfig.get_choice_class("bc")(**TINY, task="fly")
    assert tasks_for(PreTrainedConfig.get_choice_class("mtbc")(**TINY), "all") == list(TASKS)


def test_envs_made_by_lerobot_pass_the_task_name_to_policies():
    envs = make_env(PlaygroundEnvConfig(task="all", cameras=[]), n_envs=2)
    vec = envs["playground"][0]
    obs, _ = vec.reset(seed=[3, 4])
    assert add_env_task(vec, {"x": obs["agent_pos"]})["task"] == [TASKS[3], TASKS[4]]
    vec.close()


def test_checkpoint_paths_and_hub_ids(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "outputs").mkdir()
    with pytest.raises(FileNotFoundError, match="'outputs/missing' does not exist"):
        check_policy_path("outputs/missing")  # a relative run folder, not a Hub repo
    assert check_policy_path("user/lmp_state") == "user/lmp_state"  # left to the Hub
    (tmp_path / "outputs" / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="no config.json"):
        check_policy_path("outputs/empty")


def test_wilson_interval_and_report():
    lo, hi = wilson_interval(0, 10)
    assert lo == pytest.approx(0, abs=1e-12) and hi == pytest.approx(0.2775, abs=1e-3)
    lo, hi = wilson_interval(10, 10)
    assert hi == 1 and lo == pytest.approx(0.7225, abs=1e-3)
    with pytest.raises(ValueError, match="n=0"):
        wilson_interval(0, 0)
    r = task_report({"a": [True, False], "b": [True, True]})
    assert r["average"]["success"] == 0.75 and r["per_task"]["a"]["success"] == 0.5


def test_retry_counting():
    grip = np.zeros((40, 8))
    grip[2:10, 7] = 1  # one closing, held
    assert attempts(grip) == 1
    grip[14, 7] = 1  # a one-step flicker is not an attempt
    grip[20:22, 7] = 0.4  # nor a command below 0.5
    assert attempts(grip) == 1
    grip[25:35, 7] = 1  # a second closing
    assert attempts(grip) == 2
    grip[29, 7] = 0  # a flicker open inside it does not split it
    assert attempts(grip) == 2
    assert set(GRASP_TASKS) <= set(TASKS)
    s = retry_summary([("grasp_lift", grip, True), ("grasp_lift", grip[:12], False), ("open_drawer", grip, True)])
    assert s["grasp_rollouts"] == 2 and s["retried"] == 1 and s["success_after_retry"] == 1.0
