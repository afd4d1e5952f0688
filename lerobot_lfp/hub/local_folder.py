"""What a local folder holds: a LeRobotDataset v3.0 root or a policy's `pretrained_model` folder."""

from __future__ import annotations

import json
from pathlib import Path

from lerobot_lfp.hub.errors import HubError

DATASET = "dataset"
POLICY = "policy"
STAGING_DIRNAME = ".lfp_staging"  # lerobot_lfp.data.episode_writer's, while a collection is unfinished


def codebase_version() -> str:
    """The dataset format this LeRobot reads and writes ("v3.0" for 0.4.4)."""
    from lerobot.datasets.lerobot_dataset import CODEBASE_VERSION

    return CODEBASE_VERSION


def folder_kind(folder: Path) -> str:
    """DATASET (meta/info.json) or POLICY (config.json + model.safetensors); anything else is refused."""
    folder = Path(folder)
    if not folder.is_dir():
        raise HubError(f"{folder} is not a folder")
    if (folder / "meta" / "info.json").is_file():
        return DATASET
    if (folder / "config.json").is_file() and (folder / "model.safetensors").is_file():
        return POLICY
    raise HubError(f"{folder} is neither a LeRobotDataset root (meta/info.json) nor a policy folder (config.json + "
                   "model.safetensors, e.g. outputs/<run>/checkpoints/last/pretrained_model)")


def check_dataset_folder(root: Path) -> dict:
    """The dataset's info.json, if it is a complete dataset in this LeRobot's format; else a clear error."""
    root = Path(root)
    try:
        info = json.loads((root / "meta" / "info.json").read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise HubError(f"{root}/meta/info.json cannot be read: {e}") from None
    version, expected = info.get("codebase_version"), codebase_version()
    if version != expected:
        raise HubError(f"{root} is a LeRobotDataset {version!r}, expected {expected!r} (LeRobot "
                       f"{_lerobot_version()}); convert it with LeRobot's dataset converter first")
    if (root / STAGING_DIRNAME).exists():
        raise HubError(f"{root} holds an unfinished collection ({STAGING_DIRNAME}/); finish it with "
                       "`lerobot-lfp collect ... --resume` first")
    if not info.get("total_episodes"):
        raise HubError(f"{root} holds no episodes (meta/info.json total_episodes = {info.get('total_episodes')})")
    return info


def check_policy_folder(folder: Path) -> dict:
    """The policy's config.json as a dict, if the folder has what lerobot-eval loads."""
    folder = Path(folder)
    missing = [n for n in ("config.json", "model.safetensors") if not (folder / n).is_file()]
    if missing:
        raise HubError(f"{folder} lacks {missing}; a policy folder holds config.json and model.safetensors")
    config = json.loads((folder / "config.json").read_text())
    if "type" not in config:
        raise HubError(f"{folder}/config.json has no 'type'; it is not a LeRobot policy config")
    return config


def _lerobot_version() -> str:
    import lerobot

    return lerobot.__version__
