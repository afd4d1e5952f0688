"""Every JSON in configs/ is a valid lerobot-train config for our policy and env types (on 0.6 through
`lerobot-lfp train`, which renames `eval_freq`)."""

from pathlib import Path

import draccus
import pytest

import lerobot_lfp

lerobot_lfp.register()

CONFIGS = sorted((Path(__file__).parents[1] / "configs").glob("*.json"))


def test_there_are_state_and_pixel_configs():
    names = {p.stem for p in CONFIGS}
    assert {"lmp_state", "gcbc_state", "bc_state", "mtbc_state", "lmp_pixels", "gcbc_pixels", "bc_pixels"} <= names


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.stem)
def test_config_parses(path):
    from lerobot.configs.train import TrainPipelineConfig

    from lerobot_lfp.lerobot_compat import translate_train_args

    # As `lerobot-lfp train --config_path=...` reads it: the files name the eval period as 0.4.4 does (eval_freq),
    # and the seam renames it for 0.6 (env_eval_freq).
    translated = translate_train_args([f"--config_path={path}"])[0].split("=", 1)[1]
    cfg = draccus.parse(TrainPipelineConfig, config_path=translated, args=[])
    assert cfg.policy.type == path.stem.split("_")[0]
    assert cfg.env.type == "playground"
    assert cfg.dataset.video_backend == "pyav"
    assert ("pixels" in path.stem) == bool(cfg.env.cameras)


PLAY_RECIPE_CONFIGS = [p for p in CONFIGS if p.stem.endswith("_paper")]
PIXEL_CONFIGS = [p for p in CONFIGS if p.stem.endswith("_pixels") and not p.stem.startswith("mpc")]


@pytest.mark.parametrize("path", PIXEL_CONFIGS, ids=lambda p: p.stem)
def test_pixel_configs_read_the_cameras_through_a_frozen_encoder(path):
    """A pixel config is pixels-only (docs/pixels.md): a vision encoder and windows that read no object state."""
    import json

    cfg = json.loads(path.read_text())
    assert cfg["policy"]["vision_encoder_path"] and cfg["policy"]["window_sampling"] == "uniform"
    assert cfg["env"]["cameras"] == ["static"]


@pytest.mark.parametrize("path", PLAY_RECIPE_CONFIGS, ids=lambda p: p.stem)
def test_paper_and_pixel_configs_pin_the_paper_policy_network(path):
    """The defaults move with the recipe trials; these configs must keep meaning the paper's GRU recipe."""
    import json

    from lerobot_lfp.study.presets import PAPER_POLICY_NETWORK

    policy = json.loads(path.read_text())["policy"]
    assert {k: policy.get(k) for k in PAPER_POLICY_NETWORK} == PAPER_POLICY_NETWORK


def test_the_pixel_mpc_config_reads_the_cameras_its_env_renders():
    import json

    cfg = json.loads((Path(__file__).parents[1] / "configs" / "mpc_pixels.json").read_text())
    cameras = sorted(k.rsplit(".", 1)[-1] for k in cfg["policy"]["image_keys"])
    assert cameras == sorted(cfg["env"]["cameras"])
