"""Pre/post-processing shared by the lerobot_lfp policies, with LeRobot's standard step names.

The custom steps: `lfp_stack_goal` turns the playground's goal (which reaches the pipeline as
`observation.robot_state["goal_state"]` and `observation.images.goal_<camera>`, the only forms that survive
LeRobot 0.4.4's `preprocess_observation`) into a second frame stacked onto `observation.state` and each
camera. Stacking onto existing keys means the normalizer treats the goal exactly like the current state,
and survives LeRobot replacing the normalizer's features when fine-tuning. `lfp_continuous_quaternions`
(`continuous_quaternions=True`) signs each quaternion of a window's or a stacked goal's later frames like its first.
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

from lerobot_lfp.policies.common.configuration_lfp import LfpConfig
from lerobot_lfp.policies.common.state_names import state_names

ROBOT_STATE = f"{OBS_STR}.robot_state"
EE_POSE = f"{OBS_STR}.ee_pose"  # the raw end-effector pose, for relative actions (see action_codec)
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
@ProcessorStepRegistry.register(name="lfp_continuous_quaternions")
class ContinuousQuaternionsStep(ObservationProcessorStep):
    """Sign each quaternion of `observation.state`'s frames 1.. (a window, or the goal stacked onto the current
    state) so that it lies on the same side as the frame before: q and -q are one rotation.

    The playground signs the block's quaternion with w >= 0, so a block turned past a half turn about the vertical
    swaps the sign of the whole quaternion: a quarter turn to the right then reads, in goal - state, like a
    three-quarter turn to the left. Signed along the window, goal - state is the short way round; the first frame
    (the trained step, and the current state at run time) keeps the dataset's sign, so the normalizer's statistics
    still fit it. `quaternions`: the (w, x, y, z) indices of each quaternion in the state.
    """

    quaternions: list[list[int]]

    def __post_init__(self) -> None:
        for q in self.quaternions:
            if len(q) != 4 or len(set(q)) != 4:
                raise ValueError(f"each quaternion is 4 distinct state indices (w, x, y, z); got {q}")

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

    def get_config(self) -> dict[str, Any]:
        return {"quaternions": self.quaternions}

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return features


def state_quaternions(config) -> list[list[int]]:
    """The (w, x, y, z) indices of each quaternion in observation.state: parts named `<p>qw, <p>qx, <p>qy, <p>qz`
    (the playground's hand and block); none when the state's parts have no names (not the playground's state), as
    `goal_ignore`'s default does."""
    try:
        names = state_names(config)
    except ValueError:
        return []
    index = {n: i for i, n in enumerate(names)}
    return [[index[n], *(index[n[:-1] + c] for c in "xyz")] for n in names
            if n.endswith("qw") and all(n[:-1] + c in index for c in "xyz")]


def make_lfp_pre_post_processors(
    config: LfpConfig, dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
    raw_ee_pose: bool | None = None,
) -> PrePostProcessors:
    """Rename -> batch -> stack goal [-> raw ee pose] [-> continuous quaternions] -> device -> normalize;
    unnormalize -> cpu.

    LeRobot's step names; the raw ee pose step when `raw_ee_pose` (default: for `action_space="relative"`), the
    quaternions' step when the config has `continuous_quaternions` set.
    """
    if raw_ee_pose is None:
        raw_ee_pose = config.action_space == "relative"
    features = {**config.input_features, **config.output_features}
    pre = [
        RenameObservationsProcessorStep(rename_map={}),
        AddBatchDimensionProcessorStep(),
        StackGoalProcessorStep(),
        *([RawEndEffectorPoseStep()] if raw_ee_pose else []),
        *([ContinuousQuaternionsStep(state_quaternions(config))] if getattr(config, "continuous_quaternions", False)
          else []),
        DeviceProcessorStep(device=config.device),
        NormalizerProcessorStep(features=features, norm_map=config.normalization_mapping, stats=dataset_stats,
                                device=config.device),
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
