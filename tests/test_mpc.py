"""The `mpc` policy type: its config's checks, the goal cost, the CEM planner on a cost with a known minimum, the
ensemble fitted to real play windows (it must beat predicting no change on them), planning with that model toward a
goal, and real lerobot-train / lerobot-eval runs.

Held-out prediction error needs more play than a test can collect (on one minute the networks overfit within 100
steps); it is measured on the study's play by `lerobot-lfp train --policy.type=mpc` (validation.jsonl) instead."""

import json
import subprocess

import pytest
import torch

import lerobot_lfp

lerobot_lfp.register()

from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata  # noqa: E402
from lerobot.policies.factory import make_policy, make_pre_post_processors  # noqa: E402

from lerobot_lfp.cli import main as cli_main  # noqa: E402
from lerobot_lfp.data.windows import InMemoryWindows  # noqa: E402
from lerobot_lfp.envs.scene import STATE_INDEX, STATE_NAMES  # noqa: E402
from lerobot_lfp.policies.mpc.configuration_mpc import MPCConfig  # noqa: E402
from lerobot_lfp.policies.mpc.cost import goal_cost, state_weights  # noqa: E402
from lerobot_lfp.policies.mpc.planner import cem_plan, shift  # noqa: E402

SMALL = {"ensemble_size": 3, "model_hidden_dims": (128, 128), "train_horizon": 5, "horizon": 5,
         "num_samples": 64, "num_elites": 8, "device": "cpu"}


BAD = [("num_elites", 500), ("horizon", 0), ("n_action_steps", 20), ("planner", "mppi"), ("min_std", 0.0),
       ("cost_weights", {"door": -1.0}), ("goal", "image"),
       ("goal", "classifier"), ("goal_classifier_hidden_dim", 0), ("goal_classifier_cost", "prob"),
       ("prior_samples", 0), ("prior_policy_path", "/some/lmp")]


@pytest.mark.parametrize("field,value", BAD)
def test_config_refuses_bad_settings_by_name(field, value):
    with pytest.raises(ValueError, match=field.split("_")[0] if field == "cost_weights" else field):
        MPCConfig(**{field: value})


def test_cost_weights_resolve_by_longest_prefix_and_unknown_names_are_refused():
    w = state_weights(list(STATE_NAMES), {"ee_": 1.0, "ee_x": 2.0, "light_": 5.0})
    assert w[STATE_INDEX["ee_x"]] == 2.0 and w[STATE_INDEX["ee_y"]] == 1.0
    assert w[STATE_INDEX["light_red"]] == 5.0 and w[STATE_INDEX["door"]] == 0.0
    with pytest.raises(ValueError, match="lamp"):
        state_weights(list(STATE_NAMES), {"lamp": 1.0})


def test_goal_cost_averages_members_and_weighs_the_last_step():
    goal = torch.zeros(1, 2)
    predicted = torch.zeros(2, 1, 1, 3, 2)
    predicted[0, 0, 0, -1, 0] = 1.0  # member 0 misses by 1 on the last step, dim 0
    cost = goal_cost(predicted, goal, torch.tensor([2.0, 1.0]), terminal_weight=5.0)
    assert torch.allclose(cost, torch.tensor([[2.0 * 5.0 / 2]]))


def test_cem_finds_the_minimum_of_a_known_cost_inside_the_bounds():
    target = torch.tensor([0.3, -0.5, 0.9, 1.0])  # the last one sits on the bound: it must come back clamped
    target = target.expand(2, 4, 4).clone()
    target[1] *= -1

    def cost(candidates):  # (B, N, H, A) -> (B, N)
        return ((candidates - target[:, None]) ** 2).sum((-1, -2))

    g = torch.Generator().manual_seed(0)
    best, mean = cem_plan(cost, torch.zeros(2, 4, 4), 0.6, iterations=30, samples=256, elites=16, min_std=0.01,
                          generator=g)
    assert (best - target).abs().max() < 0.05 and best.abs().max() <= 1.0
    assert (mean - target).abs().max() < 0.05


def test_cem_first_round_scores_the_given_proposals():
    target = torch.full((1, 3, 2), 0.7)
    proposals = torch.stack([torch.full((3, 2), v) for v in (-0.5, 0.7, 0.1)])[None]  # (1, 3, H, A)
    cost = lambda c: ((c - target[:, None]) ** 2).sum((-1, -2))  # noqa: E731
    best, _ = cem_plan(cost, torch.zeros(1, 3, 2), 0.6, iterations=1, samples=64, elites=2, min_std=0.01,
                       first=proposals)
    torch.testing.assert_close(best, target)  # one round: the best proposal itself, not a Gaussian draw


def test_shift_drops_executed_actions_and_repeats_the_last():
    plan = torch.arange(4.0).view(1, 4, 1)
    assert shift(plan, 1).flatten().tolist() == [1.0, 2.0, 3.0, 3.0]
    assert shift(plan, 0).flatten().tolist() == [0.0, 1.0, 2.0, 3.0]


@pytest.fixture(scope="module")
def fitted(play_root):
    """An mpc trained for 400 steps on real play windows, and a fixed batch of those windows."""
    torch.manual_seed(0)
    meta = LeRobotDatasetMetadata("test/play", root=play_root)
    cfg = MPCConfig(**SMALL)
    policy = make_policy(cfg, ds_meta=meta)
    pre, _ = make_pre_post_processors(policy.config, dataset_stats=meta.stats)
    kw = dict(kappa_low=cfg.kappa_low, kappa_high=cfg.kappa_high, window_frames=cfg.window_frames, image_keys=[])
    train = InMemoryWindows.from_lerobot("test/play", play_root, episodes=[0, 1, 2], seed=0, **kw)
    fixed = pre(train.get_batch(range(256)))
    opt = torch.optim.Adam(policy.parameters(), lr=1e-3)
    policy.train()
    for step in range(400):
        train.set_epoch(step * 64 // len(train))
        loss, _ = policy.forward(pre(train.get_batch([(step * 64 + i) % len(train) for i in range(64)])))
        opt.zero_grad()
        loss.backward()
        opt.step()
    return policy, pre, fixed, meta


def test_fitted_model_beats_predicting_no_change_on_its_play(fitted):
    policy, _, batch, _ = fitted
    m = policy.validation_metrics(batch)
    h = policy.config.train_horizon
    for k in (1, h):
        assert m[f"val_model_error_h{k}"] < 0.5 * m[f"val_no_change_error_h{k}"], m


def test_planner_moves_the_hand_toward_a_goal_that_differs_only_in_the_hand(fitted):
    policy, pre, batch, meta = fitted
    policy.reset()
    raw = batch["observation.ee_pose"][:4, 0]  # four start poses of play
    mean = torch.as_tensor(meta.stats["observation.state"]["mean"], dtype=torch.float32)
    std = torch.as_tensor(meta.stats["observation.state"]["std"], dtype=torch.float32)
    state = batch["observation.state"][:4, 0]
    goal = state.clone()
    offset = torch.tensor([0.08, -0.08, 0.05])
    goal[:, :3] = ((raw[:, :3] + offset) - mean[:3]) / std[:3]
    policy.generator = torch.Generator().manual_seed(0)
    policy.config.num_iterations, policy.config.num_samples = 6, 256  # a thorough search: the model is what is tested
    batch = {"observation.state": torch.stack([state, goal], 1), "observation.ee_pose": torch.stack([raw, raw], 1)}
    chunk = policy.predict_action_chunk(batch)  # (4, horizon, 8): where the plan takes the hand
    move = chunk[:, -1, :3] - raw[:, :3]
    cos = torch.nn.functional.cosine_similarity(move, offset.expand_as(move), dim=-1)
    assert chunk.shape == (4, policy.config.horizon, 8) and (cos > 0.7).all(), (move, cos)
    policy.reset()
    action = policy.select_action(batch)
    assert action.shape == (4, 8)
    from lerobot_lfp.envs.controller import ACTION_HIGH, ACTION_LOW

    assert (action >= torch.as_tensor(ACTION_LOW)).all() and (action <= torch.as_tensor(ACTION_HIGH)).all()


def test_lerobot_train_then_lerobot_eval_on_the_playground(play_root, tmp_path, bin_dir, subprocess_env):
    from conftest import eval_videos

    out = tmp_path / "run"
    small = [f"--policy.{k}={list(v) if isinstance(v, tuple) else v}" for k, v in SMALL.items()]
    train = [str(bin_dir / "lerobot-train"), "--policy.type=mpc", "--dataset.repo_id=test/play",
             f"--dataset.root={play_root}", "--steps=20", "--batch_size=8", "--num_workers=0", "--save_freq=20",
             f"--output_dir={out}", "--wandb.enable=false", *small]
    proc = subprocess.run(train, capture_output=True, text=True, env=subprocess_env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    model = out / "checkpoints" / "last" / "pretrained_model"
    assert json.loads((model / "config.json").read_text())["type"] == "mpc"
    ev = [str(bin_dir / "lerobot-eval"), f"--policy.path={model}", "--env.type=playground",
          "--env.task=push_red_button", "--env.cameras=[]", "--env.episode_length=8", "--eval.n_episodes=1",
          "--eval.batch_size=1", f"--output_dir={tmp_path / 'eval'}"]
    proc = subprocess.run(ev, capture_output=True, text=True, env=subprocess_env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 1
    assert eval_videos(tmp_path / "eval") == [8]  # the planner acted on each of the episode's 8 steps
    # Goals from examples: classifiers fitted from one expert example per task, then the same stock lerobot-eval.
    goals = tmp_path / "classifier"
    fit = [str(bin_dir / "lerobot-lfp"), "goal-classifiers", f"--policy-path={model}", f"--output-dir={goals}",
           "--examples=1", "--steps=50"]
    proc = subprocess.run(fit, capture_output=True, text=True, env=subprocess_env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "fitted 18 goal classifiers from 1 examples each" in proc.stdout
    saved = json.loads((goals / "config.json").read_text())
    assert saved["goal"] == "classifier" and "push_red_button" in saved["goal_tasks"]
    ev[1] = f"--policy.path={goals}"
    ev[-1] = f"--output_dir={tmp_path / 'eval_classifier'}"
    proc = subprocess.run(ev, capture_output=True, text=True, env=subprocess_env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert json.loads((tmp_path / "eval_classifier" / "eval_info.json").read_text())["overall"]["n_episodes"] == 1
    assert eval_videos(tmp_path / "eval_classifier") == [8]
    # The collect-refit loop: one round of planning on a train-split case, appended, refitted, scored again.
    refit = [str(bin_dir / "lerobot-lfp"), "mpc-refit", f"--policy-path={model}", f"--output-dir={tmp_path / 'refit'}",
             "--rounds=1", "--tasks=push_red_button", "--collect-cases=1", "--val-cases=1", "--refit-steps=5",
             "--batch-size=8"]
    proc = subprocess.run(refit, capture_output=True, text=True, env=subprocess_env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    rounds = [json.loads(line) for line in (tmp_path / "refit" / "rounds.jsonl").read_text().splitlines()]
    assert [r["round"] for r in rounds] == [0, 1] and rounds[1]["collected_frames"] > 10
    from safetensors.torch import load_file

    before = load_file(str(model / "model.safetensors"))
    after = load_file(str(tmp_path / "refit" / "pretrained_model" / "model.safetensors"))
    assert not torch.equal(before["model.out.weight"], after["model.out.weight"])  # refitted


def test_rollout_windows_are_consecutive_frames_of_one_episode_keyed_like_play():
    import numpy as np

    from lerobot_lfp.policies.mpc.refit import rollout_windows

    episodes = [(np.arange(20, dtype=np.float32)[:, None].repeat(3, 1), np.arange(20, dtype=np.float32)[:, None]
                 .repeat(8, 1) + 100), (np.zeros((3, 3), np.float32), np.zeros((3, 8), np.float32))]
    like = {"observation.state": torch.zeros(4, 6, 3), "action": torch.zeros(4, 6, 8), "task": ["play"] * 4}
    out = rollout_windows(episodes, 6, 4, np.random.default_rng(0), like)
    s, a = out["observation.state"], out["action"]
    assert s.shape == (4, 6, 3) and a.shape == (4, 6, 8) and not out["action_is_pad"].any()
    assert (s[:, 1:, 0] - s[:, :-1, 0] == 1).all() and (a[..., 0] - s[..., 0] == 100).all()  # the 3-frame one never
    with pytest.raises(ValueError, match="no collected episode has 30 frames"):
        rollout_windows(episodes, 30, 4, np.random.default_rng(0), like)


def test_a_saved_policy_takes_new_cost_weights(fitted, tmp_path):
    from lerobot.configs.policies import PreTrainedConfig

    from lerobot_lfp.policies.mpc.modeling_mpc import MPCPolicy

    policy = fitted[0]
    policy.save_pretrained(tmp_path)
    cfg = PreTrainedConfig.from_pretrained(tmp_path)
    assert cfg.state_names == list(STATE_NAMES)
    cfg.cost_weights = {"door": 7.0}
    loaded = MPCPolicy.from_pretrained(tmp_path, config=cfg)
    assert loaded.cost_weight[STATE_INDEX["door"]] == 7.0 and loaded.cost_weight[STATE_INDEX["ee_x"]] == 0.0
    torch.testing.assert_close(loaded.model.change_scale, policy.model.change_scale)
    torch.testing.assert_close(loaded.model.out.weight, policy.model.out.weight)


# ----- goals from a few examples (goal=classifier) -------------------------------------------------------------
def _toy_examples(n: int = 5, d: int = 4, seed: int = 0):
    """Task k of 2 is done when state dim k rose by 2 from the start; play pairs change every dim a little."""
    g = torch.Generator().manual_seed(seed)
    starts = torch.randn(2, n, d, generator=g)
    goals = starts.clone()
    goals[0, :, 0] += 2.0
    goals[1, :, 1] += 2.0
    play_a = torch.randn(4000, d, generator=g)
    play_b = play_a + 0.3 * torch.randn(4000, d, generator=g)
    return starts, goals, play_a, play_b


def test_goal_classifiers_learn_each_task_from_five_examples_and_generalise():
    from lerobot_lfp.policies.mpc.goal_classifier import GoalClassifiers, classifier_cost, fit_goal_classifiers

    torch.manual_seed(0)
    starts, goals, play_a, play_b = _toy_examples()
    clf = GoalClassifiers(2, 4, 32)
    report = fit_goal_classifiers(clf, starts, goals, play_a, play_b, steps=400, noise_std=0.2)
    assert report["examples_recognised_0"] == report["examples_recognised_1"] == 1.0
    fresh = torch.randn(50, 4, generator=torch.Generator().manual_seed(9))  # starts never seen
    done0, done1 = fresh.clone(), fresh.clone()
    done0[:, 0] += 2.0
    done1[:, 1] += 2.0
    both = torch.stack([fresh, fresh])
    with torch.no_grad():
        on0 = clf(both, torch.stack([done0, done0]))  # (2 tasks, 50): each task's verdict on "dim 0 rose"
        on1 = clf(both, torch.stack([done1, done1]))
        still = clf(both, both)
    assert (on0[0] > on0[1]).float().mean() > 0.9 and (on1[1] > on1[0]).float().mean() > 0.9
    assert (on0[0] > still[0]).float().mean() > 0.9
    # One row per env with its own task gives what that task's network says.
    task = torch.tensor([0, 1, 1])
    states = torch.stack([done0[:3], done1[:3]], 1)  # (3, 2 candidates, 4)
    with torch.no_grad():
        rows = clf.task_logits(task, fresh[:3], states)
        want = torch.stack([clf(both[:, :3], torch.stack([states[:, j]] * 2))[task, torch.arange(3)]
                            for j in range(2)], 1)
    torch.testing.assert_close(rows, want)
    logits = torch.tensor([[[[-3.0, 0.0], [3.0, 3.0]]]])  # (E=1, B=1, N=2, H=2)
    cost = classifier_cost(logits, terminal_weight=2.0)
    assert cost.shape == (1, 2) and cost[0, 1] < cost[0, 0]
    capped = classifier_cost(torch.tensor([[[[9.0], [5.0], [-20.0]]]]), terminal_weight=1.0, how="logit")
    torch.testing.assert_close(capped, torch.tensor([[-5.0, -5.0, 20.0]]))
    with pytest.raises(ValueError, match="classifier cost 'prob' is not one of"):
        classifier_cost(logits, 1.0, how="prob")
    with pytest.raises(ValueError, match="need examples for 2 tasks"):
        fit_goal_classifiers(clf, starts[:1], goals[:1], play_a, play_b, steps=1)


def test_planner_with_a_classifier_goal_moves_the_hand_where_the_examples_have_it(fitted, tmp_path):
    """Examples of "the hand moved by +8 cm in x and -8 cm in y": the plan heads that way, with no goal state."""
    from lerobot_lfp.policies.mpc.goal_classifier import GoalClassifiers, fit_goal_classifiers
    from lerobot_lfp.policies.mpc.modeling_mpc import MPCPolicy

    policy, _, batch, meta = fitted
    std = torch.as_tensor(meta.stats["observation.state"]["std"], dtype=torch.float32)
    offset = torch.tensor([0.08, -0.08, 0.0])
    state, raw = batch["observation.state"][:, 0], batch["observation.ee_pose"][:, 0]
    starts = state[None, :20].clone()
    goals = starts.clone()
    goals[..., :3] += offset / std[:3]
    later = batch["observation.state"][:, -1]
    torch.manual_seed(0)
    clf = GoalClassifiers(1, policy.config.state_dim, 64)
    clf.used.copy_((policy.cost_weight > 0).float())
    fit_goal_classifiers(clf, starts, goals, state, later, steps=300)
    policy.config.goal, policy.config.goal_tasks = "classifier", ["reach"]
    try:
        policy.attach_goal_classifiers(clf)
        policy.generator = torch.Generator().manual_seed(0)
        policy.config.num_iterations, policy.config.num_samples = 6, 256
        rows = slice(30, 34)  # starts the classifier never saw
        obs = {"observation.state": torch.stack([state[rows], state[rows]], 1),  # the goal slot: ignored
               "observation.ee_pose": torch.stack([raw[rows], raw[rows]], 1), "task": ["reach"] * 4}
        moves = []
        for _ in range(3):  # three planning steps, each executed as if the hand got there
            action = policy.select_action(obs)
            moves.append(action[:, :3] - raw[rows, :3])
        total = torch.stack(moves).mean(0)
        cos = torch.nn.functional.cosine_similarity(total, offset.expand_as(total), dim=-1)
        assert (cos > 0.5).all(), (total, cos)
        with pytest.raises(ValueError, match=r"no goal classifier for task\(s\) \['open_drawer'\]"):
            policy.reset()
            policy.select_action({**obs, "task": ["open_drawer"] * 4})
        policy.save_pretrained(tmp_path)
        loaded = MPCPolicy.from_pretrained(tmp_path)
        assert loaded.config.goal == "classifier" and loaded.config.goal_tasks == ["reach"]
        torch.testing.assert_close(loaded.goal_classifiers.out.weight, clf.out.weight)
        torch.testing.assert_close(loaded.goal_classifiers.used, clf.used)
    finally:
        policy.config.goal, policy.config.goal_tasks, policy.goal_classifiers = "state", None, None
        policy.config.num_iterations, policy.config.num_samples = SMALL.get("num_iterations", 3), SMALL["num_samples"]
        policy.reset()


# ----- LMP's plan proposal as the planner's prior (lerobot-lfp mpc-prior) ---------------------------------------
def test_plan_prior_candidates_replay_the_lmp_chunks(fitted, play_root, tmp_path, capsys):
    """The first round's candidates are the prior lmp's own chunks: composed back into commands they give the lmp's
    positions and gripper; the saved policy loads its prior again and acts inside the bounds."""
    from conftest import save_untrained_policy
    from lerobot.configs.policies import PreTrainedConfig

    from lerobot_lfp.envs.controller import ACTION_HIGH, ACTION_LOW
    from lerobot_lfp.policies.mpc.modeling_mpc import MPCPolicy
    from lerobot_lfp.policies.mpc.plan_prior import check_prior_config

    policy, pre, batch, meta = fitted
    mpc_dir = tmp_path / "mpc"
    _, post = make_pre_post_processors(policy.config, dataset_stats=meta.stats)
    for thing in (policy, pre, post):
        thing.save_pretrained(mpc_dir)
    torch.manual_seed(0)
    # reach-scaled targets: an untrained lmp's standardised offsets (scale 1 before any training) run to metres
    lmp_dir = save_untrained_policy("lmp", play_root, "test/play", tmp_path / "lmp", device="cpu",
                                    relative_targets="reach")
    gcbc_cfg = PreTrainedConfig.get_choice_class("gcbc")()
    with pytest.raises(ValueError, match="must be an lmp"):
        check_prior_config(gcbc_cfg, policy.config.state_dim, "gcbc_dir")
    out = tmp_path / "with_prior"  # `lerobot-lfp mpc-prior`, in process
    assert cli_main(["mpc-prior", "--policy-path", str(mpc_dir), "--prior-path", str(lmp_dir), "--output-dir",
                     str(out), "--samples", "8"]) == 0
    assert f"wrote {out}: mpc planning from {lmp_dir}'s plan proposal" in capsys.readouterr().out
    cfg = PreTrainedConfig.from_pretrained(out)
    assert cfg.prior_policy_path == str(lmp_dir.resolve())
    assert cfg.prior_samples == 8 and cfg.prior_state_scale == pytest.approx([1.0] * cfg.state_dim)
    loaded = MPCPolicy.from_pretrained(out)
    assert loaded.prior is not None and not any(k.startswith("prior") for k in loaded.state_dict())

    state, raw = batch["observation.state"][:3, 0], batch["observation.ee_pose"][:3, 0]
    goal = batch["observation.state"][:3, -1]
    loaded.generator = torch.Generator().manual_seed(3)
    planned = loaded._prior_candidates(state, goal, raw)  # (3, 8, horizon, 5)
    chunks = loaded.prior.sample_chunks(state, goal, raw, 8, torch.Generator().manual_seed(3))
    h = loaded.config.horizon
    assert planned.shape == (3, 8, h, 5)
    pose = raw[:, None].expand(-1, 8, -1).reshape(24, 7)
    for j in range(h):  # compose the planned offsets back, as predict_action_chunk does
        command = loaded._command(planned[:, :, j].reshape(24, 5), pose)
        want = chunks[:, :, j].reshape(24, 8)
        torch.testing.assert_close(command[:, :3], want[:, :3], atol=1e-4, rtol=0)
        assert torch.equal(command[:, 7] > 0.5, want[:, 7] > 0.5)
        pose = command[:, :7]

    loaded.reset()
    obs = {"observation.state": torch.stack([state, goal], 1), "observation.ee_pose": torch.stack([raw, raw], 1)}
    action = loaded.select_action(obs)
    assert action.shape == (3, 8)
    assert (action >= torch.as_tensor(ACTION_LOW)).all() and (action <= torch.as_tensor(ACTION_HIGH)).all()


def test_mpc_prior_and_goal_classifiers_refuse_bad_input_by_name(fitted, play_root, tmp_path, capsys):
    """`lerobot-lfp mpc-prior` and `goal-classifiers` on the wrong policies, a missing folder, no examples and no
    dataset: exit status 2 and a message naming the value, nothing written."""
    from conftest import save_untrained_policy

    policy, pre, _, meta = fitted
    mpc_dir = tmp_path / "mpc"  # saved by hand: no train_config.json naming its dataset
    _, post = make_pre_post_processors(policy.config, dataset_stats=meta.stats)
    for thing in (policy, pre, post):
        thing.save_pretrained(mpc_dir)
    gcbc_dir = save_untrained_policy("gcbc", play_root, "test/play", tmp_path / "gcbc", device="cpu")
    out = tmp_path / "out"

    def refused(*args: str) -> str:
        assert cli_main(list(args)) == 2
        assert not out.exists()
        return capsys.readouterr().err

    prior = ["mpc-prior", "--output-dir", str(out)]
    assert f"a plan prior is for mpc policies; {gcbc_dir} is a 'gcbc' policy" in refused(
        *prior, "--policy-path", str(gcbc_dir), "--prior-path", str(gcbc_dir))
    assert f"the planner's prior must be an lmp policy (its plan proposal); {gcbc_dir} is a 'gcbc' policy" in refused(
        *prior, "--policy-path", str(mpc_dir), "--prior-path", str(gcbc_dir))
    assert "policy checkpoint '/no/lmp' does not exist" in refused(
        *prior, "--policy-path", str(mpc_dir), "--prior-path", "/no/lmp")
    goals = ["goal-classifiers", "--output-dir", str(out)]
    assert f"goal classifiers are for mpc policies; {gcbc_dir} is a 'gcbc' policy" in refused(
        *goals, "--policy-path", str(gcbc_dir))
    assert "need at least 1 example per task, got 0" in refused(
        *goals, "--policy-path", str(mpc_dir), "--examples", "0")
    assert "has no train_config.json naming its dataset: name the play dataset with --dataset-root" in refused(
        *goals, "--policy-path", str(mpc_dir), "--examples", "1")
