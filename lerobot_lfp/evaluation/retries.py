"""The paper's emergent retrying: rollouts that close the gripper more than once before they end.

An attempt is one closing of the gripper command (action[7] > 0.5) held over most of `HOLD` steps: actions
sampled from the logistic mixture flicker for single steps, which are not attempts. A rollout retried when it
made a second attempt; counted for the tasks that need a grasp, where a first attempt is visible in the command.
"""

from __future__ import annotations

import numpy as np

GRIPPER = 7
HOLD = 6  # steps (0.2 s at 30 fps) a closing or an opening must last to count
GRASP_TASKS = ("grasp_lift", "grasp_upright", "grasp_flat", "put_in_shelf", "pull_out_of_shelf", "rotate_left",
               "rotate_right")


def attempts(actions: np.ndarray, hold: int = HOLD) -> int:
    """Grasp attempts in one rollout's (T, 8) commanded actions.

    The closed command (> 0.5) is averaged over `hold`-step windows; the gripper counts as closing when that
    average passes 3/4 and as opening when it falls under 1/4, so single-step flickers neither start nor split one.
    """
    closed_cmd = (np.asarray(actions)[:, GRIPPER] > 0.5).astype(np.float64)
    if len(closed_cmd) < hold:
        return int(closed_cmd.mean() > 0.75) if len(closed_cmd) else 0
    share = np.convolve(closed_cmd, np.ones(hold) / hold, mode="valid")
    closed, count = False, 0
    for x in share:
        if not closed and x > 0.75:
            closed, count = True, count + 1
        elif closed and x < 0.25:
            closed = False
    return count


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
