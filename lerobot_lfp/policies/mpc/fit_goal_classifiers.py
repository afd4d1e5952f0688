"""`lerobot-lfp goal-classifiers`: give a trained `mpc` policy goals from a few examples of success.

For each task, N examples (default 5) come from the scripted expert on the `train` split's seeded cases (never a
validation or test scene): the scene it started from and the state where the task's oracle fired. Negatives come
from the play dataset the model was trained on. The fitted classifiers are written with a copy of the policy whose
config says `goal=classifier`; `lerobot-eval` / `lerobot-lfp eval` then run it with no special path.

    lerobot-lfp goal-classifiers --policy-path outputs/mpc_state/checkpoints/last/pretrained_model \\
        --output-dir outputs/mpc_state/classifier5 --examples 5
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

PLAY_PAIRS = 20_000  # negative (earlier, later) frame pairs drawn from play
PLAY_MAX_GAP = 200  # frames between a pair's two states at most (the longest scene-change window)


def expert_examples(tasks: list[str], count: int, split: str = "train") -> tuple[np.ndarray, np.ndarray]:
    """(T, N, D) raw observation.state at the start of each of the first `count` cases of each task, and where the
    expert finished it."""
    from lerobot_lfp.envs.controller import EndEffectorController
    from lerobot_lfp.envs.scene import Scene
    from lerobot_lfp.envs.test_cases import make_test_case

    if count < 1:
        raise ValueError(f"need at least 1 example per task, got {count}")
    scene = Scene()
    controller = EndEffectorController(scene)
    starts, goals = [], []
    for task in tasks:
        s, g = [], []
        for i in range(count):
            case = make_test_case(scene, controller, task, i, split)
            g.append(case.goal_state)
            scene.set_state(case.initial)
            s.append(scene.observation_state())
        starts.append(s)
        goals.append(g)
    return np.asarray(starts, dtype=np.float32), np.asarray(goals, dtype=np.float32)


def training_dataset(policy_dir: str | Path, root: str | None = None) -> tuple[str, str]:
    """(repo id, root) of the play dataset a checkpoint was trained on (its train_config.json), or `root` given."""
    from lerobot_lfp.evaluation.runner import trained_dataset

    dataset = trained_dataset(policy_dir)
    root = root or dataset.get("root")
    if root is None:
        raise FileNotFoundError(f"{policy_dir} has no train_config.json naming its dataset: name the play dataset "
                                "with --dataset-root")
    return dataset.get("repo_id") or "local/play", root


def play_windows(policy_dir: str | Path, root: str | None, frames: int, seed: int = 0):
    """The play a checkpoint was trained on, in memory (`InMemoryWindows`: states, actions and episode bounds)."""
    from lerobot_lfp.data.windows import InMemoryWindows

    repo_id, root = training_dataset(policy_dir, root)
    return InMemoryWindows.from_lerobot(repo_id, root, kappa_low=frames, kappa_high=frames, window_frames=frames,
                                        image_keys=[], seed=seed)


def save_with_processors(loaded, out: Path) -> None:
    """The policy and its (unchanged) processors, as lerobot-train writes a pretrained_model folder."""
    out.mkdir(parents=True, exist_ok=True)
    for thing in (loaded.policy, loaded.preprocessor, loaded.postprocessor):
        thing.save_pretrained(out)


def normalizer_stats(preprocessor) -> tuple[np.ndarray, np.ndarray]:
    """observation.state's mean and std as the policy's own normalizer step holds them."""
    from lerobot.utils.constants import OBS_STATE

    for step in preprocessor.steps:
        stats = getattr(step, "stats", None)
        if stats and OBS_STATE in stats:
            s = stats[OBS_STATE]
            return np.asarray(s["mean"], dtype=np.float32), np.asarray(s["std"], dtype=np.float32)
    raise ValueError(f"the policy's preprocessor has no normalizer stats for {OBS_STATE}")


def fit(policy_path: str, output_dir: str, examples: int = 5, dataset_root: str | None = None, steps: int = 2000,
        seed: int = 0) -> dict:
    import torch

    from lerobot_lfp.envs.tasks import TASKS
    from lerobot_lfp.evaluation.runner import load_policy
    from lerobot_lfp.policies.mpc.goal_classifier import GoalClassifiers, fit_goal_classifiers, play_pairs

    loaded = load_policy(policy_path, device="cpu")
    policy, cfg = loaded.policy, loaded.policy.config
    if cfg.type != "mpc":
        raise ValueError(f"goal classifiers are for mpc policies; {policy_path} is a {cfg.type!r} policy")
    if cfg.pixels:
        raise ValueError(f"goal classifiers score states; {policy_path} is a pixel mpc (image_keys={cfg.image_keys})")
    mean, std = normalizer_stats(loaded.preprocessor)
    norm = lambda x: torch.as_tensor((x - mean) / np.maximum(std, 1e-8))  # noqa: E731 - LeRobot's MEAN_STD
    tasks = list(TASKS)
    starts, goals = expert_examples(tasks, examples)
    play = play_windows(loaded.path, dataset_root, 2, seed)
    a, b = play_pairs(play.state.numpy(), play.episode_from.numpy(), play.episode_to.numpy(), PLAY_PAIRS,
                      PLAY_MAX_GAP, seed)
    torch.manual_seed(seed)
    classifiers = GoalClassifiers(len(tasks), cfg.state_dim, cfg.goal_classifier_hidden_dim)
    classifiers.used.copy_((policy.cost_weight > 0).float())
    report = fit_goal_classifiers(classifiers, norm(starts), norm(goals), norm(a), norm(b), steps=steps, seed=seed)
    cfg.goal, cfg.goal_tasks = "classifier", tasks
    policy.attach_goal_classifiers(classifiers)
    out = Path(output_dir)
    save_with_processors(loaded, out)
    report = {"examples_per_task": examples, "play_pairs": len(a), "dataset_root": str(play.root), **report}
    (out / "goal_classifiers.json").write_text(json.dumps(report, indent=1))
    return report


def add_parser(sub) -> None:
    p = sub.add_parser("goal-classifiers", help="fit an mpc policy's 5-example success classifiers (goal=classifier)")
    p.add_argument("--policy-path", required=True, help="a trained mpc checkpoint's pretrained_model folder")
    p.add_argument("--output-dir", required=True, help="where the policy with its classifiers is written")
    p.add_argument("--examples", type=int, default=5, help="examples of success per task (train-split cases)")
    p.add_argument("--dataset-root", default=None, help="the play dataset for negatives (default: the policy's own)")
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--seed", type=int, default=0)


def run(args: argparse.Namespace) -> int:
    report = fit(args.policy_path, args.output_dir, args.examples, args.dataset_root, args.steps, args.seed)
    recognised = [v for k, v in report.items() if k.startswith("examples_recognised_")]
    print(f"fitted {len(recognised)} goal classifiers from {args.examples} examples each: examples recognised "
          f"{np.mean(recognised):.0%}, starts rejected {report['starts_rejected']:.0%}; wrote {args.output_dir}")
    return 0
