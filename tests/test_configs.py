"""Every JSON in configs/ is a valid lerobot-train config for our policy and env types."""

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

    cfg = draccus.parse(TrainPipelineConfig, config_path=path, args=[])
    assert cfg.policy.type == path.stem.split("_")[0]
    assert cfg.env.type == "playground"
    assert cfg.dataset.video_backend == "pyav"
    assert ("pixels" in path.stem) == bool(cfg.env.cameras)
