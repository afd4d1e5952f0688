"""Pre/post-processing shared by the lerobot_lfp policies, with LeRobot's standard step names.

The custom steps: `lfp_goal` holds a goal set once per episode (`lerobot_lfp.goals`: from a saved goal frame or a
dataset frame) and gives it to every observation that arrives without one, in the form `lfp_stack_goal` reads, so
LeRobot's own `predict_action` and record loop, which send only the dataset's features, drive the policy toward it.
`lfp_stack_goal` turns the playground's goal (which reaches the pipeline as
`observation.robot_state["goal_state"]` and `observation.images.goal_<camera>`, the only forms that survive
LeRobot 0.4.4's `preprocess_observation`) into a second frame stacked onto `observation.state` and each
camera. Stacking onto existing keys means the normalizer treats the goal exactly like the current state,
and survives LeRobot replacing the normalizer's features when fine-tuning. `lfp_continuous_quaternions`
(`continuous_quaternions=True`) signs each quaternion of a window's or a stacked goal's later frames like its first.
`lfp_rotation_features` and `lfp_append_rotation` (`rotation_features`) give the network each quaternion's
rotation matrix columns, which have no sign to flip, computed from the raw state and appended after the normalizer
(whose statistics stay the dataset's).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
from lerobot.configs.types import PipelineFeatureType, PolicyFeature
from lerobot.processor import (
    AddBatchDimensionProcessorStep,
    DeviceProcessorStep,
    NormalizerProcessorStep,
    ObservationProcessorStep,
    PolicyAction,
    PolicyProcessorPipeline,
    ProcessorStepRegistry,
    RenameObservationsProcessorStep,
    UnnormalizerProcessorStep,
)
from lerobot.processor.converters import policy_action_to_transition, transition_to_policy_action
from lerobot.utils.constants import (
    OBS_IMAGES,
    OBS_STATE,
    OBS_STR,
    POLICY_POSTPROCESSOR_DEFAULT_NAME,
    POLICY_PREPROCESSOR_DEFAULT_NAME,
)
from torch import Tensor

from lerobot_lfp.policies.common.configuration_lfp import LfpConfig
from lerobot_lfp.policies.common.state_names import ROTATION_WIDTH, rotation_quaternions, state_quaternions

ROBOT_STATE = f"{OBS_STR}.robot_state"
EE_POSE = f"{OBS_STR}.ee_pose"  # the raw end-effector pose, for relative actions (see action_codec)
ROTATION = f"{OBS_STR}.rotation"  # the state's rotation features, from the raw quaternions (rotation_features)
GOAL_STATE = "goal_state"
GOAL_IMAGE_PREFIX = f"{OBS_IMAGES}.goal_"
PrePostProcessors = tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]], PolicyProcessorPipeline[PolicyAction, PolicyAction]
]


@dataclass
@ProcessorStepRegistry.register(name="lfp_stack_goal")
class StackGoalProcessorStep(ObservationProcessorStep):
    """(B, D) state + goal (B, D) -> (B, 2, D); likewise each camera and its `goal_` image."""

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        robot_state = observation.pop(ROBOT_STATE, None)
        if isinstance(robot_state, dict) and GOAL_STATE in robot_state and OBS_STATE in observation:
            state = observation[OBS_STATE]
            goal = torch.as_tensor(robot_state[GOAL_STATE], dtype=state.dtype, device=state.device)
            observation[OBS_STATE] = torch.stack([state, goal.reshape(state.shape)], dim=-2)
        for key in [k for k in observation if k.startswith(GOAL_IMAGE_PREFIX)]:
            goal_image = observation.pop(key)
            camera = f"{OBS_IMAGES}.{key[len(GOAL_IMAGE_PREFIX):]}"
            if camera in observation:
                observation[camera] = torch.stack([observation[camera], goal_image], dim=-4)
        return observation

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return features


def _batched_like(goal: Tensor, current: Tensor) -> Tensor:
    """A goal without its batch dim (D,) or (3, H, W), or with one, on the current observation's (B, ...) device,
    dtype and batch."""
    goal = goal.to(device=current.device, dtype=current.dtype)
    if goal.dim() == current.dim() - 1:
        goal = goal.unsqueeze(0)
    return goal.expand_as(current)


@dataclass
@ProcessorStepRegistry.register(name="lfp_goal")
class GoalObservationStep(ObservationProcessorStep):
    """Give each observation that has no goal of its own the goal set with `set_goal` (kept across `reset()`, which
    LeRobot's record loop calls at every episode; saved with the pipeline, so a checkpoint can carry one).

    The goal: `observation.state` (D,) and/or `observation.images.<camera>` (3, H, W) in [0, 1], as a dataset frame
    holds them. Without a goal state the current state stands in for it (a pixel policy then reads the goal's scene
    from its images, and the hand's goal is where the hand is). An observation that already carries a goal (the
    playground env's `observation.robot_state["goal_state"]`, `observation.images.goal_<camera>`) keeps it.
    """

    def __post_init__(self) -> None:
        self.goal: dict[str, Tensor] = {}

    def set_goal(self, goal: dict[str, Tensor] | None) -> None:
        self.goal = {k: torch.as_tensor(v).detach().clone() for k, v in (goal or {}).items()}

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        if not self.goal or OBS_STATE not in observation:
            return observation
        robot_state = observation.get(ROBOT_STATE)
        if isinstance(robot_state, dict) and GOAL_STATE in robot_state:
            return observation
        if any(k.startswith(GOAL_IMAGE_PREFIX) for k in observation):
            return observation
        state = observation[OBS_STATE]
        goal_state = self.goal.get(OBS_STATE)
        observation[ROBOT_STATE] = {**(robot_state if isinstance(robot_state, dict) else {}),
                                    GOAL_STATE: state if goal_state is None else _batched_like(goal_state, state)}
        for key, image in self.goal.items():
            if key.startswith(f"{OBS_IMAGES}.") and key in observation:
                camera = key[len(OBS_IMAGES) + 1:]
                observation[f"{GOAL_IMAGE_PREFIX}{camera}"] = _batched_like(image, observation[key])
        return observation

    def state_dict(self) -> dict[str, Tensor]:
        return {k: v.contiguous() for k, v in self.goal.items()}

    def load_state_dict(self, state: dict[str, Tensor]) -> None:
        self.set_goal(dict(state))

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return features


@dataclass
@ProcessorStepRegistry.register(name="lfp_raw_ee_pose")
class RawEndEffectorPoseStep(ObservationProcessorStep):
    """Copy the unnormalised end-effector pose, `observation.state[..., :7]`, to `observation.ee_pose`.

    Relative actions are offsets from this pose (metres and radians), so the policy needs it before the
    normalizer rescales the state; the normalizer has no stats for the new key and passes it through.
    """

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        state = observation.get(OBS_STATE)
        if state is not None:
            if state.shape[-1] < 7:
                raise ValueError(f"{OBS_STATE} has {state.shape[-1]} dims; relative actions need the end-effector "
                                 "pose (x, y, z, qw, qx, qy, qz) as its first 7")
            observation[EE_POSE] = state[..., :7].clone()
        return observation

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return features


@dataclass
class QuaternionStep(ObservationProcessorStep):
    """A step over the state's quaternions: `quaternions` holds the (w, x, y, z) indices of each."""

    quaternions: list[list[int]]

    def __post_init__(self) -> None:
        for q in self.quaternions:
            if len(q) != 4 or len(set(q)) != 4:
                raise ValueError(f"each quaternion is 4 distinct state indices (w, x, y, z); got {q}")

    def get_config(self) -> dict[str, Any]:
        return {"quaternions": self.quaternions}

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return features


@dataclass
@ProcessorStepRegistry.register(name="lfp_continuous_quaternions")
class ContinuousQuaternionsStep(QuaternionStep):
    """Sign each quaternion of `observation.state`'s frames 1.. (a window, or the goal stacked onto the current
    state) so that it lies on the same side as the frame before: q and -q are one rotation.

    The playground signs the block's quaternion with w >= 0, so a block turned past a half turn about the vertical
    swaps the sign of the whole quaternion: a quarter turn to the right then reads, in goal - state, like a
    three-quarter turn to the left. Signed along the window, goal - state is the short way round; the first frame
    (the trained step, and the current state at run time) keeps the dataset's sign, so the normalizer's statistics
    still fit it.
    """

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        state = observation.get(OBS_STATE)
        if state is None or state.dim() < 3 or not self.quaternions:  # one frame: nothing to sign against
            return observation
        state = state.clone()
        for idx in self.quaternions:
            q = state[..., idx]  # (..., T, 4)
            agree = (q[..., 1:, :] * q[..., :-1, :]).sum(-1) >= 0  # each frame against the one before
            sign = torch.cumprod(torch.where(agree, 1.0, -1.0).to(q.dtype), dim=-1)
            q[..., 1:, :] = q[..., 1:, :] * sign[..., None]
            state[..., idx] = q
        observation[OBS_STATE] = state
        return observation


def rotation_matrix_columns(q: Tensor) -> Tensor:
    """(..., 4) quaternions (w, x, y, z), any norm -> (..., 6): their rotation matrices' first two columns, the same
    for q and -q (Zhou et al. 2019's continuous 6-D representation)."""
    w, x, y, z = (q / q.norm(dim=-1, keepdim=True).clamp(min=1e-8)).unbind(-1)
    return torch.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y),
                        2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)], dim=-1)


@dataclass
@ProcessorStepRegistry.register(name="lfp_rotation_features")
class RotationFeaturesStep(QuaternionStep):
    """Before the normalizer: each quaternion's rotation features (`rotation_matrix_columns`), from the raw state,
    to `observation.rotation` (the normalizer has no stats for it and passes it through)."""

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        state = observation.get(OBS_STATE)
        if state is not None:
            observation[ROTATION] = torch.cat([rotation_matrix_columns(state[..., idx]) for idx in self.quaternions],
                                              dim=-1)
        return observation


@dataclass
@ProcessorStepRegistry.register(name="lfp_append_rotation")
class AppendRotationStep(QuaternionStep):
    """After the normalizer: `observation.rotation` appended to observation.state, so the network's state is the
    dataset's parts then the rotation features; `replace` also zeroes the normalised quaternions (their sign flips
    would still jump)."""

    replace: bool = True

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        state, rotation = observation.get(OBS_STATE), observation.pop(ROTATION, None)
        if state is None:
            return observation
        if rotation is None:
            raise ValueError(f"{OBS_STATE} reached the lfp_append_rotation step without {ROTATION}: the "
                             "lfp_rotation_features step must come before the normalizer")
        if self.replace:
            state = state.clone()
            state[..., [i for q in self.quaternions for i in q]] = 0.0
        observation[OBS_STATE] = torch.cat([state, rotation.to(state.dtype)], dim=-1)
        return observation

    def get_config(self) -> dict[str, Any]:
        return {**super().get_config(), "replace": self.replace}

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        state = features.get(PipelineFeatureType.OBSERVATION, {}).get(OBS_STATE)
        if state is not None:
            wider = (state.shape[0] + ROTATION_WIDTH * len(self.quaternions),)
            features[PipelineFeatureType.OBSERVATION][OBS_STATE] = PolicyFeature(type=state.type, shape=wider)
        return features


def make_lfp_pre_post_processors(
    config: LfpConfig, dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
    raw_ee_pose: bool | None = None,
) -> PrePostProcessors:
    """Rename -> batch -> goal -> stack goal [-> raw ee pose] [-> continuous quaternions] [-> rotation features]
    -> device -> normalize [-> append rotation]; unnormalize -> cpu.

    LeRobot's step names; the raw ee pose step when `raw_ee_pose` (default: for `action_space="relative"`), the
    quaternions' step when the config has `continuous_quaternions` set, the rotation's two when it has
    `rotation_features`.
    """
    if raw_ee_pose is None:
        raw_ee_pose = config.action_space == "relative"
    features = {**config.input_features, **config.output_features}
    rotation = rotation_quaternions(config)
    pre = [
        RenameObservationsProcessorStep(rename_map={}),
        AddBatchDimensionProcessorStep(),
        GoalObservationStep(),
        StackGoalProcessorStep(),
        *([RawEndEffectorPoseStep()] if raw_ee_pose else []),
        *([ContinuousQuaternionsStep(state_quaternions(config))] if getattr(config, "continuous_quaternions", False)
          else []),
        *([RotationFeaturesStep(rotation)] if rotation else []),
        DeviceProcessorStep(device=config.device),
        NormalizerProcessorStep(features=features, norm_map=config.normalization_mapping, stats=dataset_stats,
                                device=config.device),
        *([AppendRotationStep(rotation, replace=config.rotation_features == "replace")] if rotation else []),
    ]
    post = [
        UnnormalizerProcessorStep(features=config.output_features, norm_map=config.normalization_mapping,
                                  stats=dataset_stats),
        DeviceProcessorStep(device="cpu"),
    ]
    return (
        PolicyProcessorPipeline[dict[str, Any], dict[str, Any]](steps=pre, name=POLICY_PREPROCESSOR_DEFAULT_NAME),
        PolicyProcessorPipeline[PolicyAction, PolicyAction](
            steps=post, name=POLICY_POSTPROCESSOR_DEFAULT_NAME, to_transition=policy_action_to_transition,
            to_output=transition_to_policy_action),
    )
