"""The four policy types on real play / demo datasets: losses, masking, overfitting, save/load, bad input."""

import json

import numpy as np
import pytest
import torch

import lerobot_lfp

lerobot_lfp.register()

from lerobot.configs.policies import PreTrainedConfig  # noqa: E402
from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: E402
from lerobot.policies.factory import make_policy, make_pre_post_processors  # noqa: E402

from lerobot_lfp.policies.common.modeling_lfp import diagonal_gaussian_kl  # noqa: E402

TINY = dict(state_hidden_dims=[32], state_embedding_dim=16, rnn_hidden_dim=32, rnn_layers=1, num_mixtures=3,
            device="cpu")


@pytest.fixture(scope="module")
def play_root(small_play):
    """This module's play: the shared half minute (conftest's small_play), not conftest's minute of play_root."""
    return small_play


@pytest.fixture(scope="module")
def demo_root(small_demos):
    return small_demos


def _policy(kind: str, root, repo_id: str, **overrides):
    cfg = PreTrainedConfig.get_choice_class(kind)(**{**TINY, **overrides})
    ds = LeRobotDataset(repo_id, root=root)
    policy = make_policy(cfg, ds_meta=ds.meta)
    return policy, ds


def _windows(ds, cfg, n: int, seed: int = 0):
    """n windows of window_frames (kappa_high + 1) frames, as LeRobot's delta indices load them."""
    from lerobot.datasets.factory import resolve_delta_timestamps

    windowed = LeRobotDataset(ds.repo_id, root=ds.root, delta_timestamps=resolve_delta_timestamps(cfg, ds.meta))
    starts = np.random.default_rng(seed).integers(0, ds.meta.episodes["length"][0] - cfg.window_frames, n)
    items = [windowed[int(s)] for s in starts]
    batch = {k: torch.stack([it[k] for it in items]) for k in items[0] if isinstance(items[0][k], torch.Tensor)}
    batch["task"] = [it["task"] for it in items]
    return batch


def _normalized(policy, ds, batch):
    pre, _ = make_pre_post_processors(policy.config, dataset_stats=ds.meta.stats)
    return pre(batch)


def _chunk_for_goal(policy, pre, ds, goal):
    """The run-time action chunk from frame 5 of the dataset towards `goal` (1, D), the policy reset and torch
    seeded alike for every call, so two goals' chunks differ only by the goal."""
    policy.reset()
    obs = {"observation.state": ds[5]["observation.state"][None], "task": ["play"],
           "observation.robot_state": {"goal_state": goal}}
    torch.manual_seed(1)
    return policy.predict_action_chunk(pre(obs))


def test_kl_matches_torch_distributions():
    torch.manual_seed(0)
    mu_q, mu_p = torch.randn(5, 7), torch.randn(5, 7)
    ls_q, ls_p = torch.randn(5, 7) * 0.3, torch.randn(5, 7) * 0.3
    q = torch.distributions.Normal(mu_q, ls_q.exp())
    p = torch.distributions.Normal(mu_p, ls_p.exp())
    expected = torch.distributions.kl_divergence(q, p).sum(-1)
    torch.testing.assert_close(diagonal_gaussian_kl(mu_q, ls_q, mu_p, ls_p), expected)


@pytest.mark.parametrize("kind", ["lmp", "gcbc"])
def test_masked_loss_ignores_padding_and_steps_past_kappa(kind, play_root):
    # every step up to the goal is trained, on windows of up to 32 frames
    policy, ds = _policy(kind, play_root, "t/play", min_goal_offset=0, kappa_high=32, loss_steps=0,
                         loss_step_position="uniform")
    batch = _normalized(policy, ds, _windows(ds, policy.config, 4))
    kappa = torch.tensor([16, 20, 25, 32])
    batch["action_is_pad"] = torch.arange(33)[None, :] >= kappa[:, None]  # a sampler's cut windows
    torch.manual_seed(3)
    loss, _ = policy.forward(batch)
    changed = {k: (v.clone() if isinstance(v, torch.Tensor) else v) for k, v in batch.items()}
    for i, k in enumerate(kappa.tolist()):
        changed["action"][i, k:] = torch.rand_like(changed["action"][i, k:]) * 2 - 1
        changed["observation.state"][i, k:] += 5.0
    torch.manual_seed(3)
    loss_changed, info = policy.forward(changed)
    torch.testing.assert_close(loss, loss_changed)
    assert info["kappa_mean"] == pytest.approx(kappa.float().mean().item())
    changed["action"][0, 10] += 0.5  # inside the window: must matter
    torch.manual_seed(3)
    assert not torch.allclose(policy.forward(changed)[0], loss)


def test_min_goal_offset_leaves_the_steps_next_to_the_goal_out_of_the_loss(play_root):
    policy, ds = _policy("gcbc", play_root, "t/play", policy_network="mlp",
                         loss_step_position="uniform", kappa_low=11, min_goal_offset=10, chunk_size=1,
                         n_action_steps=1, kappa_high=32, loss_steps=0)
    batch = _normalized(policy, ds, _windows(ds, policy.config, 2))
    kappa = torch.tensor([16, 30])
    batch["action_is_pad"] = torch.arange(33)[None, :] >= kappa[:, None]
    loss, _ = policy.forward(batch)
    changed = {k: (v.clone() if isinstance(v, torch.Tensor) else v) for k, v in batch.items()}
    changed["action"][0, 6:16] += 0.3  # within 10 steps of the goal frame 15
    changed["action"][1, 20:30] += 0.3
    torch.testing.assert_close(policy.forward(changed)[0], loss)
    changed["action"][1, 19] += 0.3  # 10 steps before the goal frame 29: trained
    assert not torch.allclose(policy.forward(changed)[0], loss)
    with pytest.raises(ValueError, match="need 0 <= min_goal_offset < kappa_low, got min_goal_offset=17, kappa_low=17"):
        PreTrainedConfig.get_choice_class("lmp")(min_goal_offset=17)


@pytest.mark.parametrize("kind", ["lmp", "gcbc", "bc"])
def test_kappa_drawn_by_the_sampler_reaches_forward_through_the_real_preprocessor(kind, play_root):
    """InMemoryWindows draws kappa; LeRobot's preprocessor drops `window_length`, `action_is_pad` carries it."""
    from lerobot_lfp.data.windows import InMemoryWindows

    policy, ds = _policy(kind, play_root, "t/play", kappa_low=4, kappa_high=24, min_goal_offset=0)
    cfg = policy.config
    windows = InMemoryWindows.from_lerobot("t/play", play_root, kappa_low=cfg.kappa_low, kappa_high=cfg.kappa_high,
                                           window_frames=cfg.window_frames)
    raw = windows.sample_batch(256, torch.Generator().manual_seed(0))
    batch = _normalized(policy, ds, dict(raw))
    assert "window_length" not in batch  # LeRobot's converters keep only *_is_pad of the extra keys
    _, info = policy.forward(batch)
    assert info["kappa_mean"] == pytest.approx(raw["window_length"].float().mean().item())
    # LeRobot's own loader gives full windows: the policy draws kappa, uniform over kappa_low..kappa_high.
    full = _normalized(policy, ds, _windows(ds, cfg, 64))
    assert not full["action_is_pad"].any()
    means = [policy.forward(full)[1]["kappa_mean"] for _ in range(20)]
    assert abs(np.mean(means) - (cfg.kappa_low + cfg.kappa_high) / 2) < 1.0


def test_lmp_kl_warmup_counts_optimizer_steps_not_forward_passes(play_root):
    policy, ds = _policy("lmp", play_root, "t/play", kl_warmup_steps=10, beta=0.5)
    batch = _normalized(policy, ds, _windows(ds, policy.config, 2))
    for _ in range(5):
        policy.forward(batch)  # e.g. validation passes, or gradient accumulation
    assert policy.kl_weight() == 0.0
    for _ in range(4):
        policy.update()  # lerobot-train calls this after each optimizer step
    assert policy.kl_weight() == pytest.approx(0.5 * 4 / 10)
    for _ in range(20):
        policy.update()
    assert policy.kl_weight() == pytest.approx(0.5)


def _eval_nll(policy, batch) -> float:
    policy.eval()  # lmp: the posterior mean plan instead of a sample
    with torch.no_grad():
        nll = policy.forward(batch)[1]["action_nll"]
    policy.train()
    return nll


def _fit(policy, batch, steps: int, lr: float = 1e-3) -> None:
    """Adam on one fixed batch, gradients clipped at 10 as lerobot-train does."""
    optimizer = torch.optim.Adam(policy.parameters(), lr=lr)
    for _ in range(steps):
        loss, _ = policy.forward(batch)
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), 10.0)
        optimizer.step()


@pytest.mark.parametrize("kind,network", [("lmp", "rnn"), ("gcbc", "rnn"), ("lmp", "mlp")])
def test_tiny_policy_overfits_a_few_windows(kind, network, play_root):
    torch.manual_seed(0)
    policy, ds = _policy(kind, play_root, "t/play", kappa_low=32, rnn_hidden_dim=64, num_bins=64,
                         policy_network=network,
                         loss_step_position="uniform", policy_mlp_dims=[64, 64], goal_state_difference=network == "mlp",
                         loss_steps=0, relative_targets="reach", standardise_goal_difference=False)
    batch = _normalized(policy, ds, _windows(ds, policy.config, 3))
    first = _eval_nll(policy, batch)
    _fit(policy, batch, 1000)
    last = _eval_nll(policy, batch)
    assert last < first / 5, f"{kind}: action NLL {first:.2f} -> {last:.2f}"


@pytest.mark.parametrize("kind,root_name,repo", [("lmp", "play", "t/play"), ("gcbc", "play", "t/play"),
                                                 ("bc", "demos", "t/demos"), ("mtbc", "demos", "t/demos")])
def test_save_load_gives_identical_actions(kind, root_name, repo, play_root, demo_root, tmp_path):
    root = play_root if root_name == "play" else demo_root
    policy, ds = _policy(kind, root, repo)
    pre, post = make_pre_post_processors(policy.config, dataset_stats=ds.meta.stats)
    for thing in (policy, pre, post):
        thing.save_pretrained(tmp_path)
    loaded = type(policy).from_pretrained(tmp_path)
    pre2, post2 = make_pre_post_processors(loaded.config, pretrained_path=str(tmp_path))
    frame = ds[5]
    goal = ds[40]
    obs = {"observation.state": frame["observation.state"][None],
           "observation.robot_state": {"goal_state": goal["observation.state"][None]},
           "task": [frame["task"]]}
    outs = []
    for pol, p, q in ((policy, pre, post), (loaded, pre2, post2)):
        pol.reset()
        torch.manual_seed(7)
        outs.append(torch.stack([q(pol.select_action(p(dict(obs)))) for _ in range(5)]))
    torch.testing.assert_close(outs[0], outs[1])
    assert outs[0].shape == (5, 1, 8)


@pytest.mark.parametrize("kind", ["gcbc", "bc"])
def test_action_chunk_targets_are_the_next_actions_from_the_current_pose(kind, play_root):
    """Entry j of step t's chunk is action t + j seen from the pose at t (scaled by j + 1), masked past kappa."""
    from lerobot_lfp.policies.common.processor_lfp import EE_POSE

    policy, ds = _policy(kind, play_root, "t/play", chunk_size=4, n_action_steps=2, kappa_high=32,
                         relative_targets="reach")
    batch = _normalized(policy, ds, _windows(ds, policy.config, 3))
    kappa = torch.tensor([16, 20, 33])
    valid = torch.ones(3, 33, dtype=torch.bool)
    continuous, gripper, in_chunk = policy._chunk_targets(batch["action"], batch.get(EE_POSE), valid, kappa)
    assert continuous.shape[:3] == (3, 33, 4) and gripper.shape == (3, 33, 4)
    codec = policy.net.codec
    pose = batch.get(EE_POSE)
    for t, j in ((0, 0), (5, 3), (12, 2)):
        want, want_grip = codec.encode(batch["action"][:, t + j], None if pose is None else pose[:, t], j + 1)
        torch.testing.assert_close(continuous[:, t, j], want)
        torch.testing.assert_close(gripper[:, t, j], want_grip)
    assert in_chunk[0, 12, 3] and not in_chunk[0, 13, 3] and in_chunk[0, 15, 0]  # t + j < kappa = 16
    assert not in_chunk[2, 31, 2] and in_chunk[2, 30, 2]  # the window ends at frame 32
    loss, _ = policy.forward(batch)
    assert torch.isfinite(loss)


@pytest.mark.parametrize("network", ["rnn", "mlp"])
def test_select_action_executes_n_action_steps_of_each_chunk(network, play_root):
    # the deterministic MSE head (the play default), so the executed actions can be compared with the chunk
    policy, ds = _policy("gcbc", play_root, "t/play", chunk_size=4, n_action_steps=3, policy_network=network,
                         loss_step_position="uniform", action_head="mse",
                         goal_state_difference=network == "mlp", standardise_goal_difference=network == "mlp")
    pre, _ = make_pre_post_processors(policy.config, dataset_stats=ds.meta.stats)
    obs = {"observation.state": ds[5]["observation.state"][None],
           "observation.robot_state": {"goal_state": ds[40]["observation.state"][None]}, "task": ["play"]}
    policy.reset()
    got = [policy.select_action(pre(dict(obs))) for _ in range(4)]
    policy.reset()
    chunks = [policy.predict_action_chunk(pre(dict(obs))) for _ in range(4)]  # the RNN steps on every call
    assert chunks[0].shape == (1, 4, 8)
    for i, want in enumerate([chunks[0][:, 0], chunks[0][:, 1], chunks[0][:, 2], chunks[3][:, 0]]):
        torch.testing.assert_close(got[i], want)
    with pytest.raises(ValueError, match="need 1 <= n_action_steps <= chunk_size, got n_action_steps=5"):
        PreTrainedConfig.get_choice_class("gcbc")(chunk_size=4, n_action_steps=5)
    with pytest.raises(ValueError, match="policy_network 'lstm' is not one of"):
        PreTrainedConfig.get_choice_class("gcbc")(policy_network="lstm")


def test_bad_input_errors(play_root, tmp_path):
    cls = PreTrainedConfig.get_choice_class("lmp")
    with pytest.raises(ValueError, match="kappa_low <= kappa_high.*kappa_low=40, kappa_high=32"):
        cls(kappa_low=40, kappa_high=32)
    # A temperature on a head that draws nothing would change nothing: refused, not silently ignored.
    with pytest.raises(ValueError, match="sampling_temperature=0.5 acts only when a mixture head samples.*"
                                         "action_head='mse'"):
        cls(sampling_temperature=0.5)
    mixture = {"action_head": "logistic_mixture", "relative_targets": "reach"}
    with pytest.raises(ValueError, match="action_sampling='mode'"):
        cls(**mixture, action_sampling="mode", sampling_temperature=0.5)
    assert cls(**mixture, sampling_temperature=0.5).sampling_temperature == 0.5
    with pytest.raises(ValueError, match="every episode is shorter than kappa_low=600"):
        _policy("lmp", play_root, "t/play", kappa_low=600, kappa_high=700, short_kappa_high=600)
    with pytest.raises(ValueError, match=r"image_keys \['observation.images.static'\] are not cameras"):
        _policy("gcbc", play_root, "t/play", image_keys=["observation.images.static"])
    policy, ds = _policy("gcbc", play_root, "t/play")
    cfg = policy.config
    cfg.output_features = {}
    with pytest.raises(ValueError, match="the dataset has no 'action' feature"):
        cfg.validate_features()


def test_policy_with_wrong_action_size_is_refused_by_the_env():
    from lerobot_lfp.envs.playground_env import PlaygroundEnv

    env = PlaygroundEnv(task="play", cameras=())
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action has shape \(7,\), expected \(8,\)"):
        env.step(np.zeros(7, dtype=np.float32))


def test_model_card_names_the_policy_type(play_root):
    policy, _ = _policy("lmp", play_root, "t/play")
    card = str(policy.generate_model_card("user/lfp_play", "lmp", None, None))
    assert "Model type not recognized" not in card
    assert "lmp" in card and "user/lfp_play" in card and "lerobot_lfp" in card


@pytest.mark.parametrize("kind", ["gcbc", "lmp"])
def test_loss_on_drawn_steps_estimates_the_loss_on_every_step(kind, play_root):
    """`loss_steps`: the MLP network on n drawn steps per window; with many draws it is the every-step loss."""
    policy, ds = _policy(kind, play_root, "t/play", policy_network="mlp", kappa_high=32, loss_steps=0,
                         loss_step_position="uniform")
    batch = _normalized(policy, ds, _windows(ds, policy.config, 6))
    kappa = torch.tensor([17, 20, 25, 32, 30, 18])
    batch["action_is_pad"] = torch.arange(33)[None, :] >= kappa[:, None]
    policy.eval()  # the posterior mean as the plan: no sampling noise
    every = policy.window_outputs(batch)
    policy.config.loss_steps = 20000
    torch.manual_seed(0)
    drawn = policy.window_outputs(batch)
    torch.testing.assert_close(drawn["action_loss"], every["action_loss"], rtol=0.03, atol=0.0)
    if kind == "lmp":
        torch.testing.assert_close(drawn["kl"], every["kl"])
    with pytest.raises(ValueError, match="loss_steps must be >= 0, got -1"):
        PreTrainedConfig.get_choice_class(kind)(loss_steps=-1)


@pytest.mark.parametrize("kind", ["gcbc", "lmp"])
def test_loss_at_the_window_start_trains_its_first_step_only(kind, play_root):
    """`loss_step_position="start"`: the loss is the first step's chunk against the window's goal, whatever the
    window's later steps hold; a window with one eligible step has the every-step loss."""
    policy, ds = _policy(kind, play_root, "t/play", policy_network="mlp", kappa_low=17, kappa_high=32,
                         min_goal_offset=16, loss_steps=1, loss_step_position="start", chunk_size=4, n_action_steps=4)
    batch = _normalized(policy, ds, _windows(ds, policy.config, 3))
    kappa = torch.tensor([17, 30, 32])
    batch["action_is_pad"] = torch.arange(33)[None, :] >= kappa[:, None]
    policy.eval()
    start = policy.window_outputs(batch)["action_loss"]
    changed = {**batch, "action": batch["action"].clone()}
    changed["action"][:, 8:16] += 0.05  # past the first step's chunk of 4, before the goal
    torch.testing.assert_close(policy.window_outputs(changed)["action_loss"], start)
    policy.config.loss_steps, policy.config.loss_step_position = 0, "uniform"
    every = policy.window_outputs(batch)["action_loss"]
    torch.testing.assert_close(every[0], start[0])  # kappa 17: step 0 is the only step 16 before the goal
    assert not torch.allclose(policy.window_outputs(changed)["action_loss"][1:], every[1:])
    with pytest.raises(ValueError, match="loss_step_position='start' trains one step per window"):
        PreTrainedConfig.get_choice_class(kind)(policy_network="mlp", loss_steps=16, loss_step_position="start")
    with pytest.raises(ValueError, match="loss_step_position 'end' is not one of"):
        PreTrainedConfig.get_choice_class(kind)(loss_step_position="end")
    with pytest.raises(ValueError, match="standardise_goal_difference=True scales the goal - state input"):
        PreTrainedConfig.get_choice_class(kind)(goal_state_difference=False, standardise_goal_difference=True)
    with pytest.raises(ValueError, match="difference_scale_floor must be > 0, got 0"):
        PreTrainedConfig.get_choice_class(kind)(difference_scale_floor=0)


def test_recognition_stride_reads_every_stride_th_frame(play_root):
    policy, ds = _policy("lmp", play_root, "t/play", policy_network="mlp", recognition_stride=4, loss_steps=8,
                         loss_step_position="uniform",
                         kappa_high=32)
    batch = _normalized(policy, ds, _windows(ds, policy.config, 3))
    kappa = torch.tensor([17, 26, 32])
    batch["action_is_pad"] = torch.arange(33)[None, :] >= kappa[:, None]
    policy.eval()
    kl = policy.window_outputs(batch)["kl"]
    changed = {k: (v.clone() if isinstance(v, torch.Tensor) else v) for k, v in batch.items()}
    changed["observation.state"][:, [1, 2, 3, 5]] += 1.0  # frames recognition does not read
    torch.testing.assert_close(policy.window_outputs(changed)["kl"], kl)
    changed["observation.state"][:, 4] += 1.0
    assert not torch.allclose(policy.window_outputs(changed)["kl"], kl)


def test_scene_change_windows_from_lerobots_own_loader(play_root):
    """Full windows (lerobot-train's loader): the policy bounds kappa by the scene changes it finds in them,
    on normalised states, as InMemoryWindows does on raw ones."""
    from lerobot_lfp.data.scene_changes import object_thresholds, scene_change_horizons
    from lerobot_lfp.envs.scene import STATE_NAMES

    policy, ds = _policy("gcbc", play_root, "t/play", window_sampling="scene_change", kappa_high=120,
                         short_window_share=0.0)
    raw = _windows(ds, policy.config, 48, seed=2)
    batch = _normalized(policy, ds, {k: (v.clone() if isinstance(v, torch.Tensor) else v) for k, v in raw.items()})
    assert not batch["action_is_pad"].any()
    k = raw["observation.state"].shape[1]
    starts = np.arange(48) * k
    caps = scene_change_horizons(raw["observation.state"].reshape(48 * k, -1).numpy(), starts, starts + k,
                                 *object_thresholds(STATE_NAMES), policy.config.kappa_low, 120)[starts]
    valid = ~batch["action_is_pad"]
    assert np.array_equal(policy._scene_change_caps(batch, valid).numpy(), caps)
    assert caps.min() < 120  # some windows hold a scene change
    for _ in range(5):
        kappa = policy.window_outputs(batch)["kappa"]
        assert (kappa >= policy.config.kappa_low).all() and (kappa <= torch.from_numpy(caps)).all()
    no_meta = PreTrainedConfig.get_choice_class("gcbc")(**{**TINY, "window_sampling": "scene_change"})
    no_meta.input_features, no_meta.output_features = policy.config.input_features, policy.config.output_features
    bare = type(policy)(no_meta)
    with pytest.raises(ValueError, match="needs the dataset's state names and stats"):
        bare.forward(batch)


def test_lmp_plan_sampling_mean_takes_the_proposals_mean(play_root):
    policy, ds = _policy("lmp", play_root, "t/play", plan_sampling="mean")
    pre, _ = make_pre_post_processors(policy.config, dataset_stats=ds.meta.stats)
    obs = {"observation.state": ds[5]["observation.state"][None],
           "observation.robot_state": {"goal_state": ds[40]["observation.state"][None]}, "task": ["play"]}
    policy.reset()
    policy.select_action(pre(dict(obs)))
    assert torch.equal(policy.last_plan["z"], policy.last_plan["mean"])
    policy.config.plan_sampling = "sample"
    policy.reset()
    policy.select_action(pre(dict(obs)))
    assert not torch.equal(policy.last_plan["z"], policy.last_plan["mean"])
    with pytest.raises(ValueError, match="plan_sampling 'median' is not one of"):
        PreTrainedConfig.get_choice_class("lmp")(plan_sampling="median")


def test_gmm_head_trains_ignores_actions_past_the_goal_and_decodes_a_component(play_root, tmp_path):
    """action_head=gmm: chunk targets past kappa leave the loss alone, a few windows are fitted, the run-time chunk
    is one component's mean (mode: the same on every call), and it survives save / load."""
    torch.manual_seed(0)
    policy, ds = _policy("gcbc", play_root, "t/play", action_head="gmm", gmm_components=3, chunk_size=4,
                         n_action_steps=4, kappa_low=16, kappa_high=16, min_goal_offset=0,
                         window_sampling="uniform", short_window_share=0.0,
                         loss_step_position="uniform", loss_steps=0, policy_network="mlp", policy_mlp_dims=[64, 64],
                         goal_state_difference=True, action_sampling="mode", relative_targets="reach")
    batch = _normalized(policy, ds, _windows(ds, policy.config, 3))
    loss, _ = policy.forward(batch)
    changed = {k: (v.clone() if isinstance(v, torch.Tensor) else v) for k, v in batch.items()}
    changed["action"][:, 16] += 0.3  # frame 16 is past every window's goal (kappa 16): no chunk reaches it
    torch.testing.assert_close(policy.forward(changed)[0], loss)
    changed["action"][:, 14] += 0.3
    assert not torch.allclose(policy.forward(changed)[0], loss)
    first = _eval_nll(policy, batch)
    _fit(policy, batch, 300)
    assert _eval_nll(policy, batch) < first - 3.0  # per action entry, in nats
    pre, post = make_pre_post_processors(policy.config, dataset_stats=ds.meta.stats)
    obs = {"observation.state": ds[5]["observation.state"][None],
           "observation.robot_state": {"goal_state": ds[40]["observation.state"][None]}, "task": ["play"]}
    policy.eval()
    chunks = [policy.predict_action_chunk(pre(dict(obs))) for _ in range(2)]
    assert chunks[0].shape == (1, 4, 8)
    torch.testing.assert_close(chunks[0], chunks[1])
    for thing in (policy, pre, post):
        thing.save_pretrained(tmp_path)
    loaded = type(policy).from_pretrained(tmp_path)
    loaded.eval()
    torch.testing.assert_close(loaded.predict_action_chunk(pre(dict(obs))), chunks[0])
    with pytest.raises(ValueError, match="need gmm_components >= 1 and gmm_min_std > 0, got 0"):
        PreTrainedConfig.get_choice_class("gcbc")(action_head="gmm", gmm_components=0, relative_targets="reach")


@pytest.mark.parametrize("steps", [500, 3000])
def test_cosine_schedule_warms_up_and_ends_at_one_percent_whatever_the_run_length(steps):
    cfg = PreTrainedConfig.get_choice_class("gcbc")(lr_schedule="cosine", lr_warmup_fraction=0.1)
    # The play policies decay (docs/policies.md#defaults-and-why); the demo policies and the paper recipe keep a
    # constant rate.
    assert [PreTrainedConfig.get_choice_class(t)().lr_schedule for t in ("lmp", "gcbc")] == ["cosine", "cosine"]
    assert PreTrainedConfig.get_choice_class("bc")().get_scheduler_preset() is None
    opt = torch.optim.Adam([torch.nn.Parameter(torch.zeros(1))], lr=cfg.optimizer_lr)
    schedule = cfg.get_scheduler_preset().build(opt, steps)
    lrs = []
    for _ in range(steps):
        lrs.append(opt.param_groups[0]["lr"])
        opt.step()
        schedule.step()
    peak = int(np.argmax(lrs))
    assert abs(peak - steps // 10) <= 1 and lrs[peak] == pytest.approx(cfg.optimizer_lr, rel=0.02)
    assert lrs[-1] == pytest.approx(0.01 * cfg.optimizer_lr, rel=0.05)
    with pytest.raises(ValueError, match="lr_schedule 'step' is not one of"):
        PreTrainedConfig.get_choice_class("gcbc")(lr_schedule="step")


@pytest.mark.parametrize("network", ["mlp", "rnn"])
def test_velocity_frames_feed_the_motion_and_train_only_steps_with_k_frames_before(network, play_root, tmp_path):
    """velocity_frames=k: the scale is the batch's RMS k-frame change; steps < k leave the loss; at run time the
    network sees s(t) - s(t - k) (zero at an episode's first step), and a saved policy keeps its scale."""
    k = 2
    policy, ds = _policy("gcbc", play_root, "t/play", policy_network=network, action_head="mse",
                         loss_step_position="uniform", velocity_frames=k, kappa_low=19,
                         velocity_dims=8 if network == "rnn" else 0, kappa_high=32,
                         loss_steps=0, goal_state_difference=True)
    batch = _normalized(policy, ds, _windows(ds, policy.config, 3))
    with pytest.warns(UserWarning, match="velocity_scale was never fitted"):
        policy.eval()
        policy.window_outputs(batch)
    policy.train()
    loss, _ = policy.forward(batch)
    state = batch["observation.state"]
    width = policy.config.velocity_dims or state.shape[-1]
    want = (state[:, k:] - state[:, :-k])[..., :width].reshape(-1, width).pow(2).mean(0).sqrt().clamp(min=1e-3)
    torch.testing.assert_close(policy.velocity_scale, want)
    if network == "mlp":  # memoryless: an action at a step before k cannot reach the loss
        changed = {key: (v.clone() if isinstance(v, torch.Tensor) else v) for key, v in batch.items()}
        changed["action"][:, :k, :3] += 0.05
        policy.eval()
        losses = []
        for b in (batch, changed):
            torch.manual_seed(0)  # the same kappa draws
            losses.append(policy.window_outputs(b)["action_loss"])
        torch.testing.assert_close(losses[1], losses[0])

    pre, post = make_pre_post_processors(policy.config, dataset_stats=ds.meta.stats)
    goal = {"goal_state": ds[40]["observation.state"][None]}
    frames = [ds[i]["observation.state"][None] for i in (5, 6, 7)]

    def chunks(pol, order):
        pol.reset()
        return [pol.predict_action_chunk(pre({"observation.state": f, "observation.robot_state": goal,
                                               "task": ["play"]})) for f in order]

    policy.eval()
    got = chunks(policy, frames)
    if network == "mlp":  # the same last state after a different motion gives a different chunk
        assert not torch.allclose(chunks(policy, [frames[1], frames[1], frames[2]])[2], got[2])
        torch.testing.assert_close(chunks(policy, [frames[2]])[0], chunks(policy, [frames[2], frames[2]])[1])
    for thing in (policy, pre, post):
        thing.save_pretrained(tmp_path)
    loaded = type(policy).from_pretrained(tmp_path)
    torch.testing.assert_close(loaded.velocity_scale, policy.velocity_scale)
    for a, b in zip(chunks(loaded, frames), got, strict=True):
        torch.testing.assert_close(a, b)
    with pytest.raises(ValueError, match="velocity_frames=16"):
        PreTrainedConfig.get_choice_class("gcbc")(velocity_frames=16, loss_step_position="uniform")


def test_standard_relative_targets_are_offsets_over_a_fitted_scale(play_root, tmp_path):
    """relative_targets='standard': targets are the raw offsets over each dimension's RMS next-action offset, not
    reach-scaled; decoding a target gives its action back; the scale is saved with the policy."""
    from lerobot_lfp.policies.common.modeling_lfp import STANDARD_CODEC_SCALE
    from lerobot_lfp.policies.common.processor_lfp import EE_POSE

    policy, ds = _policy("gcbc", play_root, "t/play", relative_targets="standard", action_head="mse", kappa_high=32)
    batch = _normalized(policy, ds, _windows(ds, policy.config, 3))
    with pytest.warns(UserWarning, match="target_scale was never fitted"):
        policy._target_scale()
    policy.train()
    policy.forward(batch)
    scale = policy.target_scale.clone()
    assert scale.shape == (6,) and (scale > 0).all()
    valid = torch.ones(3, 33, dtype=torch.bool)
    continuous, _, _ = policy._chunk_targets(batch["action"], batch[EE_POSE], valid, torch.tensor([33, 33, 33]))
    pose = batch[EE_POSE][:, 5]
    want = batch["action"][:, 5 + 7, :3] - pose[:, :3]  # entry 7 of step 5: the raw offset, no (j + 1)
    torch.testing.assert_close(continuous[:, 5, 7, :3] * STANDARD_CODEC_SCALE, want, atol=1e-6, rtol=0)
    back = policy.net.codec.decode(continuous[:, 5], None, pose[:, None])  # the raw targets decode to the actions
    torch.testing.assert_close(back[..., :3], batch["action"][:, 5:5 + 16, :3], atol=1e-5, rtol=0)
    hidden = torch.randn(3, 1, policy.config.policy_mlp_dims[-1])  # the decoder multiplies the head's output by it
    policy.eval()
    offsets = policy._decode(hidden, pose[:, None])[..., :3] - pose[:, None, :3]
    policy.target_scale.mul_(2.0)
    torch.testing.assert_close(policy._decode(hidden, pose[:, None])[..., :3] - pose[:, None, :3], 2 * offsets)
    policy.target_scale.copy_(scale)
    pre, post = make_pre_post_processors(policy.config, dataset_stats=ds.meta.stats)
    for thing in (policy, pre, post):
        thing.save_pretrained(tmp_path)
    torch.testing.assert_close(type(policy).from_pretrained(tmp_path).target_scale, scale)
    with pytest.raises(ValueError, match="relative_targets='standard' scales relative MSE targets"):
        PreTrainedConfig.get_choice_class("gcbc")(relative_targets="standard", action_head="gmm")


def test_standardised_goal_difference_is_divided_by_its_fitted_rms(play_root, tmp_path):
    """standardise_goal_difference: the first training batch fits goal - state's RMS per dimension over the trained
    steps whose goal is less than short_kappa_high steps ahead (floored); the network then sees the difference over
    it, at training and at run time; it is saved."""
    policy, ds = _policy("gcbc", play_root, "t/play", policy_network="mlp", action_head="mse", kappa_high=32,
                         loss_steps=1, loss_step_position="start", standardise_goal_difference=True,
                         short_kappa_high=25)
    batch = _normalized(policy, ds, _windows(ds, policy.config, 4))
    kappa = torch.tensor([17, 20, 26, 32])
    batch["action_is_pad"] = torch.arange(33)[None, :] >= kappa[:, None]
    with pytest.warns(UserWarning, match="difference_scale was never fitted"):
        policy.eval()
        policy.window_outputs(batch)
    policy.train()
    policy.forward(batch)
    state = batch["observation.state"]
    difference = (state[torch.arange(4), kappa - 1] - state[:, 0])[:2]  # goal minus first step, 16 and 19 ahead
    want = difference.pow(2).mean(0).sqrt().clamp(min=policy.config.difference_scale_floor)
    torch.testing.assert_close(policy.difference_scale, want)
    pre, post = make_pre_post_processors(policy.config, dataset_stats=ds.meta.stats)
    obs = {"observation.state": ds[5]["observation.state"][None], "task": ["play"],
           "observation.robot_state": {"goal_state": ds[40]["observation.state"][None]}}
    policy.eval()
    chunk = policy.predict_action_chunk(pre(obs))
    policy.difference_scale.mul_(3.0)  # the run-time input goes through the same scale
    assert not torch.allclose(policy.predict_action_chunk(pre(obs)), chunk)
    policy.difference_scale.div_(3.0)
    for thing in (policy, pre, post):
        thing.save_pretrained(tmp_path)
    loaded = type(policy).from_pretrained(tmp_path)
    torch.testing.assert_close(loaded.difference_scale, policy.difference_scale)
    torch.testing.assert_close(loaded.predict_action_chunk(pre(obs)), chunk)


@pytest.mark.parametrize("kind", ["gcbc", "lmp"])
def test_goal_ignore_hides_the_named_parts_of_the_goal_in_training_and_at_run_time(kind, play_root, tmp_path):
    """goal_ignore: the hidden parts of the goal (the hand here) change neither the training loss nor the run-time
    action; the parts it passes (the block) still do; unknown names and goal-less types are refused."""
    from lerobot_lfp.envs.scene import STATE_INDEX

    torch.manual_seed(0)
    policy, ds = _policy(kind, play_root, "t/play", policy_network="mlp", kappa_high=32, loss_steps=1,
                         loss_step_position="start", goal_state_difference=True,
                         goal_ignore=["ee_", "gripper_width", "joint"])
    policy.eval()
    batch = _normalized(policy, ds, _windows(ds, policy.config, 4))
    kappa = torch.tensor([17, 20, 26, 32])
    batch["action_is_pad"] = torch.arange(33)[None, :] >= kappa[:, None]
    hand = [STATE_INDEX[n] for n in ("ee_x", "ee_z", "gripper_width", "joint3_pos")]
    block = STATE_INDEX["block_x"]

    def loss_with_goal_changed(index):
        b = {k: v.clone() if isinstance(v, torch.Tensor) else v for k, v in batch.items()}
        b["observation.state"][torch.arange(4), kappa - 1, index] += 2.0
        return policy.window_outputs(b, plan="proposal")["action_loss"]  # (the recognition sees the whole window)

    base = policy.window_outputs(batch, plan="proposal")["action_loss"]
    torch.testing.assert_close(loss_with_goal_changed(hand), base)
    assert not torch.allclose(loss_with_goal_changed(block), base)
    pre, _ = make_pre_post_processors(policy.config, dataset_stats=ds.meta.stats)
    goal = ds[40]["observation.state"][None].clone()

    def chunk_for(g):
        return _chunk_for_goal(policy, pre, ds, g)

    moved_hand, moved_block = goal.clone(), goal.clone()
    moved_hand[0, hand] += 0.1
    moved_block[0, block] += 0.1
    torch.testing.assert_close(chunk_for(moved_hand), chunk_for(goal))
    assert not torch.allclose(chunk_for(moved_block), chunk_for(goal))
    policy.save_pretrained(tmp_path)
    assert type(policy).from_pretrained(tmp_path).config.goal_ignore == ["ee_", "gripper_width", "joint"]
    with pytest.raises(ValueError, match=r"goal_ignore \['wrist_'\] match none"):
        _policy(kind, play_root, "t/play", goal_ignore=["wrist_"])
    with pytest.raises(ValueError, match="hides parts of the goal, which mtbc has not"):
        _policy("mtbc", play_root, "t/play", goal_ignore=["ee_"])


@pytest.mark.parametrize("kind", ["gcbc", "lmp"])
def test_the_play_recipe_hides_the_desks_lights_from_the_goal_and_config_json_says_so(kind, play_root, tmp_path):
    """goal_ignore's default (None) becomes the desk's lights on the playground's state, written into the config so
    a saved policy names it; the run-time action then ignores the goal's lights, and an explicit [] keeps them."""
    from lerobot_lfp.envs.scene import STATE_INDEX

    torch.manual_seed(0)
    policy, ds = _policy(kind, play_root, "t/play")
    assert type(policy.config)().goal_ignore is None
    assert policy.config.goal_ignore == ["light_"]
    policy.eval()
    pre, _ = make_pre_post_processors(policy.config, dataset_stats=ds.meta.stats)
    goal = ds[40]["observation.state"][None].clone()
    toggled = goal.clone()
    toggled[0, STATE_INDEX["light_red"]] = 1.0 - toggled[0, STATE_INDEX["light_red"]]

    def chunk_for(p, g):
        return _chunk_for_goal(p, pre, ds, g)

    torch.testing.assert_close(chunk_for(policy, toggled), chunk_for(policy, goal))
    policy.save_pretrained(tmp_path)
    assert json.loads((tmp_path / "config.json").read_text())["goal_ignore"] == ["light_"]
    seeing, _ = _policy(kind, play_root, "t/play", goal_ignore=[])
    seeing.eval()
    assert seeing.config.goal_ignore == []
    assert not torch.allclose(chunk_for(seeing, toggled), chunk_for(seeing, goal))


@pytest.mark.parametrize("kind", ["gcbc", "lmp"])
def test_continuous_quaternions_sign_a_window_and_the_goal_like_the_current_state(kind, play_root, tmp_path):
    """continuous_quaternions: a quaternion's sign flipped in a window's later frames or in the goal (q and -q are
    one rotation) changes neither the preprocessed window nor the run-time action; without it the goal's sign does
    change the action. The step survives save and load; bad quaternion indices are refused; a state whose parts
    have no names has no quaternions to sign."""
    from lerobot.processor import PolicyProcessorPipeline

    from lerobot_lfp.envs.scene import STATE_INDEX
    from lerobot_lfp.policies.common.processor_lfp import ContinuousQuaternionsStep, state_quaternions

    block_q = [STATE_INDEX[f"block_q{c}"] for c in "wxyz"]
    chunks = {}
    for continuous in (True, False):
        torch.manual_seed(0)
        policy, ds = _policy(kind, play_root, "t/play", continuous_quaternions=continuous)
        policy.eval()
        pre, _ = make_pre_post_processors(policy.config, dataset_stats=ds.meta.stats)
        goal = ds[40]["observation.state"][None].clone()
        flipped = goal.clone()
        flipped[0, block_q] *= -1

        chunks[continuous] = (_chunk_for_goal(policy, pre, ds, goal), _chunk_for_goal(policy, pre, ds, flipped))
        if continuous:
            window = _windows(ds, policy.config, 3)
            later = {k: v.clone() if isinstance(v, torch.Tensor) else v for k, v in window.items()}
            later["observation.state"][:, 10:, block_q] *= -1
            torch.testing.assert_close(pre(later)["observation.state"], pre(window)["observation.state"])
            pre.save_pretrained(tmp_path)
            loaded = PolicyProcessorPipeline.from_pretrained(tmp_path, config_filename="policy_preprocessor.json")
            assert any(isinstance(s, ContinuousQuaternionsStep) for s in loaded.steps)
            torch.testing.assert_close(loaded(later)["observation.state"], pre(window)["observation.state"])
    torch.testing.assert_close(*chunks[True])
    assert not torch.allclose(*chunks[False])
    with pytest.raises(ValueError, match=r"4 distinct state indices .* got \[18, 18, 19, 20\]"):
        ContinuousQuaternionsStep([[18, 18, 19, 20]])
    assert state_quaternions(policy.config) == [[STATE_INDEX[f"{p}q{c}"] for c in "wxyz"] for p in ("ee_", "block_")]
    assert state_quaternions(_unnamed_state_config(5)) == []  # a state the names do not fit


def _unnamed_state_config(dim: int):
    """A config stand-in whose observation.state has `dim` parts and no names."""
    from lerobot.configs.types import FeatureType, PolicyFeature

    return type("Unnamed", (), {"input_features": {"observation.state": PolicyFeature(FeatureType.STATE, (dim,))}})()


def test_rotation_matrix_columns_are_the_rotation_matrix_and_sign_free():
    from scipy.spatial.transform import Rotation

    from lerobot_lfp.policies.common.processor_lfp import rotation_matrix_columns

    q = torch.randn(7, 4, dtype=torch.float64)
    expected = Rotation.from_quat(q[:, [1, 2, 3, 0]].numpy()).as_matrix()[:, :, :2]  # scipy's (x, y, z, w)
    columns = rotation_matrix_columns(q)
    torch.testing.assert_close(columns, torch.from_numpy(expected).transpose(1, 2).reshape(7, 6))
    torch.testing.assert_close(rotation_matrix_columns(-3 * q), columns)


@pytest.mark.parametrize("kind", ["gcbc", "lmp"])
def test_rotation_features_give_the_network_sign_free_rotations(kind, play_root, tmp_path):
    """rotation_features: the network's state is the dataset's parts then 6 rotation-matrix entries per quaternion,
    computed from the raw state; with "replace" the normalised quaternions are zeroed, so flipping the block's
    quaternion in both the current state and the goal (one rotation) changes nothing at run time, while with
    "append" it does. The network trains on the widened state, policy and processors survive save and load, the
    rotation parts carry names (goal_ignore's prefixes reach them), and bad settings are refused."""
    from lerobot.configs.types import FeatureType, PipelineFeatureType, PolicyFeature
    from lerobot.processor import PolicyProcessorPipeline

    from lerobot_lfp.envs.scene import STATE_DIM, STATE_INDEX
    from lerobot_lfp.policies.common.processor_lfp import make_lfp_pre_post_processors
    from lerobot_lfp.policies.common.state_names import policy_state_names

    block_q = [STATE_INDEX[f"block_q{c}"] for c in "wxyz"]
    quaternions = block_q + [STATE_INDEX[f"ee_q{c}"] for c in "wxyz"]
    changed = {}
    for mode in ("replace", "append"):
        torch.manual_seed(0)
        policy, ds = _policy(kind, play_root, "t/play", rotation_features=mode)
        assert policy.config.state_dim == STATE_DIM + 12
        assert policy_state_names(policy.config)[-12:] == [f"{p}rot{k}" for p in ("ee_", "block_") for k in range(6)]
        pre, _ = make_pre_post_processors(policy.config, dataset_stats=ds.meta.stats)
        window = _windows(ds, policy.config, 3)
        state = pre(window)["observation.state"]
        assert state.shape[-1] == STATE_DIM + 12
        features = pre.transform_features({PipelineFeatureType.OBSERVATION: {
            "observation.state": PolicyFeature(FeatureType.STATE, (STATE_DIM,))}})
        assert features[PipelineFeatureType.OBSERVATION]["observation.state"].shape == (STATE_DIM + 12,)
        assert bool((state[..., quaternions] == 0).all()) == (mode == "replace")
        policy.train()
        loss, _ = policy.forward(pre(window))
        assert torch.isfinite(loss)
        policy.eval()
        current, goal = ds[5]["observation.state"][None], ds[40]["observation.state"][None]
        obs = {"task": ["play"], "observation.state": current, "observation.robot_state": {"goal_state": goal}}
        flipped_current, flipped_goal = current.clone(), goal.clone()
        flipped_current[0, block_q] *= -1
        flipped_goal[0, block_q] *= -1
        flipped = {**obs, "observation.state": flipped_current, "observation.robot_state": {"goal_state": flipped_goal}}
        chunk = _run_time_chunk(policy, pre(obs))
        changed[mode] = not torch.allclose(_run_time_chunk(policy, pre(flipped)), chunk)
        if mode == "replace":
            policy.save_pretrained(tmp_path)
            pre.save_pretrained(tmp_path)
            loaded_pre = PolicyProcessorPipeline.from_pretrained(tmp_path, config_filename="policy_preprocessor.json")
            loaded = type(policy).from_pretrained(tmp_path)
            loaded.eval()
            torch.testing.assert_close(_run_time_chunk(loaded, loaded_pre(obs)), chunk)
    assert changed == {"replace": False, "append": True}
    with pytest.raises(ValueError, match="rotation_features 'quat' is not one of"):
        _policy(kind, play_root, "t/play", rotation_features="quat")
    other = PreTrainedConfig.get_choice_class(kind)(**{**TINY, "rotation_features": "replace"})
    other.input_features = {"observation.state": PolicyFeature(FeatureType.STATE, (5,))}
    other.output_features = {"action": PolicyFeature(FeatureType.ACTION, (8,))}
    with pytest.raises(ValueError, match="rotation_features='replace' needs quaternions .* 5-part state"):
        other.validate_features()
    with pytest.raises(ValueError, match="rotation_features='replace' needs quaternions"):
        make_lfp_pre_post_processors(other, dataset_stats=ds.meta.stats)


def _run_time_chunk(policy, batch):
    policy.reset()
    torch.manual_seed(1)
    return policy.predict_action_chunk(batch)
