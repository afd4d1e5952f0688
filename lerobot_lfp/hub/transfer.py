"""Push a local dataset or policy folder to the Hub and pull one back, with clear errors and safe reruns.

Datasets: one commit of the dataset's own files (`upload_files`: metadata, data, videos and the card from
`datasets_cards/` that `lerobot-lfp collect` wrote as `README.md`; nothing else in the root), then LeRobot's version
tag (`v3.0`), which `LeRobotDataset(repo_id)` and `lerobot-train --dataset.repo_id` need. Policies: one commit of
the `pretrained_model` folder's own files (config, weights, processors, train config without local paths) plus a
model card (`model_card`), which is what `lerobot-eval --policy.path=USER/NAME` loads.

A pull goes into an empty (or missing) folder only, or into the folder of an unfinished pull of the same repo; a
folder that holds anything else is refused, and `replace=True` downloads beside it and swaps the finished download
in whole, so nothing of the old folder is overwritten file by file or left behind.

Reruns complete an interrupted transfer: an upload commits nothing until its last request, LFS objects that
already reached the Hub are not sent again, and an unchanged commit is skipped before the tag is (re)made; a
download keeps finished files (checked against the Hub's ETag) and resumes a partial one with an HTTP Range.
"""

from __future__ import annotations

import glob
import json
import os
import shutil
from pathlib import Path

from lerobot_lfp.hub.errors import HubError
from lerobot_lfp.hub.local_folder import (
    DATASET,
    POLICY,
    check_dataset_folder,
    check_policy_folder,
    codebase_version,
    folder_kind,
)
from lerobot_lfp.hub.upload_files import dataset_upload_paths, policy_upload_files

PULL_MARKER = ".cache/lerobot_lfp_pull.json"  # in a folder a pull is downloading into: which repo


def check_repo_id(repo_id: str) -> str:
    parts = repo_id.split("/")
    if len(parts) != 2 or not all(parts):
        raise HubError(f"repo id {repo_id!r} must look like USER/NAME")
    return repo_id


def _check_online(write: bool) -> str | None:
    from huggingface_hub import constants, get_token

    if constants.HF_HUB_OFFLINE:
        raise HubError("HF_HUB_OFFLINE is set: the Hub cannot be reached; unset it (or set HF_HUB_OFFLINE=0)")
    token = get_token()
    if write and not token:
        raise HubError("no Hugging Face token: set HF_TOKEN or run `hf auth login` (a token with write access)")
    return token


def _hub_call(what: str, repo_id: str, fn, /, *args, **kwargs):
    """Run a huggingface_hub call, turning its errors into one clear HubError."""
    try:
        return fn(*args, **kwargs)
    except Exception as e:
        clear = _clear_error(what, repo_id, e)
        if clear is None:
            raise
        raise clear from None


def _clear_error(what: str, repo_id: str, e: Exception) -> HubError | None:
    import requests
    from huggingface_hub.errors import HfHubHTTPError, RepositoryNotFoundError, RevisionNotFoundError

    if isinstance(e, RepositoryNotFoundError):
        return HubError(f"{what}: repo {repo_id} not found on {_endpoint()} (or it is private and the token cannot "
                        "read it)")
    if isinstance(e, RevisionNotFoundError):
        return HubError(f"{what}: {repo_id} has no such revision ({_first_line(e)})")
    if isinstance(e, HfHubHTTPError):
        status = e.response.status_code if e.response is not None else "?"
        hint = " (is the token valid and allowed to write there?)" if status in (401, 403) else ""
        return HubError(f"{what} {repo_id} failed with HTTP {status}{hint}: {_first_line(e)}")
    if isinstance(e, requests.ConnectionError | requests.Timeout):
        return HubError(f"{what}: cannot reach {_endpoint()} ({type(e).__name__}); check the network or HF_ENDPOINT")
    return None


def _endpoint() -> str:
    from huggingface_hub import constants

    return constants.ENDPOINT


def _first_line(e: Exception) -> str:
    return str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__


# ----- push ----------------------------------------------------------------------------------------------------
def push(folder: str | Path, repo_id: str, private: bool = False, eval_info: Path | None = None,
         dataset_repo_id: str | None = None) -> str:
    """Upload `folder` (a dataset root or a policy folder) to `repo_id`; returns a one-line summary."""
    folder, repo_id = Path(folder), check_repo_id(repo_id)
    kind = folder_kind(folder)
    if kind == DATASET:
        return _push_dataset(folder, repo_id, private)
    return _push_policy(folder, repo_id, private, eval_info, dataset_repo_id)


def _push_dataset(root: Path, repo_id: str, private: bool) -> str:
    from huggingface_hub import HfApi
    from huggingface_hub.errors import RevisionNotFoundError

    info = check_dataset_folder(root)
    if not (root / "README.md").is_file():
        raise HubError(f"{root} has no README.md dataset card; `lerobot-lfp collect` writes one from "
                       "datasets_cards/ (or render it with lerobot_lfp.data.cards.write_dataset_card)")
    paths = dataset_upload_paths(root, info)
    _check_online(write=True)
    api = HfApi()
    _hub_call("create dataset repo", repo_id, api.create_repo, repo_id, repo_type="dataset", private=private,
              exist_ok=True)
    commit = _hub_call("upload dataset", repo_id, api.upload_folder, repo_id=repo_id, repo_type="dataset",
                       folder_path=str(root), allow_patterns=[glob.escape(p) for p in paths],
                       commit_message=f"Upload LeRobotDataset {info['codebase_version']} with lerobot_lfp")
    tag = codebase_version()
    try:
        api.delete_tag(repo_id, tag=tag, repo_type="dataset")  # as LeRobot does: the tag follows the newest push
    except RevisionNotFoundError:
        pass
    _hub_call("tag dataset", repo_id, api.create_tag, repo_id, tag=tag, revision=commit.oid, repo_type="dataset")
    return (f"pushed dataset {root} ({info['total_episodes']} episodes, {info['total_frames']} frames) to "
            f"{repo_id}, tagged {tag} at {commit.oid[:10]}")


def _push_policy(folder: Path, repo_id: str, private: bool, eval_info: Path | None,
                 dataset_repo_id: str | None) -> str:
    from huggingface_hub import CommitOperationAdd, HfApi

    from lerobot_lfp.hub.model_card import policy_model_card

    config = check_policy_folder(folder)
    files = policy_upload_files(folder)  # before the card loads the policy: a refused folder is never loaded
    if eval_info is None and (folder / "eval_info.json").is_file():
        eval_info = folder / "eval_info.json"
    card = policy_model_card(folder, eval_info, dataset_repo_id)
    _check_online(write=True)
    operations = [CommitOperationAdd(path_in_repo=name, path_or_fileobj=what if isinstance(what, bytes) else str(what))
                  for name, what in sorted(files.items())]
    operations.append(CommitOperationAdd(path_in_repo="README.md", path_or_fileobj=card.encode()))
    api = HfApi()
    _hub_call("create model repo", repo_id, api.create_repo, repo_id, repo_type="model", private=private,
              exist_ok=True)
    commit = _hub_call("upload policy", repo_id, api.create_commit, repo_id=repo_id, repo_type="model",
                       operations=operations, commit_message=f"Upload {config['type']} policy with lerobot_lfp")
    return f"pushed {config['type']} policy {folder} ({len(operations)} files) to {repo_id} at {commit.oid[:10]}"


# ----- pull ----------------------------------------------------------------------------------------------------
def remote_kind(repo_id: str) -> str:
    """DATASET if `repo_id` is a dataset repo, POLICY if it is a model repo; a clear error if neither exists."""
    from huggingface_hub import HfApi
    from huggingface_hub.errors import RepositoryNotFoundError

    api = HfApi()
    for repo_type, kind in (("dataset", DATASET), ("model", POLICY)):
        try:
            api.repo_info(repo_id, repo_type=repo_type)
            return kind
        except RepositoryNotFoundError:
            continue
        except Exception as e:
            clear = _clear_error("look up", repo_id, e)
            if clear is None:
                raise
            raise clear from None
    raise HubError(f"no dataset or model repo named {repo_id} on {_endpoint()} (or it is private and the token "
                   "cannot read it)")


def pull(repo_id: str, root: str | Path, replace: bool = False) -> str:
    """Download dataset or policy `repo_id` into `root`; rerunning completes an interrupted pull. A `root` that holds
    anything but an unfinished pull of `repo_id` is refused, unless `replace`: then it is replaced whole."""
    from huggingface_hub import HfApi, snapshot_download

    repo_id, root = check_repo_id(repo_id), Path(root)
    _check_online(write=False)
    kind = remote_kind(repo_id)
    target = pull_target(repo_id, root, replace)
    if kind == DATASET:
        tag = codebase_version()
        refs = _hub_call("list tags of", repo_id, HfApi().list_repo_refs, repo_id, repo_type="dataset")
        tags = sorted(t.name for t in refs.tags)
        if tag not in tags:
            raise HubError(f"dataset {repo_id} has no {tag} tag (tags: {tags or 'none'}): it is not a LeRobotDataset "
                           f"{tag}, which this LeRobot reads; push it with `lerobot-lfp hub push`")
        _claim(target, repo_id)
        _hub_call("download dataset", repo_id, snapshot_download, repo_id, repo_type="dataset", revision=tag,
                  local_dir=str(target))
        info = check_dataset_folder(target)
        _finish(target, root)
        return f"pulled dataset {repo_id}@{tag} ({info['total_episodes']} episodes, {info['total_frames']} " \
               f"frames) into {root}" + (" (replacing what it held)" if target != root else "")
    _claim(target, repo_id)
    _hub_call("download policy", repo_id, snapshot_download, repo_id, repo_type="model", local_dir=str(target))
    config = check_policy_folder(target)
    _finish(target, root)
    return f"pulled {config['type']} policy {repo_id} into {root}" + (" (replacing what it held)" if target != root
                                                                        else "")


def _pulling(folder: Path) -> str | None:
    """The repo an unfinished pull into `folder` is downloading, if any."""
    try:
        return json.loads((folder / PULL_MARKER).read_text()).get("repo_id")
    except (OSError, ValueError, AttributeError):
        return None


def _shown(folder: Path) -> str:
    names = sorted(p.name for p in folder.iterdir())
    return ", ".join(names[:5]) + (f" and {len(names) - 5} more" if len(names) > 5 else "")


def pull_target(repo_id: str, root: Path, replace: bool) -> Path:
    """Where the download goes: `root` when it is missing, empty or an unfinished pull of `repo_id`; with `replace`,
    a hidden folder beside it (swapped in by `_finish`); anything else is refused before a byte is written."""
    if root.exists() and not root.is_dir():
        raise HubError(f"--root {root} is a file, expected a folder to download into")
    if not root.exists() or not any(root.iterdir()) or _pulling(root) == repo_id:
        return root
    if not replace:
        raise HubError(f"--root {root} is not empty (it holds {_shown(root)}); a pull never writes into a folder "
                       "with other files: choose an empty folder, or pass --replace to replace it whole")
    side = root.parent / f".{root.name}.lfp-pull"
    if side.exists() and _pulling(side) != repo_id:
        raise HubError(f"{side} is in the way of --replace (it is not an unfinished pull of {repo_id}); remove it")
    return side


def _claim(target: Path, repo_id: str) -> None:
    (target / PULL_MARKER).parent.mkdir(parents=True, exist_ok=True)
    (target / PULL_MARKER).write_text(json.dumps({"repo_id": repo_id}) + "\n")


def _finish(target: Path, root: Path) -> None:
    """The pull is complete: drop its marker; a replacing pull swaps its folder in for `root` (the old folder is
    set aside first and removed only once the new one is in place)."""
    (target / PULL_MARKER).unlink(missing_ok=True)
    if target == root:
        return
    old = root.parent / f".{root.name}.lfp-old"
    if old.exists():
        shutil.rmtree(old)
    os.replace(root, old)
    os.replace(target, root)
    shutil.rmtree(old, ignore_errors=True)
