"""observation.state's part names, and the indices of the parts a config names by prefix.

Configs refer to parts of the state by name (mpc's `proprio_names` and cost weights, the play policies'
`goal_ignore`); the names come from the dataset, or are the playground's when the state has its size.
"""

from __future__ import annotations

import torch
from lerobot.utils.constants import OBS_STATE
from torch import Tensor

from lerobot_lfp.envs.scene import STATE_NAMES

# Each quaternion's rotation features (`rotation_features`): the first two columns of its rotation matrix.
ROTATION_WIDTH = 6


def dataset_state_dim(config) -> int:
    """observation.state's size in the dataset (a policy with rotation features sees more: `config.state_dim`)."""
    return config.input_features[OBS_STATE].shape[0]


def state_names(config, dataset_meta=None) -> list[str]:
    """The names of observation.state's parts: `config.state_names` when it has them, else the dataset's, else the
    playground's when the state has its size; an error naming the sizes otherwise."""
    names = getattr(config, "state_names", None)
    dim = dataset_state_dim(config)
    if names is None and dataset_meta is not None:
        names = dataset_meta.features.get(OBS_STATE, {}).get("names")
    if names is None and dim == len(STATE_NAMES):
        names = list(STATE_NAMES)
    if names is None or len(names) != dim:
        raise ValueError(f"observation.state's parts are named by the dataset or are the playground's "
                         f"{len(STATE_NAMES)}; got names {names} for {dim} dims "
                         f"(set --policy.state_names)")
    return list(names)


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


def rotation_quaternions(config) -> list[list[int]]:
    """The quaternions `rotation_features` turns into rotation features: none when off, else `state_quaternions`,
    and an error naming the state when it has none."""
    mode = getattr(config, "rotation_features", "none")
    if mode == "none":
        return []
    quaternions = state_quaternions(config)
    if not quaternions:
        raise ValueError(f"rotation_features={mode!r} needs quaternions among {OBS_STATE}'s parts, named <p>qw, "
                         f"<p>qx, <p>qy, <p>qz (the playground's {len(STATE_NAMES)}-part state has them); found none "
                         f"in its {dataset_state_dim(config)}-part state")
    return quaternions


def rotation_feature_names(config) -> list[str]:
    """The names of the parts `rotation_features` appends to observation.state: `<p>rot0..5` for each quaternion
    `<p>qw..qz` (so a `goal_ignore` prefix that hides a hand or a block hides its rotation too); none when off."""
    quaternions = rotation_quaternions(config)
    if not quaternions:
        return []
    names = state_names(config)
    return [f"{names[q[0]][:-2]}rot{k}" for q in quaternions for k in range(ROTATION_WIDTH)]


def policy_state_names(config, dataset_meta=None) -> list[str]:
    """The names of the state the policy network sees: the dataset's parts, then any rotation features; for a pixel
    policy (`config.uses_vision`), the proprioceptive ones among them, then `<camera>_emb<i>` per embedding entry."""
    names = state_names(config, dataset_meta) + rotation_feature_names(config)
    if not getattr(config, "uses_vision", False):
        return names
    proprio = [names[i] for i in proprio_state_index(names, config.proprio_prefixes).tolist()]
    return proprio + [f"{camera.rsplit('.', 1)[-1]}_emb{i}" for camera in config.vision_cameras
                      for i in range(config.vision_embedding_dim)]


def pixel_proprio_index(config, dataset_meta=None) -> Tensor:
    """For a pixel policy: the indices, in observation.state with its rotation features, of the proprioception."""
    names = state_names(config, dataset_meta) + rotation_feature_names(config)
    return proprio_state_index(names, config.proprio_prefixes)


# What goal_ignore=None hides (the play policies' default): the desk's lights, whose toggles dwarf the goal - state
# input (PlayRecipeConfig.goal_ignore).
DESK_GOAL_IGNORE = ("light_",)
LIGHT_PREFIXES = ("light_",)  # the desk's lights (`goal_lights`)


def default_goal_ignore(config, dataset_meta=None) -> list[str]:
    """goal_ignore=None's list: the DESK_GOAL_IGNORE prefixes that name parts of observation.state (none when the
    state's parts have no names), less the lights where `goal_lights` shows them; none for a pixel policy, whose
    state has no lights to hide (they are in its goal images)."""
    if getattr(config, "uses_vision", False):
        return []
    try:
        names = state_names(config, dataset_meta)
    except ValueError:
        return []
    shown = LIGHT_PREFIXES if getattr(config, "goal_lights", "default") != "default" else ()
    return [p for p in DESK_GOAL_IGNORE if p not in shown and any(n.startswith(p) for n in names)]


def state_name_index(names: list[str], prefixes: list[str], field: str) -> Tensor:
    """The indices of the parts whose names start with one of `prefixes` (config field `field`); every prefix must
    match a part."""
    unknown = [p for p in prefixes if not any(n.startswith(p) for n in names)]
    if unknown:
        raise ValueError(f"{field} {unknown} match none of observation.state's names {names}")
    return torch.tensor([i for i, n in enumerate(names) if any(n.startswith(p) for p in prefixes)], dtype=torch.long)


# The proprioceptive parts of the playground's state (what a robot reads from itself: hand pose, gripper width, joint
# positions) and its object parts (what only a simulator knows). A pixel policy reads the first and never the second.
PROPRIO_PREFIXES = ("ee_", "gripper", "joint")
OBJECT_PREFIXES = ("block_", "door", "drawer", "button_", "light_")


def proprio_state_index(names: list[str], prefixes: tuple[str, ...] | list[str] = PROPRIO_PREFIXES) -> Tensor:
    """Indices of the parts of observation.state named by `prefixes` (the proprioception); an error naming the
    state's parts when none match, and when a matched part is one of the desk's objects (OBJECT_PREFIXES)."""
    index = [i for i, n in enumerate(names) if any(n.startswith(p) for p in prefixes)]
    if not index:
        raise ValueError(f"no part of observation.state {names} starts with the proprioception prefixes "
                         f"{list(prefixes)} (set --policy.proprio_prefixes)")
    objects = [names[i] for i in index if names[i].startswith(OBJECT_PREFIXES)]
    if objects:
        raise ValueError(f"a pixel policy reads proprioception only, but proprio_prefixes {list(prefixes)} select "
                         f"object state {objects}: the scene reaches a pixel policy through its cameras")
    return torch.tensor(index, dtype=torch.long)
