"""The seam between lerobot_lfp and the two LeRobots it runs on: 0.4.4 (Python 3.11) and 0.6.x (Python >= 3.12).

A name whose home differs between the two versions is looked up here, once, and the rest of the package imports it
from this module. The 0.6 port is not finished: what is here so far is what the package's own modules needed to
import and run their first tests under 0.6.1. Imports stay lazy (inside functions): LeRobot is heavy to import.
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
