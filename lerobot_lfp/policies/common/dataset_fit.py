"""Fit the play recipe's playground-only settings to the dataset a policy is built for.

The defaults of lmp and gcbc (`PlayRecipeConfig`) are the playground's recipe: relative end-effector actions
(which need the action to be the playground's 8-D pose command and observation.state to start with the hand's
pose), a binary gripper head at action dim 7, and scene-change windows (which read the desk's object coordinates
from observation.state). On any other dataset each such setting that cannot apply is switched to one that holds
for every dataset, and one warning line says which, why, and what was used instead; the policy's config.json then
records the settings it was trained with, so a checkpoint loads the same way everywhere.

The names come from the dataset's features (`meta/info.json`), so the choice is made when the policy is built
with the dataset's metadata (lerobot-train, lerobot-record); a policy built from a checkpoint alone keeps its
saved settings.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

from lerobot.configs.types import NormalizationMode
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_lfp.data.scene_changes import object_thresholds
from lerobot_lfp.envs.controller import ACTION_NAMES
from lerobot_lfp.envs.scene import STATE_NAMES
from lerobot_lfp.policies.common.action_codec import GRIPPER

logger = logging.getLogger(__name__)

EE_POSE_NAMES = STATE_NAMES[:7]  # what relative actions are offsets from: observation.state[:7]


def feature_names(dataset_meta, key: str, dim: int, playground: tuple[str, ...]) -> list[str]:
    """A feature's part names from the dataset; the playground's when the dataset names none and has its size;
    else [] (unnamed parts, which no playground-only setting may assume)."""
    names = (dataset_meta.features.get(key) or {}).get("names")
    if isinstance(names, dict):  # LeRobot's older {"motors": [...]} form
        names = next(iter(names.values()), None)
    if names is None and dim == len(playground):
        return list(playground)
    return [str(n) for n in names] if names and len(names) == dim else []


def relative_actions_apply(action_names: list[str], state_names: list[str]) -> str | None:
    """None when relative actions fit the data; else why not."""
    if tuple(action_names[: len(ACTION_NAMES)]) != ACTION_NAMES or len(action_names) != len(ACTION_NAMES):
        return (
            f"relative actions need the action {list(ACTION_NAMES)}, and the dataset's is {action_names or 'unnamed'}"
        )
    if tuple(state_names[:7]) != EE_POSE_NAMES:
        return (
            f"relative actions are offsets from the hand's pose, {list(EE_POSE_NAMES)} as the first parts of "
            f"{OBS_STATE}, "
            f"and the dataset's state starts {state_names[:7] or 'unnamed'}"
        )
    return None


def gripper_head_applies(action_names: list[str]) -> str | None:
    """None when a binary gripper head fits: the action's dim 7 is named a gripper; else why not."""
    if len(action_names) > GRIPPER and "gripper" in action_names[GRIPPER].lower():
        return None
    named = [n for n in action_names if "gripper" in n.lower()]
    where = f"the dataset's names it at dim {action_names.index(named[0])}" if named else "the dataset names none"
    return f"it predicts a gripper named at action dim {GRIPPER}; {where} (action: {action_names or 'unnamed'})"


def check_dataset_features(config, features: Mapping[str, Mapping[str, Any]]) -> None:
    """One line when a checkpoint's features are not a dataset's (`meta.features`): the state, the action and each
    camera, by shape."""

    def shape(key: str) -> tuple[int, ...] | None:
        ft = features.get(key)
        if ft is None:
            return None
        s = tuple(ft["shape"])
        return (s[2], s[0], s[1]) if ft.get("dtype") in ("image", "video") and len(s) == 3 and s[-1] == 3 else s

    trained = {
        OBS_STATE: tuple(config.input_features[OBS_STATE].shape),
        ACTION: tuple(config.output_features[ACTION].shape),
        **{k: tuple(config.input_features[k].shape) for k in config.camera_keys},
    }
    given = {k: shape(k) for k in trained}
    if given != trained:
        raise ValueError(
            f"this checkpoint was trained on features {trained}; the dataset gives {given} "
            "(None: missing): train a policy on this dataset"
        )


def fit_to_dataset(config, dataset_meta) -> list[str]:
    """Switch the settings of `config` that cannot apply to `dataset_meta`'s features, warn one line for each, and
    return those lines. No dataset metadata: nothing is changed (a checkpoint keeps what it was trained with)."""
    if dataset_meta is None or ACTION not in config.output_features or OBS_STATE not in config.input_features:
        return []
    check_dataset_features(config, dataset_meta.features)  # a checkpoint built for another dataset (lerobot-record)
    action_names = feature_names(dataset_meta, ACTION, config.action_dim, ACTION_NAMES)
    state_names = feature_names(dataset_meta, OBS_STATE, config.input_features[OBS_STATE].shape[0], STATE_NAMES)
    lines = []
    if config.action_space == "relative":
        why = relative_actions_apply(action_names, state_names)
        if why:
            config.action_space = "absolute"
            # relative_targets="standard" scales relative offsets; absolute actions are min-max normalised
            config.relative_targets = "reach"
            config.normalization_mapping = {**config.normalization_mapping, "ACTION": NormalizationMode.MIN_MAX}
            lines.append(f"action_space='relative' cannot apply: {why}; using 'absolute' (min-max normalised)")
    if config.gripper_head == "binary":
        why = gripper_head_applies(action_names)
        if why:
            config.gripper_head = "continuous"
            lines.append(
                f"gripper_head='binary' cannot apply: {why}; using 'continuous' (every action dim "
                "one output of the head)"
            )
    if config.window_sampling == "scene_change":
        try:
            object_thresholds(state_names)
        except ValueError as err:
            config.window_sampling, config.short_window_share = "uniform", 0.0
            lines.append(
                f"window_sampling='scene_change' cannot apply: {err}; using 'uniform' windows of "
                f"{config.kappa_low}-{config.kappa_high} frames (short_window_share=0)"
            )
    for line in lines:
        logger.warning(line)
    return lines


def fit_config_to_dataset(config, dataset_meta) -> list[str]:
    """`fit_to_dataset` before the policy exists (`lerobot-lfp train` cuts its windows first): the config gets the
    dataset's features as LeRobot's `make_policy` gives them, then its settings are fitted; the policy built later
    finds nothing more to change."""
    from lerobot_lfp.lerobot_compat import dataset_to_policy_features
    from lerobot_lfp.policies.common.configuration_lfp import LfpConfig

    if not isinstance(config, LfpConfig):  # mpc: its own model of the desk, none of these settings
        return []
    features = dataset_to_policy_features(dataset_meta.features)
    if not config.output_features:
        config.output_features = {k: f for k, f in features.items() if k == ACTION}
    if not config.input_features:
        config.input_features = {k: f for k, f in features.items() if k != ACTION}
    return fit_to_dataset(config, dataset_meta)
