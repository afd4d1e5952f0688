"""Pixel policies: a frozen camera encoder, cached embeddings, and the guarantee that no object state reaches them."""

import json
import shutil

import numpy as np
import pytest
import torch

import lerobot_lfp

lerobot_lfp.register()

from lerobot.configs.policies import PreTrainedConfig  # noqa: E402
from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata  # noqa: E402
from lerobot.policies.factory import make_policy, make_pre_post_processors  # noqa: E402

from lerobot_lfp.data.collect import collect, play_specs  # noqa: E402
from lerobot_lfp.data.windows import InMemoryWindows  # noqa: E402
from lerobot_lfp.policies.common.state_names import OBJECT_PREFIXES, policy_state_names  # noqa: E402
from lerobot_lfp.vision.embedding_cache import embedding_key, load_or_build_embeddings  # noqa: E402
from lerobot_lfp.vision.encoder import EncoderSpec, load_encoder, save_encoder, weights_digest  # noqa: E402
from lerobot_lfp.vision.play_frames import load_play_frames  # noqa: E402
from lerobot_lfp.vision.train_encoder import train_encoder  # noqa: E402

CAMERA = "observation.images.static"
REPO = "t/pixplay"
PIXEL = dict(state_hidden_dims=[32], policy_mlp_dims=[64, 64], device="cpu", window_sampling="uniform",
             short_window_share=0.0, kappa_low=8, kappa_high=24, min_goal_offset=4)


@pytest.fixture(scope="module")
def pixel_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("pix") / "play"
    collect(play_specs(0.5, seed=3, episode_minutes=0.25, cameras=("static",), image_size=32), root, REPO,
            workers=1, progress=False)
    return root


@pytest.fixture(scope="module")
def encoder_dir(pixel_root, tmp_path_factory):
    frames = load_play_frames(pixel_root, [CAMERA], repo_id=REPO)
    encoder = train_encoder(frames, EncoderSpec(cameras=[CAMERA], image_size=32, embedding_dim=8), "action",
                            steps=3, batch=8, log=lambda _: None)
    return save_encoder(encoder, tmp_path_factory.mktemp("pix") / "encoder")


def _config(kind, encoder_dir, **overrides):
    return PreTrainedConfig.get_choice_class(kind)(**{**PIXEL, "vision_encoder_path": str(encoder_dir), **overrides})


def _trained(kind, pixel_root, encoder_dir, steps=5):
    """A pixel policy trained `steps` steps on windows of cached embeddings, as `lerobot-lfp train` trains it."""
    meta = LeRobotDatasetMetadata(REPO, root=pixel_root)
    policy = make_policy(_config(kind, encoder_dir), ds_meta=meta)
    pre, post = make_pre_post_processors(policy.config, dataset_stats=meta.stats)
    windows = InMemoryWindows.from_lerobot(REPO, pixel_root, image_keys=[], kappa_low=policy.config.kappa_low,
                                           kappa_high=policy.config.kappa_high,
                                           window_frames=policy.config.window_frames,
                                           frame_arrays=load_or_build_embeddings(pixel_root, meta,
                                                                                 load_encoder(encoder_dir)))
    optimizer = torch.optim.Adam(policy.get_optim_params(), lr=1e-3)
    policy.train()
    for step in range(steps):
        loss, _ = policy.forward(pre(windows.get_batch(range(step * 8, step * 8 + 8))))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    return policy, pre, post, meta, windows


def _frame(pixel_root, meta, index):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    item = LeRobotDataset(REPO, root=pixel_root, video_backend="pyav")[index]
    return item["observation.state"][None], item[CAMERA][None]


def _chunk(policy, pre, state, image, goal_state, goal_image):
    policy.reset()
    obs = {"observation.state": state.clone(), CAMERA: image.clone(), "observation.images.goal_static": goal_image,
           "observation.robot_state": {"goal_state": goal_state.clone()}, "task": ["play"]}
    return policy.predict_action_chunk(pre(obs))


def test_a_pixel_policy_sees_proprioception_and_embeddings_only(pixel_root, encoder_dir):
    meta = LeRobotDatasetMetadata(REPO, root=pixel_root)
    policy = make_policy(_config("gcbc", encoder_dir), ds_meta=meta)
    names = policy_state_names(policy.config, meta)
    assert not [n for n in names if n.startswith(OBJECT_PREFIXES)]
    assert names[-8:] == [f"static_emb{i}" for i in range(8)] and "gripper_width" in names
    assert policy.config.state_dim == len(names) == policy.net.encoder.output_dim
    assert not any(p.requires_grad for p in policy.vision.parameters())
    assert not {id(p) for p in policy.vision.parameters()} & {id(p) for p in policy.get_optim_params()}


def test_pixel_configs_that_would_read_object_state_are_refused(pixel_root, encoder_dir):
    with pytest.raises(ValueError, match="window_sampling='scene_change'.*pixel policy"):
        _config("lmp", encoder_dir, window_sampling="scene_change")
    with pytest.raises(ValueError, match="image_keys"):
        _config("gcbc", encoder_dir, image_keys=["observation.images.gripper"])
    meta = LeRobotDatasetMetadata(REPO, root=pixel_root)
    with pytest.raises(ValueError, match="object state.*block_"):
        make_policy(_config("gcbc", encoder_dir, proprio_prefixes=["ee_", "block_"]), ds_meta=meta)
    with pytest.raises(FileNotFoundError, match="not an encoder folder"):
        _config("gcbc", pixel_root)


def test_cached_embeddings_give_the_loss_the_images_give(pixel_root, encoder_dir):
    """Training reads cached embeddings, run time encodes images: the same features either way."""
    meta = LeRobotDatasetMetadata(REPO, root=pixel_root)
    policy = make_policy(_config("lmp", encoder_dir), ds_meta=meta).eval()
    pre, _ = make_pre_post_processors(policy.config, dataset_stats=meta.stats)
    common = dict(kappa_low=8, kappa_high=24, window_frames=25)
    cached = InMemoryWindows.from_lerobot(REPO, pixel_root, image_keys=[], **common,
                                          frame_arrays=load_or_build_embeddings(pixel_root, meta,
                                                                                load_encoder(encoder_dir)))
    with_images = InMemoryWindows.from_lerobot(REPO, pixel_root, image_keys=[CAMERA], **common)
    a, b = pre(cached.get_batch(range(6))), pre(with_images.get_batch(range(6)))
    assert embedding_key(CAMERA) in a and CAMERA not in a and CAMERA in b
    torch.manual_seed(0)
    loss_a = policy.window_outputs(a)["action_loss"]
    torch.manual_seed(0)
    loss_b = policy.window_outputs(b)["action_loss"]
    torch.testing.assert_close(loss_a, loss_b, rtol=1e-4, atol=1e-5)


def test_object_state_never_reaches_a_trained_pixel_policy_and_the_goal_image_does(pixel_root, encoder_dir, tmp_path):
    policy, pre, post, meta, _ = _trained("gcbc", pixel_root, encoder_dir)
    for thing in (policy, pre, post):
        thing.save_pretrained(tmp_path / "policy")
    moved = tmp_path / "moved_encoder"  # the checkpoint carries the encoder's weights: no folder needed
    shutil.copytree(encoder_dir, moved)
    config = json.loads((tmp_path / "policy" / "config.json").read_text())
    config["vision_encoder_path"] = str(tmp_path / "no_such_encoder")
    (tmp_path / "policy" / "config.json").write_text(json.dumps(config))
    loaded = type(policy).from_pretrained(tmp_path / "policy").eval()
    assert weights_digest(loaded.vision) == weights_digest(load_encoder(moved))
    pre2, _ = make_pre_post_processors(loaded.config, pretrained_path=str(tmp_path / "policy"))

    state, image = _frame(pixel_root, meta, 5)
    goal_state, goal_image = _frame(pixel_root, meta, 300)
    other_goal_state, other_goal_image = _frame(pixel_root, meta, 700)
    reference = _chunk(loaded, pre2, state, image, goal_state, goal_image)
    torch.testing.assert_close(reference, _chunk(policy, pre, state, image, goal_state, goal_image))

    names = meta.features["observation.state"]["names"]
    objects = [i for i, n in enumerate(names) if n.startswith(OBJECT_PREFIXES)]
    assert len(objects) == 15
    scrambled, scrambled_goal = state.clone(), goal_state.clone()
    scrambled[:, objects] = torch.randn(1, len(objects)) * 5
    scrambled_goal[:, objects] = other_goal_state[:, objects] + 3.0
    assert torch.equal(_chunk(loaded, pre2, scrambled, image, scrambled_goal, goal_image), reference)
    assert not torch.equal(_chunk(loaded, pre2, state, image, goal_state, other_goal_image), reference)


def test_the_embedding_cache_is_keyed_to_the_encoders_weights(pixel_root, encoder_dir, tmp_path):
    meta = LeRobotDatasetMetadata(REPO, root=pixel_root)
    encoder = load_encoder(encoder_dir)
    first = load_or_build_embeddings(pixel_root, meta, encoder, cache_dir=tmp_path)[embedding_key(CAMERA)]
    assert first.shape == (meta.total_frames, 8) and np.isfinite(first).all()
    with torch.no_grad():
        encoder.mean += 1.0
    second = load_or_build_embeddings(pixel_root, meta, encoder, cache_dir=tmp_path)[embedding_key(CAMERA)]
    np.testing.assert_allclose(second, first - 1.0 / encoder.std[0].numpy(), rtol=1e-4, atol=1e-4)
    assert len(list((tmp_path / "embeddings").iterdir())) == 2


def test_a_replaced_encoder_file_is_refused(encoder_dir, tmp_path):
    copy = shutil.copytree(encoder_dir, tmp_path / "enc")
    meta = json.loads((copy / "encoder_config.json").read_text())
    meta["digest"] = "0" * 32
    (copy / "encoder_config.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="digest"):
        load_encoder(copy)


def test_bad_pixel_input_is_named(pixel_root, encoder_dir, tmp_path):
    meta = LeRobotDatasetMetadata(REPO, root=pixel_root)
    policy = make_policy(_config("gcbc", encoder_dir), ds_meta=meta).eval()
    pre, _ = make_pre_post_processors(policy.config, dataset_stats=meta.stats)
    state, image = _frame(pixel_root, meta, 5)
    with pytest.raises(ValueError, match=r"expected images of shape \(\.\.\., 3, 32, 32\)"):
        _chunk(policy, pre, state, torch.zeros(1, 3, 48, 48), state, torch.zeros(1, 3, 48, 48))
    policy.reset()
    obs = {"observation.state": state, CAMERA: image, "observation.robot_state": {"goal_state": state}, "task": ["x"]}
    with pytest.raises(ValueError, match="goal's images stacked"):
        policy.predict_action_chunk(pre(obs))
    spec = EncoderSpec(cameras=["observation.images.gripper"], image_size=32, embedding_dim=4)
    from lerobot_lfp.vision.encoder import CameraEncoders

    with pytest.raises(ValueError, match="does not have"):
        load_or_build_embeddings(pixel_root, meta, CameraEncoders(spec), cache_dir=tmp_path)
