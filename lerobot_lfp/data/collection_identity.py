"""What a collection's episodes are made from, kept with the dataset so `--resume` only continues the same one.

Each episode is a pure function of its spec (kind, index, seed, length), so a resumed collection adds the episodes a
straight run would have made, but only when it is the same collection: `collect demos --resume` into a play dataset,
or `--resume` with another `--seed` or `--episode-minutes`, would append episodes of another kind or mix two seeds
into one dataset and say nothing. `meta/lfp_collection.json` records the options that decide the episodes when the
dataset is created; a resume compares them and refuses, naming each option that differs.
"""

from __future__ import annotations

import json
from pathlib import Path

from lerobot_lfp.data.dataset_files import atomic_write_json
from lerobot_lfp.errors import UserError

IDENTITY_PATH = "meta/lfp_collection.json"
_FLAGS = {
    "kind": "collect",
    "seed": "--seed",
    "episode_minutes": "--episode-minutes",
    "tasks": "--tasks",
    "per_task": "--per-task",
    "noise": "--noise",
    "noise_moving": "--noise-moving",
    "noise_clear": "--noise-clear",
}


class OtherCollectionError(UserError, ValueError):
    """`--resume` of a dataset that another collection (other kind, seed, episode length...) made."""


def collection_identity(kind: str, seed: int, **options) -> dict:
    """The options that decide a collection's episodes (`--minutes` is not one: it only says how many)."""
    return json.loads(json.dumps({"kind": kind, "seed": seed, **options}))  # the form it has once read back


def read_identity(root: str | Path) -> dict | None:
    path = Path(root) / IDENTITY_PATH
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise OtherCollectionError(f"{path} cannot be read ({e}); expected the JSON `collect` wrote") from None
    if not isinstance(data, dict):
        raise OtherCollectionError(f"{path} holds a {type(data).__name__}, expected a JSON object")
    return data


def differences(have: dict, want: dict) -> list[str]:
    """One phrase per option whose value differs, naming its command-line flag."""
    out = []
    for key in sorted(set(have) | set(want), key=lambda k: (list(_FLAGS).index(k) if k in _FLAGS else 99, k)):
        if have.get(key) != want.get(key):
            flag = _FLAGS.get(key, key)
            if key == "kind":
                out.append(f"it holds a `collect {have.get(key)}` collection, this is `collect {want.get(key)}`")
            else:
                out.append(f"{flag} {json.dumps(have.get(key))} there, {json.dumps(want.get(key))} here")
    return out


def claim_identity(root: str | Path, identity: dict, episodes_on_disk: int) -> None:
    """Record `identity` for a dataset with no episode yet; for one with episodes, refuse unless it was collected
    with the same identity. Call it holding the dataset's writer lock."""
    root = Path(root)
    identity = collection_identity(**identity)
    if episodes_on_disk == 0:
        atomic_write_json(identity, root / IDENTITY_PATH)
        return
    have = read_identity(root)
    if have is None:
        raise OtherCollectionError(
            f"cannot resume {root}: it holds {episodes_on_disk} episodes but no {IDENTITY_PATH}, so whether they come "
            "from this collection (kind, seed, episode length) cannot be checked; collect into another root (or, "
            f"if they are from this very command, write {json.dumps(identity)} to {root / IDENTITY_PATH})"
        )
    diffs = differences(have, identity)
    if diffs:
        raise OtherCollectionError(
            f"cannot resume {root} ({episodes_on_disk} episodes): "
            + "; ".join(diffs)
            + "; resume with the options it was collected with, or choose another root"
        )


def release_identity(root: str | Path) -> None:
    """Forget the identity of a dataset that got no episode (the writer then removes the empty dataset whole)."""
    (Path(root) / IDENTITY_PATH).unlink(missing_ok=True)
