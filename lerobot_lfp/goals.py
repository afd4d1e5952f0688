"""Drive a trained goal-conditioned policy (lmp, gcbc) toward a goal on any robot or env.

    from lerobot_lfp.goals import GoalPolicy, goal_from_dataset

    policy = GoalPolicy.from_pretrained("outputs/run/checkpoints/last/pretrained_model")  # or a Hub id
    policy.reset(goal=goal_from_dataset("me/play", episode=3, frame=-1))  # once per episode
    while not done:
        action = policy.step(observation)  # {"observation.state": (D,), "observation.images.<cam>": image}

A goal is an observation: `observation.state` (D,) and/or `observation.images.<camera>`, the keys and shapes of the
dataset the policy was trained on (images as a robot gives them, (H, W, 3) uint8, or as a dataset frame holds them,
(3, H, W) floats in [0, 1]). A pixel policy (`vision_encoder_path`) takes its goal from the images alone; a state
policy needs the goal's state. Bad input gets one line naming what was expected and what came.

LeRobot's own loop (`predict_action`, lerobot-record) runs the same policy with the goal given once per session:
`save_goal_frame` writes a goal to a file, `with_goal` writes a copy of the checkpoint whose preprocessor carries it
(the `lfp_goal` step, `processor_lfp.GoalObservationStep`), and `lerobot-record --policy.path=<that copy>` then
drives toward it. docs/own-robot.md walks through both.
"""

from __future__ import annotations

import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from lerobot.utils.constants import OBS_IMAGES, OBS_STATE
from torch import Tensor

from lerobot_lfp.policies.common.dataset_fit import check_dataset_features
from lerobot_lfp.policies.common.processor_lfp import GoalObservationStep, StackGoalProcessorStep

GoalLike = Mapping[str, Any]


def as_image(key: str, value: Any, expected: tuple[int, ...]) -> Tensor:
    """An image as (3, H, W) float in [0, 1]: from (H, W, 3) uint8 (a robot's camera) or (3, H, W) (a dataset
    frame); an error naming the key, the shape that came and the one expected."""
    image = torch.as_tensor(np.asarray(value) if not isinstance(value, Tensor) else value)
    if image.dim() == 3 and image.shape[-1] == 3 and image.shape[0] != 3:
        image = image.permute(2, 0, 1)
    if image.dtype == torch.uint8:
        image = image.float() / 255.0
    image = image.float().contiguous()
    if tuple(image.shape) != tuple(expected):
        raise ValueError(
            f"{key} has shape {tuple(np.shape(value))}; this policy's camera gives {tuple(expected)} "
            f"(channels first) or {(*expected[1:], expected[0])} (H, W, 3)"
        )
    return image


def as_state(key: str, value: Any, expected: tuple[int, ...]) -> Tensor:
    state = torch.as_tensor(np.asarray(value) if not isinstance(value, Tensor) else value).float()
    if tuple(state.shape) != tuple(expected):
        raise ValueError(f"{key} has shape {tuple(state.shape)}; this policy was trained on {tuple(expected)}")
    return state


class GoalPolicy:
    """A goal-conditioned lerobot_lfp policy with its processors, stepped one observation at a time."""

    def __init__(self, policy, preprocessor, postprocessor) -> None:
        if not (getattr(policy, "use_goal", False) or getattr(policy, "use_plan", False)):
            raise ValueError(f"{policy.name} is not conditioned on a goal; GoalPolicy drives lmp or gcbc")
        self.policy, self.preprocessor, self.postprocessor = policy, preprocessor, postprocessor
        self.goal_step = goal_step_of(preprocessor)
        self._has_goal = False

    @classmethod
    def from_pretrained(
        cls,
        path: str | Path,
        device: str | None = None,
        dataset_features: Mapping[str, Mapping[str, Any]] | None = None,
    ) -> GoalPolicy:
        """Load a checkpoint (a local pretrained_model folder or a Hub id). `dataset_features` (a
        LeRobotDatasetMetadata's `.features`, or a robot's): refuse a checkpoint trained on other features."""
        from lerobot.configs.policies import PreTrainedConfig
        from lerobot.policies.factory import get_policy_class

        import lerobot_lfp
        from lerobot_lfp.evaluation.runner import check_policy_path, local_policy_folder
        from lerobot_lfp.lerobot_compat import check_processor_steps, make_pretrained_processors

        lerobot_lfp.register()
        path = local_policy_folder(check_policy_path(path))  # a Hub id: one snapshot, checked, then loaded
        check_processor_steps(path)  # before anything of the folder is built (docs/safety.md)
        config = PreTrainedConfig.from_pretrained(path)
        if device is None:
            device = "cpu" if str(config.device).startswith("cuda") and not torch.cuda.is_available() else None
        if device is not None:
            config.device = device
        if dataset_features is not None:
            check_dataset_features(config, dataset_features)
        config.pretrained_path = path
        policy = get_policy_class(config.type).from_pretrained(path, config=config)
        policy.eval()
        pre, post = make_pretrained_processors(
            config,
            path,
            preprocessor_overrides={"device_processor": {"device": config.device}},
        )
        return cls(policy, pre, post)

    @property
    def config(self):
        return self.policy.config

    def expected(self) -> dict[str, tuple[int, ...]]:
        """The observation keys this policy reads and their shapes (images channels first)."""
        cfg = self.config
        return {
            OBS_STATE: tuple(cfg.input_features[OBS_STATE].shape),
            **{k: tuple(cfg.input_features[k].shape) for k in cfg.camera_keys},
        }

    def set_goal(self, goal: GoalLike) -> None:
        """The goal for the episodes from now on; refused, with the expected keys and shapes, when it does not fit."""
        expected = self.expected()
        unknown = [k for k in goal if k not in expected]
        if unknown:
            raise ValueError(f"goal keys {unknown} are not observations of this policy; it reads {expected}")
        cameras = [k for k in expected if k != OBS_STATE]
        if self.config.uses_vision:  # images are the goal; the state, if given, only for the proprioception
            required = cameras
        else:
            required = list(expected)
        missing = [k for k in required if k not in goal]
        if missing:
            why = (
                "a pixel policy reads its goal from its cameras"
                if self.config.uses_vision
                else f"this {self.policy.name} reads its goal from {OBS_STATE}"
                + (" and its cameras" if cameras else "")
            )
            raise ValueError(f"the goal lacks {missing}: {why}; got keys {sorted(goal)}")
        converted = {
            k: as_state(f"goal {k}", v, expected[k]) if k == OBS_STATE else as_image(f"goal {k}", v, expected[k])
            for k, v in goal.items()
        }
        self.goal_step.set_goal(converted)
        self._has_goal = True
        self.policy.reset()

    def reset(self, goal: GoalLike | None = None) -> None:
        """Start an episode: clear the policy's memory (RNN state, action chunk, plan); set `goal` if given."""
        if goal is not None:
            self.set_goal(goal)
        self.policy.reset()
        self.preprocessor.reset()
        self.postprocessor.reset()

    @torch.no_grad()
    def step(self, observation: GoalLike) -> np.ndarray:
        """The action (A,) for the current observation (the keys of `expected()`; others are ignored)."""
        if not self._has_goal:
            raise ValueError("no goal set: call reset(goal=...) or set_goal(...) before step()")
        expected = self.expected()
        missing = [k for k in expected if k not in observation]
        if missing:
            raise ValueError(f"the observation lacks {missing}; this policy reads {expected}")
        batch = {
            k: (as_state(k, observation[k], shape) if k == OBS_STATE else as_image(k, observation[k], shape))[None]
            for k, shape in expected.items()
        }
        action = self.policy.select_action(self.preprocessor(batch))
        return self.postprocessor(action)[0].cpu().numpy()

    def save(self, out_dir: str | Path) -> Path:
        """Write the checkpoint with the current goal in its preprocessor (`with_goal`)."""
        return with_goal(self.policy, self.preprocessor, self.postprocessor, out_dir)


def goal_step_of(preprocessor) -> GoalObservationStep:
    """The preprocessor's `lfp_goal` step; one inserted before its goal-stacking step when the checkpoint predates
    it."""
    for step in preprocessor.steps:
        if isinstance(step, GoalObservationStep):
            return step
    stack = [i for i, step in enumerate(preprocessor.steps) if isinstance(step, StackGoalProcessorStep)]
    if not stack:
        raise ValueError("the preprocessor has no lfp_stack_goal step: not a lerobot_lfp goal-conditioned policy")
    step = GoalObservationStep()
    preprocessor.steps.insert(stack[0], step)
    return step


def with_goal(policy, preprocessor, postprocessor, out_dir: str | Path) -> Path:
    """Save a checkpoint whose preprocessor carries the goal set on its `lfp_goal` step, for LeRobot's record loop
    (`lerobot-record --policy.path=out_dir`): every observation without a goal of its own gets this one."""
    out = Path(out_dir)
    if out.exists():
        shutil.rmtree(out)
    policy.save_pretrained(out)
    preprocessor.save_pretrained(out)
    postprocessor.save_pretrained(out)
    return out


def save_goal_frame(goal: GoalLike, path: str | Path) -> Path:
    """Write a goal observation (state and/or images, numpy or torch) to a safetensors file."""
    from safetensors.torch import save_file

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tensors = {
        k: torch.as_tensor(np.asarray(v) if not isinstance(v, Tensor) else v).contiguous() for k, v in goal.items()
    }
    save_file(tensors, str(path))
    return path


def load_goal_frame(path: str | Path) -> dict[str, Tensor]:
    """A goal written by `save_goal_frame`."""
    from safetensors.torch import load_file

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"goal frame {str(path)!r} does not exist; write one with save_goal_frame")
    return load_file(str(path))


def goal_from_dataset(
    repo_id: str,
    root: str | Path | None = None,
    episode: int = 0,
    frame: int = -1,
    keys: list[str] | None = None,
    video_backend: str = "pyav",
) -> dict[str, Tensor]:
    """A frame of a LeRobotDataset episode as a goal (frame -1: the episode's last): its observation.state and
    cameras (`keys` to choose; e.g. only the cameras for a pixel policy). Video frames are decoded with
    `video_backend` (pyav needs no system FFmpeg libraries)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset(repo_id, root=root, video_backend=video_backend)
    episodes = dataset.meta.episodes
    if not 0 <= episode < len(episodes):
        raise ValueError(f"episode {episode} is not in {repo_id}, which has {len(episodes)} episodes")
    start, end = int(episodes["dataset_from_index"][episode]), int(episodes["dataset_to_index"][episode])
    index = (end + frame) if frame < 0 else start + frame
    if not start <= index < end:
        raise ValueError(f"frame {frame} is not in episode {episode}, which has {end - start} frames")
    item = dataset[index]
    names = keys if keys is not None else [k for k in item if k == OBS_STATE or k.startswith(f"{OBS_IMAGES}.")]
    unknown = [k for k in names if k not in item]
    if unknown:
        raise ValueError(f"{repo_id} has no {unknown}; its frames have {sorted(item)}")
    return {k: item[k] for k in names}


def main(argv: list[str] | None = None) -> Path:
    """`python -m lerobot_lfp.goals`: write a checkpoint that carries a goal, for `lerobot-record --policy.path`."""
    import argparse

    parser = argparse.ArgumentParser(
        prog="python -m lerobot_lfp.goals",
        description="Write a copy of a goal-conditioned checkpoint whose preprocessor carries a goal, so that "
        "LeRobot's record loop (lerobot-record --policy.path=OUT) drives toward it.",
    )
    parser.add_argument("--policy", required=True, help="a pretrained_model folder or a Hub id")
    parser.add_argument("--out", required=True, help="the folder to write (replaced if it exists)")
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--goal-file", help="a goal frame written by save_goal_frame (.safetensors)")
    source.add_argument("--dataset", help="a LeRobotDataset repo id whose frame is the goal")
    parser.add_argument("--root", help="the dataset's local folder")
    parser.add_argument("--episode", type=int, default=0)
    parser.add_argument("--frame", type=int, default=-1, help="the frame of the episode (-1: its last)")
    parser.add_argument("--keys", nargs="*", help="the goal's keys (default: the state and every camera)")
    args = parser.parse_args(argv)
    policy = GoalPolicy.from_pretrained(args.policy)
    if args.goal_file:
        goal = load_goal_frame(args.goal_file)
    else:
        goal = goal_from_dataset(args.dataset, root=args.root, episode=args.episode, frame=args.frame, keys=args.keys)
    keys = list(policy.expected())
    policy.set_goal({k: v for k, v in goal.items() if k in keys or args.keys})
    out = policy.save(args.out)
    print(f"wrote {out} with the goal {sorted(policy.goal_step.goal)}: lerobot-record --policy.path={out} ...")
    return out


if __name__ == "__main__":
    main()
