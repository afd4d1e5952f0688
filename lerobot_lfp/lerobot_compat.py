"""The seam between lerobot_lfp and the two LeRobots it runs on: 0.4.4 (Python 3.11) and 0.6.x (Python >= 3.12).

A name whose home differs between the two versions is looked up here, once, and the rest of the package imports it
from this module; so does every reach into a LeRobot object's internals (the episode writer's staging). Imports stay
lazy (inside functions): LeRobot is heavy to import.
"""

from __future__ import annotations

from typing import Any


def default_features() -> dict[str, Any]:
    """LeRobot's per-frame bookkeeping columns (index, timestamp, ...): `lerobot.datasets.utils` in 0.4.4,
    `lerobot.utils.constants` in 0.6."""
    try:
        from lerobot.utils.constants import DEFAULT_FEATURES
    except ImportError:
        from lerobot.datasets.utils import DEFAULT_FEATURES
    return DEFAULT_FEATURES


def dataset_to_policy_features(features: dict[str, dict]) -> dict:
    """`lerobot.datasets.utils` in 0.4.4, `lerobot.utils.feature_utils` in 0.6."""
    try:
        from lerobot.utils.feature_utils import dataset_to_policy_features as convert
    except ImportError:
        from lerobot.datasets.utils import dataset_to_policy_features as convert
    return convert(features)


def add_env_task(env, observation: dict) -> dict:
    """The vector env's task strings into `observation["task"]`, as lerobot-eval's rollout does: 0.4.4's
    `lerobot.envs.utils.add_envs_task`; 0.6 inlined the same `env.call("task_description")` into its rollout."""
    try:
        from lerobot.envs.utils import add_envs_task
    except ImportError:
        try:
            observation["task"] = list(env.call("task_description"))
        except (AttributeError, NotImplementedError):
            observation["task"] = [""] * env.num_envs
        return observation
    return add_envs_task(env, observation)


# ----- the episode writer's hold on a LeRobotDataset (data/episode_writer.py) ---------------------------------------
# 0.4.4 keeps the write state on the dataset and its metadata (`root`, `latest_episode`, `metadata_buffer`); 0.6 moved
# it into a `DatasetWriter` (`dataset.writer`) that finalizes once. Both write a resumed episode into new files when
# their "latest episode" is None and `meta.episodes` lists the committed rows: that is the path the writer takes.


def open_dataset_for_append(repo_id: str, root, video_backend: str):
    """An existing dataset, ready for add_frame / save_episode: 0.4.4's plain constructor, 0.6's `resume`."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    if hasattr(LeRobotDataset, "resume"):
        return LeRobotDataset.resume(repo_id, root=root, video_backend=video_backend)
    return LeRobotDataset(repo_id, root=root, video_backend=video_backend)


def committed_episode_rows(dataset) -> list[dict]:
    """The dataset's `meta/episodes` rows without their stats columns."""
    episodes = dataset.meta.episodes
    rows = episodes.to_list() if hasattr(episodes, "to_list") else list(episodes or [])
    return [{k: v for k, v in row.items() if not k.startswith("stats/")} for row in rows]


def write_next_episode_to(dataset, root, rows: list[dict]) -> None:
    """Point the dataset's writes at `root` (the writer's staging folder) and make its next `save_episode` start
    new data, video and episodes-metadata files after `rows` (the committed episodes), as a resumed recording does."""
    from pathlib import Path

    root = Path(root)
    dataset.root = root
    dataset.meta.root = root
    dataset.meta.episodes = rows
    dataset.meta.latest_episode = None
    try:
        from lerobot.datasets.dataset_writer import DatasetWriter
    except ImportError:  # 0.4.4: the write state lives on the dataset itself
        dataset.latest_episode = None
        return

    old = dataset.writer
    if old is not None:
        old.finalize()
    dataset.meta._finalized = False  # noqa: SLF001 -- 0.6's metadata finalizes once; each episode finalizes it
    dataset.writer = DatasetWriter(meta=dataset.meta, root=root, rgb_encoder=None, depth_encoder=None,
                                   encoder_threads=None, batch_encoding_size=1,
                                   initial_frames=dataset.meta.total_frames)
    dataset._is_finalized = False  # noqa: SLF001


def latest_saved_episode(dataset) -> dict:
    """The row `save_episode` + `finalize` just wrote (0.4.4 keeps each value in a one-element list)."""
    row = dict(dataset.meta.latest_episode)
    if isinstance(row["episode_index"], list):
        row = {k: v[0] for k, v in row.items()}
    return row


def drop_unsaved_episode_metadata(dataset) -> None:
    """Forget episode rows not yet flushed, so a discarded episode's row is not written by a later finalize."""
    buffer = getattr(dataset.meta, "metadata_buffer", None)  # 0.4.4
    if buffer is None:
        buffer = getattr(dataset.meta, "_metadata_buffer", [])  # 0.6
    buffer.clear()


def stop_image_writer(dataset) -> None:
    """0.4.4's `dataset.stop_image_writer()`; 0.6's `dataset.writer.stop_image_writer()`."""
    if hasattr(dataset, "stop_image_writer"):
        dataset.stop_image_writer()
    elif getattr(dataset, "writer", None) is not None:
        dataset.writer.stop_image_writer()


# ----- lerobot-train's arguments and dataset (train.py) ---------------------------------------------------------------

EVAL_FREQ_NAMES = ("eval_freq", "env_eval_freq")  # 0.4.4's name, 0.6's name of the in-training env eval period


def eval_freq_field() -> str:
    """The name of lerobot-train's in-training evaluation period: `eval_freq` in 0.4.4, `env_eval_freq` in 0.6."""
    import dataclasses

    from lerobot.configs.train import TrainPipelineConfig

    names = {f.name for f in dataclasses.fields(TrainPipelineConfig)}
    return "env_eval_freq" if "env_eval_freq" in names else "eval_freq"


def eval_freq_arg(steps: int) -> str:
    """`--eval_freq=N` or `--env_eval_freq=N`, whichever the installed lerobot-train takes."""
    return f"--{eval_freq_field()}={steps}"


def translate_train_args(argv: list[str]) -> list[str]:
    """lerobot-train arguments written for either LeRobot, for the installed one: the eval period's flag, and a
    `--config_path` JSON that names it the other way (a translated copy in a temp file)."""
    import atexit
    import json
    import os
    import tempfile

    field = eval_freq_field()
    other = next(n for n in EVAL_FREQ_NAMES if n != field)
    out = []
    for arg in argv:
        if arg.startswith(f"--{other}="):
            arg = f"--{field}=" + arg.split("=", 1)[1]
        elif arg.startswith("--config_path=") and arg.endswith(".json"):
            from pathlib import Path

            path = Path(arg.split("=", 1)[1])
            config = json.loads(path.read_text()) if path.is_file() else {}
            if other in config:
                config[field] = config.pop(other)
                tmp = tempfile.NamedTemporaryFile("w", suffix=".json", prefix=f"{path.stem}_", delete=False)
                with tmp:
                    json.dump(config, tmp, indent=2)
                atexit.register(os.unlink, tmp.name)  # read by lerobot-train in this process; gone when it ends
                arg = f"--config_path={tmp.name}"
        out.append(arg)
    return out


def patch_train_dataset(lerobot_train, make_dataset):
    """A context manager under which lerobot-train builds its training dataset with `make_dataset(cfg)`.

    0.4.4's lerobot-train calls `make_dataset(cfg)`; 0.6's calls `make_train_eval_datasets(cfg)`, which returns
    (train, eval or None). Our windows keep their own held-out episodes (`--lfp.holdout`), so 0.6's split by
    `--dataset.eval_split` is refused rather than ignored.
    """
    from unittest import mock

    if not hasattr(lerobot_train, "make_train_eval_datasets"):
        return mock.patch.object(lerobot_train, "make_dataset", make_dataset)

    def make_train_eval_datasets(cfg):
        split = getattr(cfg.dataset, "eval_split", 0.0)
        if split:
            raise ValueError(f"--dataset.eval_split={split}: lerobot-lfp train holds episodes out itself; use "
                             "--lfp.holdout=F instead (default 0.05)")
        return make_dataset(cfg), None

    return mock.patch.object(lerobot_train, "make_train_eval_datasets", make_train_eval_datasets)


# ----- loading a policy's processors from a folder or the Hub (evaluation/runner.py) ---------------------------------
# LeRobot's `DataProcessorPipeline.from_pretrained` (0.4.4 and 0.6 alike, `_resolve_step_class`) takes each step of
# `policy_preprocessor.json` / `policy_postprocessor.json` either from its `registry_name` (a lookup in
# `ProcessorStepRegistry`) or, without one, from its `class`: a dotted path it imports and calls with the step's
# `config` before checking the result is a ProcessorStep. A folder naming `subprocess.Popen` runs a command on load.
# `check_processor_steps` reads both files first and lets only registered steps through.

PROCESSOR_CONFIG_NAMES = ("policy_preprocessor", "policy_postprocessor")


class UntrustedStepError(ValueError):
    """A processor config names a step that is not a registered ProcessorStep; nothing was imported or called."""


def processor_step_registry() -> dict[str, type]:
    """Registered processor step classes by registry name (LeRobot's and this package's)."""
    from lerobot.processor.pipeline import ProcessorStepRegistry

    return {name: ProcessorStepRegistry.get(name) for name in ProcessorStepRegistry.list()}


def check_processor_config(config: dict, source: str) -> None:
    """Refuse any step of one pipeline config that LeRobot would import or call without it being a registered
    step: a `registry_name` must be registered; a `class` alone must be the dotted path of a registered class; a
    `state_file` must be a file name (LeRobot joins it to the folder, so `../x` would read outside it)."""
    from pathlib import PurePosixPath

    registry = processor_step_registry()
    by_path = {f"{c.__module__}.{c.__qualname__}": name for name, c in registry.items()}
    steps = config.get("steps") if isinstance(config, dict) else None
    if not isinstance(steps, list):
        raise UntrustedStepError(f"{source}: expected a processor config with a 'steps' list, got "
                                 f"{type(steps).__name__ if isinstance(config, dict) else type(config).__name__}")
    for i, step in enumerate(steps):
        if not isinstance(step, dict):
            raise UntrustedStepError(f"{source}: step {i} is a {type(step).__name__}, expected an object")
        name, path, state = step.get("registry_name"), step.get("class"), step.get("state_file")
        if state is not None and (not isinstance(state, str) or PurePosixPath(state).name != state
                                  or "\\" in state or not state.endswith(".safetensors")):
            raise UntrustedStepError(f"{source}: step {i} state_file {state!r} is not a .safetensors file name in "
                                     "the policy folder; refused before loading (a state file is read from the "
                                     "folder itself, never from another path)")
        if name is not None:
            if not isinstance(name, str) or name not in registry:
                raise UntrustedStepError(f"{source}: step {i} registry_name {name!r} is not a registered processor "
                                         "step; refused before loading (install the package that registers it)")
            continue
        if not isinstance(path, str) or path not in by_path:
            raise UntrustedStepError(f"{source}: step {i} class {path!r} is not a registered processor step; "
                                     "refused before importing it (a policy folder may only name registered steps)")


def check_processor_steps(pretrained_path: str) -> None:
    """`check_processor_config` for both processor configs of a local policy folder or a Hub id (downloaded the way
    LeRobot downloads them, into the same cache). A config that is missing is left to LeRobot's own error."""
    import json
    from pathlib import Path

    for stem in PROCESSOR_CONFIG_NAMES:
        filename = f"{stem}.json"
        local = Path(pretrained_path)
        if local.is_dir():
            path = local / filename
            if not path.is_file():
                continue
        else:
            from huggingface_hub import hf_hub_download
            from huggingface_hub.errors import EntryNotFoundError

            try:
                path = Path(hf_hub_download(repo_id=str(pretrained_path), filename=filename))
            except EntryNotFoundError:
                continue
        try:
            config = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise UntrustedStepError(f"{pretrained_path}/{filename} cannot be read as JSON ({e})") from None
        check_processor_config(config, f"{pretrained_path}/{filename}")


def make_pretrained_processors(policy_cfg, pretrained_path: str, **kwargs):
    """LeRobot's `make_pre_post_processors` for a saved policy, after `check_processor_steps` passed."""
    from lerobot.policies.factory import make_pre_post_processors

    check_processor_steps(str(pretrained_path))
    return make_pre_post_processors(policy_cfg=policy_cfg, pretrained_path=pretrained_path, **kwargs)
