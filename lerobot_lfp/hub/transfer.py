"""Push a local dataset or policy folder to the Hub and pull one back, with clear errors and safe reruns.

Datasets: one commit of the root (videos included, LeRobot's `images/` scratch left out) with the card from
`datasets_cards/` that `lerobot-lfp collect` wrote as `README.md`, then LeRobot's version tag (`v3.0`), which
`LeRobotDataset(repo_id)` and `lerobot-train --dataset.repo_id` need. Policies: one commit of the
`pretrained_model` folder (config, weights, processors, train config) plus a model card (`model_card`), which is
what `lerobot-eval --policy.path=USER/NAME` loads.

Reruns complete an interrupted transfer: an upload commits nothing until its last request, LFS objects that
already reached the Hub are not sent again, and an unchanged commit is skipped before the tag is (re)made; a
download keeps finished files (checked against the Hub's ETag) and resumes a partial one with an HTTP Range.
"""

from __future__ import annotations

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

POLICY_PATTERNS = ("*.json", "*.safetensors", "*.yaml", "*.md")
DATASET_IGNORE = ("images/**", ".lfp_staging/**", ".lfp_cache/**", ".cache/**")  # .lfp_cache: caches of older versions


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
    _check_online(write=True)
    api = HfApi()
    _hub_call("create dataset repo", repo_id, api.create_repo, repo_id, repo_type="dataset", private=private,
              exist_ok=True)
    commit = _hub_call("upload dataset", repo_id, api.upload_folder, repo_id=repo_id, repo_type="dataset",
                       folder_path=str(root), ignore_patterns=list(DATASET_IGNORE),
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
    if eval_info is None and (folder / "eval_info.json").is_file():
        eval_info = folder / "eval_info.json"
    card = policy_model_card(folder, eval_info, dataset_repo_id)
    _check_online(write=True)
    files = sorted({p for pattern in POLICY_PATTERNS for p in folder.glob(pattern) if p.is_file()})
    operations = [CommitOperationAdd(path_in_repo=p.name, path_or_fileobj=str(p)) for p in files
                  if p.name != "README.md"]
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


def pull(repo_id: str, root: str | Path) -> str:
    """Download dataset or policy `repo_id` into `root`; rerunning completes an interrupted pull."""
    from huggingface_hub import HfApi, snapshot_download

    repo_id, root = check_repo_id(repo_id), Path(root)
    _check_online(write=False)
    kind = remote_kind(repo_id)
    if kind == DATASET:
        tag = codebase_version()
        refs = _hub_call("list tags of", repo_id, HfApi().list_repo_refs, repo_id, repo_type="dataset")
        tags = sorted(t.name for t in refs.tags)
        if tag not in tags:
            raise HubError(f"dataset {repo_id} has no {tag} tag (tags: {tags or 'none'}): it is not a LeRobotDataset "
                           f"{tag}, which this LeRobot reads; push it with `lerobot-lfp hub push`")
        _hub_call("download dataset", repo_id, snapshot_download, repo_id, repo_type="dataset", revision=tag,
                  local_dir=str(root))
        info = check_dataset_folder(root)
        return f"pulled dataset {repo_id}@{tag} ({info['total_episodes']} episodes, {info['total_frames']} " \
               f"frames) into {root}"
    _hub_call("download policy", repo_id, snapshot_download, repo_id, repo_type="model", local_dir=str(root))
    config = check_policy_folder(root)
    return f"pulled {config['type']} policy {repo_id} into {root}"
