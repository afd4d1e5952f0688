"""The paper's emergent retrying: rollouts that close the gripper more than once before they end.

An attempt is one closing of the gripper command (action[7] crossing 0.5 upwards). A rollout retried when it made
a second attempt; counted for the tasks that need a grasp, where a first attempt is visible in the command.
"""

from __future__ import annotations

import numpy as np

GRIPPER = 7
GRASP_TASKS = ("grasp_lift", "grasp_upright", "grasp_flat", "put_in_shelf", "pull_out_of_shelf", "rotate_left",
               "rotate_right")


def attempts(actions: np.ndarray) -> int:
    """Grasp attempts in one rollout's (T, 8) commanded actions."""
    closed = np.asarray(actions)[:, GRIPPER] > 0.5
    return int(closed[0]) + int(np.count_nonzero(closed[1:] & ~closed[:-1]))


def retry_summary(rollouts: list[tuple[str, np.ndarray, bool]]) -> dict:
    """Over (task, actions, success) of grasping tasks: how often a rollout retried, and how often that paid off."""
    grasping = [(a, ok) for task, a, ok in rollouts if task in GRASP_TASKS]
    retried = [ok for a, ok in grasping if attempts(a) >= 2]
    successes = [a for a, ok in grasping if ok]
    return {
        "grasp_rollouts": len(grasping),
        "retried": len(retried),
        "retry_rate": len(retried) / len(grasping) if grasping else None,
        "success_after_retry": sum(retried) / len(retried) if retried else None,
        "successes_needing_retry": (sum(attempts(a) >= 2 for a in successes) / len(successes)) if successes else None,
    }
