"""observation.state's part names, and the indices of the parts a config names by prefix.

Configs refer to parts of the state by name (mpc's `proprio_names` and cost weights, the play policies'
`goal_ignore`); the names come from the dataset, or are the playground's when the state has its size.
"""

from __future__ import annotations

import torch
from lerobot.utils.constants import OBS_STATE
from torch import Tensor

from lerobot_lfp.envs.scene import STATE_NAMES


def state_names(config, dataset_meta=None) -> list[str]:
    """The names of observation.state's parts: `config.state_names` when it has them, else the dataset's, else the
    playground's when the state has its size; an error naming the sizes otherwise."""
    names = getattr(config, "state_names", None)
    if names is None and dataset_meta is not None:
        names = dataset_meta.features.get(OBS_STATE, {}).get("names")
    if names is None and config.state_dim == len(STATE_NAMES):
        names = list(STATE_NAMES)
    if names is None or len(names) != config.state_dim:
        raise ValueError(f"observation.state's parts are named by the dataset or are the playground's "
                         f"{len(STATE_NAMES)}; got names {names} for {config.state_dim} dims "
                         f"(set --policy.state_names)")
    return list(names)


# What goal_ignore=None hides (the play policies' default): the desk's lights, whose toggles dwarf the goal - state
# input (PlayRecipeConfig.goal_ignore).
DESK_GOAL_IGNORE = ("light_",)


def default_goal_ignore(config, dataset_meta=None) -> list[str]:
    """goal_ignore=None's list: the DESK_GOAL_IGNORE prefixes that name parts of observation.state (none when the
    state's parts have no names)."""
    try:
        names = state_names(config, dataset_meta)
    except ValueError:
        return []
    return [p for p in DESK_GOAL_IGNORE if any(n.startswith(p) for n in names)]


def state_name_index(names: list[str], prefixes: list[str], field: str) -> Tensor:
    """The indices of the parts whose names start with one of `prefixes` (config field `field`); every prefix must
    match a part."""
    unknown = [p for p in prefixes if not any(n.startswith(p) for n in names)]
    if unknown:
        raise ValueError(f"{field} {unknown} match none of observation.state's names {names}")
    return torch.tensor([i for i, n in enumerate(names) if any(n.startswith(p) for p in prefixes)], dtype=torch.long)
