"""Evaluate a policy on the playground's seeded test cases, one vector env per task, with LeRobot's rollout.

Each task gets its own `SyncVectorEnv` (seed s -> that task's case s of the chosen split) and LeRobot's
`eval_policy` runs it: the same observation path, processors and success signal (`final_info["is_success"]`,
set by the task oracles) as `lerobot-eval`. Envs are built one task at a time, so 18 tasks with cameras never
hold 18 sets of renderers.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_lfp.envs.tasks import TASKS, check_task_name
from lerobot_lfp.evaluation.retries import retry_summary
from lerobot_lfp.evaluation.stats import task_report

SINGLE_TASK_TYPES = ("bc",)


@dataclass
class LoadedPolicy:
    """A checkpoint with its processors, ready for LeRobot's rollout."""

    path: str
    policy: Any
    preprocessor: Any
    postprocessor: Any

    @property
    def config(self):
        return self.policy.config


def check_policy_path(path: str | Path) -> str:
    """A local checkpoint directory must hold config.json; a USER/NAME that is not a local path is a Hub id.

    `outputs/run` that does not exist is still local (its first folder does): a missing run, not a Hub repo.
    """
    p = Path(path)
    looks_local = (p.is_absolute() or str(path).startswith(".") or p.exists() or str(path).count("/") != 1
                   or Path(p.parts[0]).is_dir())
    if looks_local:
        if not p.is_dir():
            raise FileNotFoundError(f"policy checkpoint {str(path)!r} does not exist; expected a directory with "
                                    "config.json and model.safetensors (e.g. <run>/checkpoints/last/pretrained_model)")
        if not (p / "config.json").is_file():
            raise FileNotFoundError(f"{str(path)!r} has no config.json; expected a pretrained_model directory")
    return str(path)


def policy_cameras(policy_cfg) -> tuple[list[str], int]:
    """The env cameras a policy was trained with (names without `observation.images.`) and their size."""
    from lerobot_lfp.envs.playground_env import CAMERAS

    keys = list(getattr(policy_cfg, "camera_keys", []))
    cameras = [k.rsplit(".", 1)[-1] for k in keys]
    unknown = [c for c in cameras if c not in CAMERAS]
    if unknown:
        raise ValueError(f"the policy reads cameras {unknown} that the playground does not have ({list(CAMERAS)})")
    size = policy_cfg.input_features[keys[0]].shape[-1] if keys else 128
    return cameras, int(size)


def trained_dataset(folder: str | Path) -> dict:
    """The `dataset` section (repo_id, root, ...) of the train_config.json lerobot-train saved beside a checkpoint;
    {} when there is none."""
    import json

    path = Path(folder) / "train_config.json"
    return (json.loads(path.read_text()).get("dataset") or {}) if path.is_file() else {}


def load_policy(path: str | Path, device: str | None = None, policy_cfg=None) -> LoadedPolicy:
    """Load a checkpoint (local dir or Hub id) the way lerobot-eval does; `policy_cfg`: its config with overrides.

    `device` None keeps the checkpoint's device, or the CPU where it was trained on a GPU that is not here.
    """
    import torch
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.policies.factory import make_policy
    from safetensors import SafetensorError

    import lerobot_lfp
    from lerobot_lfp.envs.configuration_playground import PlaygroundEnvConfig
    from lerobot_lfp.lerobot_compat import check_processor_steps, make_pretrained_processors

    lerobot_lfp.register()
    path = local_policy_folder(check_policy_path(path))
    cfg = PreTrainedConfig.from_pretrained(path) if policy_cfg is None else policy_cfg
    cfg.pretrained_path = path
    if device is None:
        device = "cpu" if str(cfg.device).startswith("cuda") and not torch.cuda.is_available() else str(cfg.device)
    cfg.device = device
    cameras, size = policy_cameras(cfg)
    env_cfg = PlaygroundEnvConfig(cameras=cameras, image_size=size)
    check_policy_fits_env(path, cfg, env_cfg)
    check_processor_steps(path)  # before anything of the folder is built: its processor steps may name any class
    try:
        policy = make_policy(cfg, env_cfg=env_cfg)
    except SafetensorError as e:
        raise ValueError(f"{path}: model.safetensors cannot be read ({_first_line(e)}); expected the complete file "
                         "lerobot-train saved (copy or download it again)") from None
    policy.eval()
    pre, post = make_pretrained_processors(cfg, path, preprocessor_overrides={"device_processor": {"device": device}})
    return LoadedPolicy(path, policy, pre, post)


def local_policy_folder(path: str) -> str:
    """A local folder as it is; a Hub id downloaded once, whole, into the Hub cache (its snapshot folder is returned).

    What is checked before loading (`check_processor_steps`) must be what is loaded: resolving the id again for each
    file would let the repo change between the check and the load."""
    if Path(path).is_dir():
        return path
    from huggingface_hub import snapshot_download
    from huggingface_hub.errors import HfHubHTTPError, LocalEntryNotFoundError, RepositoryNotFoundError

    try:
        return snapshot_download(repo_id=path, repo_type="model", allow_patterns=["*.json", "*.safetensors"])
    except RepositoryNotFoundError:
        raise FileNotFoundError(f"policy {path!r}: no such local folder, and no model repo of that name on the Hub "
                                "(or it is private and the token cannot read it)") from None
    except LocalEntryNotFoundError:
        raise FileNotFoundError(f"policy {path!r}: no such local folder, and it is not in the Hub cache "
                                "(HF_HUB_OFFLINE is set, or the Hub cannot be reached)") from None
    except HfHubHTTPError as e:
        raise FileNotFoundError(f"policy {path!r}: the Hub download failed ({_first_line(e)})") from None


def check_policy_fits_env(path: str, policy_cfg, env_cfg) -> None:
    """The policy's saved state and action sizes are the desk's: LeRobot builds the network from the env's features
    and would fail loading the weights with a `size mismatch for <layer>` that names neither."""
    from lerobot.utils.constants import ACTION, OBS_STATE

    saved = {**(policy_cfg.input_features or {}), **(policy_cfg.output_features or {})}
    desk = {OBS_STATE: env_cfg.features["agent_pos"].shape, ACTION: env_cfg.features[ACTION].shape}
    differ = {k: (tuple(saved[k].shape), tuple(v)) for k, v in desk.items() if k in saved
              and tuple(saved[k].shape) != tuple(v)}
    if differ:
        sizes = "; ".join(f"{k} {'x'.join(map(str, have))} (the desk's: {'x'.join(map(str, want))})"
                          for k, (have, want) in differ.items())
        raise ValueError(f"policy {path} was trained on other sizes than the playground desk has: {sizes}")


def _first_line(e: BaseException) -> str:
    return str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__


def tasks_for(policy_cfg, task: str, goals: str = "standard") -> list[str]:
    """The tasks to evaluate for `--env.task` and `--env.goals`: bc is evaluated on the task it was trained for;
    withdrawn goals on the tasks that have them (`envs.scene_goals.WITHDRAWN_TASKS`), compound goals as one
    "compound" task."""
    from lerobot_lfp.envs.scene_goals import COMPOUND_TASK, WITHDRAWN_TASKS, check_goal_kind, check_withdrawn_task

    check_goal_kind(goals)
    own = getattr(policy_cfg, "task", None)
    if goals == "compound":
        if policy_cfg.type in SINGLE_TASK_TYPES:
            raise ValueError(f"a {policy_cfg.type} policy does one task; compound goals hold two")
        if task not in ("all", COMPOUND_TASK):
            raise ValueError(f"--env.goals=compound runs --env.task={COMPOUND_TASK} (or all); got --env.task={task}")
        return [COMPOUND_TASK]
    if task == COMPOUND_TASK:
        raise ValueError(f"--env.task={COMPOUND_TASK} needs --env.goals=compound")
    pool = WITHDRAWN_TASKS if goals == "withdrawn" else TASKS
    check = check_withdrawn_task if goals == "withdrawn" else check_task_name
    if policy_cfg.type in SINGLE_TASK_TYPES:
        if task == "all":
            if own is None:
                raise ValueError(f"a {policy_cfg.type} policy does one task; pass --env.task=<one of {list(pool)}>")
            return [check(own)]
        return [check(task)]
    if task == "play":
        raise ValueError("--env.task=play has no goal and no success signal; evaluate on 'all' or one task")
    return list(pool) if task == "all" else [check(task)]


def make_task_env(env_cfg, task: str, n_envs: int, action_log: dict | None = None, recorder=None, policy=None,
                  human_view_size: int = 0):
    """A SyncVectorEnv of `n_envs` copies of one task's env (same-step autoreset, as lerobot's make_env).

    With `action_log`, each seeded episode's commanded actions and success land in it, keyed by seed. With a
    `recorder` (a `lerobot_lfp.viz.rollout_recorder.RolloutRecorder`), env 0's first episode is recorded, with
    the static camera rendered for the human at `human_view_size` px when the env has no cameras.
    """
    import gymnasium as gym

    from lerobot_lfp.envs.registration import gym_id, register_gym_envs
    from lerobot_lfp.evaluation.action_log import ActionLog

    register_gym_envs()

    def make_one(i: int):
        env = gym.make(gym_id(task), disable_env_checker=True, **env_cfg.gym_kwargs)
        if action_log is not None:
            env = ActionLog(env, action_log)
        if recorder is not None and i == 0:
            from lerobot_lfp.evaluation.rerun_log import RerunLog

            env = RerunLog(env, recorder, policy, human_view_size)
        return env

    return gym.vector.SyncVectorEnv([lambda i=i: make_one(i) for i in range(n_envs)],
                                    autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)


def task_rollout_env(loaded: LoadedPolicy, task: str, n_envs: int, split: str = "test"):
    """(env config, vector env, env pre- and postprocessor) of one task's state-only cases, for the loops that step a
    policy themselves (`policy_action`)."""
    from lerobot.envs.factory import make_env_pre_post_processors

    from lerobot_lfp.envs.configuration_playground import PlaygroundEnvConfig

    cfg = PlaygroundEnvConfig(task=task, cameras=[], split=split)
    env_pre, env_post = make_env_pre_post_processors(env_cfg=cfg, policy_cfg=loaded.config)
    return cfg, make_task_env(cfg, task, n_envs), env_pre, env_post


def policy_action(loaded: LoadedPolicy, venv, observation: dict, env_pre, env_post) -> np.ndarray:
    """The actions (n_envs, 8) the policy takes on a vector env's observation, through the processors lerobot-eval's
    rollout uses. For loops that need what `eval_policy` does not give: every state of an episode (its
    `return_episode_data` cannot stack the playground's nested goal observation) or a start moved by hand."""
    import torch
    from lerobot.envs.utils import preprocess_observation

    from lerobot_lfp.lerobot_compat import add_env_task

    batch = loaded.preprocessor(env_pre(add_env_task(venv, preprocess_observation(observation))))
    with torch.inference_mode():
        action = loaded.policy.select_action(batch)
    return env_post({"action": loaded.postprocessor(action)})["action"].cpu().numpy()


def rollout_success(loaded: LoadedPolicy, venv, obs: dict, env_pre, env_post, steps: int) -> bool:
    """Step a one-env vector env from `obs` with the policy (`policy_action`) until the episode ends or `steps`
    run out; whether it ended in success. For probes that edit the start or the goal by hand first."""
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = venv.step(policy_action(loaded, venv, obs, env_pre, env_post))
        if terminated[0] or truncated[0]:
            return bool(reward[0] > 0)
    return False


def check_env_matches_policy(policy_cfg, env_cfg) -> None:
    """Clear errors before any rollout when the env's cameras are not the ones the policy was trained with."""
    cameras, size = policy_cameras(policy_cfg)
    env_cameras = list(env_cfg.cameras)
    if sorted(cameras) != sorted(env_cameras):
        raise ValueError(f"the policy was trained with cameras {cameras or '[] (state only)'} but the env renders "
                         f"{env_cameras or '[] (state only)'}; pass --env.cameras={cameras} (as JSON) to match")
    if cameras and size != env_cfg.image_size:
        raise ValueError(f"the policy was trained on {size} px images but the env renders {env_cfg.image_size} px; "
                         f"pass --env.image_size={size}")


def run_eval_policy(loaded: LoadedPolicy, env, env_pre, env_post, n_episodes: int, seed: int, videos: int = 0,
                    videos_dir: Path | None = None) -> dict:
    """LeRobot's own `eval_policy` on a vector env: the one rollout loop of the package (tasks and chains)."""
    from unittest import mock

    import torch
    from lerobot.scripts import lerobot_eval

    # lerobot-eval hides its per-step bars only under slurm; without a terminal they would fill the log.
    with torch.no_grad(), mock.patch.object(lerobot_eval, "inside_slurm", lambda: not sys.stderr.isatty()):
        return lerobot_eval.eval_policy(env, loaded.policy, env_pre, env_post, loaded.preprocessor,
                                        loaded.postprocessor, n_episodes=n_episodes, max_episodes_rendered=videos,
                                        videos_dir=videos_dir, start_seed=seed)


def evaluate(loaded: LoadedPolicy, env_cfg, tasks: list[str], episodes_per_task: int, *, seed: int = 0,
             batch_size: int = 10, videos_dir: Path | None = None, videos_per_task: int = 0,
             record_actions: bool = False, progress: bool = False, recorder=None, human_view_size: int = 0) -> dict:
    """Run `episodes_per_task` seeded cases (seeds seed..seed+n-1) of each task; LeRobot's eval_info schema + report.

    Returns {"per_task": [...], "per_group": {...}, "overall": {...}} as lerobot-eval writes it, plus "report"
    (per-task success with 95% intervals and the average) and, with `record_actions`, "retries". With a
    `recorder`, the first episode of each task is recorded for rerun (`human_view_size`: see make_task_env).
    """
    from lerobot.envs.factory import make_env_pre_post_processors
    from lerobot.utils.random_utils import set_seed

    if episodes_per_task < 1:
        raise ValueError(f"episodes_per_task must be >= 1, got {episodes_per_task}")
    check_env_matches_policy(loaded.config, env_cfg)
    set_seed(seed)  # the policy samples its actions (and lmp its plans): the same call gives the same numbers
    env_pre, env_post = make_env_pre_post_processors(env_cfg=env_cfg, policy_cfg=loaded.config)
    start = time.time()
    per_task, successes, rollouts = [], {}, []
    for task_id, task in enumerate(tasks):
        log: dict | None = {} if record_actions else None
        env = make_task_env(env_cfg, task, min(batch_size, episodes_per_task), log, recorder, loaded.policy,
                            human_view_size)
        try:
            info = run_eval_policy(loaded, env, env_pre, env_post, episodes_per_task, seed, videos_per_task,
                                   None if videos_dir is None else Path(videos_dir) / task)
        finally:
            env.close()
        episodes = info["per_episode"]
        successes[task] = [bool(e["success"]) for e in episodes]
        per_task.append({"task_group": "playground", "task_id": task_id, "task": task,
                         "metrics": {"successes": successes[task], "seeds": [e["seed"] for e in episodes],
                                     "video_paths": info.get("video_paths", [])}})
        if log is not None:
            rollouts += [(task, log[e["seed"]][0], bool(e["success"])) for e in episodes if e["seed"] in log]
        if progress:
            print(f"  {task}: {100 * np.mean(successes[task]):.0f}% of {episodes_per_task}", flush=True)
    report = task_report(successes)
    all_ok = [s for v in successes.values() for s in v]
    overall = {"pc_success": 100 * float(np.mean(all_ok)), "n_episodes": len(all_ok), "eval_s": time.time() - start}
    out = {"per_task": per_task, "per_group": {"playground": dict(overall)}, "overall": overall, "report": report}
    from lerobot_lfp.envs.scene_goals import COMPOUND_TASK

    if COMPOUND_TASK in successes:
        from lerobot_lfp.evaluation.scene_goals import compound_report

        seeds = next(t["metrics"]["seeds"] for t in per_task if t["task"] == COMPOUND_TASK)
        out["compound"] = compound_report(seeds, successes[COMPOUND_TASK], env_cfg.split)
    if record_actions:
        out["retries"] = retry_summary(rollouts)
    return out

