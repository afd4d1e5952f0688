"""What a push sends: the dataset's or policy's own files, listed one by one, and no local paths.

Uploading a folder with a few patterns left out sends whatever else lies in it (a stray `.env`, notes, another
tool's cache). A dataset push sends only the files of LeRobot's documented layout (`meta/`, `data/` and `videos/`
files as `info.json` names them, plus the card); a policy push sends the files LeRobot's loader reads (config,
weights, the two processor configs and the state files they name) and `train_config.json` with every local path
replaced by null: they say where the user's files lie and mean nothing on another machine.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from lerobot_lfp.hub.errors import HubError

DATASET_META = ("README.md", "meta/info.json", "meta/stats.json", "meta/tasks.parquet", "meta/lfp_collection.json")
POLICY_FILES = ("config.json", "model.safetensors")
PROCESSOR_FILES = ("policy_preprocessor.json", "policy_postprocessor.json")
TRAIN_CONFIG = "train_config.json"
# Fields that only ever name places on the machine that trained: nulled whatever they hold.
LOCAL_FIELDS = frozenset(
    {"root", "output_dir", "checkpoint_path", "pretrained_path", "config_path", "rabc_progress_path"}
)
_ABSOLUTE = re.compile(r"^(/|~|[A-Za-z]:[\\/]|\\\\)")


def _template_glob(template: str) -> str:
    """`data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet` -> `data/chunk-*/file-*.parquet`."""
    return re.sub(r"\{[^}]*\}", "*", template)


def _own_file(root: Path, path: Path) -> str:
    """`path` relative to `root`, refusing a link (it could point anywhere on this machine)."""
    if path.is_symlink():
        raise HubError(f"{path} is a symbolic link; a push sends the folder's own files only (copy the file in)")
    return path.relative_to(root).as_posix()


def dataset_upload_paths(root: Path, info: dict) -> list[str]:
    """The dataset's files, relative to `root`: its metadata, episodes metadata, data and videos."""
    root = Path(root)
    patterns = ["meta/episodes/*/*.parquet", _template_glob(info.get("data_path") or "data/*/*.parquet")]
    if info.get("video_path"):
        patterns.append(_template_glob(info["video_path"]))
    found = {p for pattern in patterns for p in root.glob(pattern) if p.is_file() or p.is_symlink()}
    found |= {root / name for name in DATASET_META if (root / name).is_file() or (root / name).is_symlink()}
    return sorted(_own_file(root, p) for p in found)


def policy_upload_files(folder: Path) -> dict[str, bytes | Path]:
    """The policy's files by name: a path to send as it is, or bytes (train_config.json without local paths)."""
    folder = Path(folder)
    names = [n for n in POLICY_FILES if (folder / n).exists()]
    for name in PROCESSOR_FILES:
        path = folder / name
        if not path.exists():
            continue
        names.append(name)
        try:
            steps = json.loads(path.read_text()).get("steps", [])
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError) as e:
            raise HubError(f"{path} cannot be read as a processor config ({e})") from None
        for step in steps if isinstance(steps, list) else []:
            state = step.get("state_file") if isinstance(step, dict) else None
            if state is not None:
                if not isinstance(state, str) or Path(state).name != state or not (folder / state).is_file():
                    raise HubError(f"{path}: state_file {state!r} is not a file in {folder}")
                names.append(state)
    out: dict[str, bytes | Path] = {}
    for name in names:
        _own_file(folder, folder / name)
        out[name] = folder / name
    config = _read_json(folder / "config.json")
    needed = [k for k in local_paths(config) if k != "pretrained_path"]
    if needed:  # e.g. mpc's prior_policy_path: the policy loads that folder, which another machine does not have
        raise HubError(
            f"{folder}/config.json names local paths the policy loads ({', '.join(needed)}); a pushed "
            "policy could not load them on another machine"
        )
    if "pretrained_path" in local_paths(config):
        out["config.json"] = (json.dumps(strip_local_paths(config), indent=4) + "\n").encode()
    if (folder / TRAIN_CONFIG).is_file():
        _own_file(folder, folder / TRAIN_CONFIG)
        out[TRAIN_CONFIG] = (json.dumps(strip_local_paths(_read_json(folder / TRAIN_CONFIG)), indent=4) + "\n").encode()
    return out


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise HubError(f"{path} cannot be read as JSON ({e})") from None


def local_paths(value: Any, key: str = "") -> list[str]:
    """The dotted keys of `value` that `strip_local_paths` nulls (those that hold something)."""
    if isinstance(value, dict):
        return [k for name, v in value.items() for k in local_paths(v, f"{key}.{name}" if key else name)]
    if isinstance(value, list):
        return [k for i, v in enumerate(value) for k in local_paths(v, f"{key}[{i}]")]
    last = key.rsplit(".", 1)[-1]
    return [key] if isinstance(value, str) and (last in LOCAL_FIELDS or _ABSOLUTE.match(value)) else []


def strip_local_paths(value: Any, key: str | None = None) -> Any:
    """`value` with every local path nulled: the fields in LOCAL_FIELDS, and any string that is an absolute path."""
    if isinstance(value, dict):
        return {k: strip_local_paths(v, k) for k, v in value.items()}
    if isinstance(value, list):
        return [strip_local_paths(v) for v in value]
    if isinstance(value, str) and (key in LOCAL_FIELDS or _ABSOLUTE.match(value)):
        return None
    return value
