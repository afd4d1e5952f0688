"""Which part of a button case's goal keeps a goal-conditioned policy from pressing: the same cases rolled out with
the goal edited (lights as at the start, buttons at rest, the light's change shrunk), with the hand's closest
horizontal approach to the cap, its lowest height there and the success.

Why: the fourteenth session's play policies press 0 of 60 button test cases while doing 83% of the other tasks;
`button_trace.py` shows where the hand goes, this shows which goal dimensions send it there (`goal_dims_probe.py`
counts only the successes, with goal parts set to the start's, on any task). Usage:

    .venv/bin/python benchmarks/button_goal_probe.py <checkpoint> --task push_red_button --cases 6 \
        [--probes "as is,lights unchanged"]
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from button_trace import button_arguments, button_rollouts, start_case  # noqa: E402

from lerobot_lfp.envs.scene import BUTTONS, STATE_INDEX  # noqa: E402
from lerobot_lfp.evaluation.runner import policy_action  # noqa: E402

BUTTON_DIMS = [STATE_INDEX[f"button_{b}"] for b in BUTTONS]
LIGHT_DIMS = [STATE_INDEX[f"light_{b}"] for b in BUTTONS]
BUTTON_AT_REST = -0.001  # a released button's joint position (its mean over play)
NEAR_CAP = 0.015  # m: the hand counts as over the cap within this horizontal distance

GoalEdit = Callable[[np.ndarray, np.ndarray], np.ndarray]  # (goal, start state) -> the goal the policy is shown


def lights_as_start(goal: np.ndarray, start: np.ndarray) -> np.ndarray:
    goal[LIGHT_DIMS] = start[LIGHT_DIMS]
    return goal


def buttons_at_rest(goal: np.ndarray, start: np.ndarray) -> np.ndarray:
    goal[BUTTON_DIMS] = BUTTON_AT_REST
    return goal


def light_change_times(factor: float) -> GoalEdit:
    def edit(goal: np.ndarray, start: np.ndarray) -> np.ndarray:
        goal[LIGHT_DIMS] = start[LIGHT_DIMS] + factor * (goal[LIGHT_DIMS] - start[LIGHT_DIMS])
        return goal
    return edit


PROBES: dict[str, GoalEdit] = {
    "as is": lambda goal, start: goal,
    "buttons at rest": buttons_at_rest,
    "lights unchanged": lights_as_start,
    "both": lambda goal, start: buttons_at_rest(lights_as_start(goal, start), start),
    "light x0.5": light_change_times(0.5),
    "light x0.25": light_change_times(0.25),
}


def main() -> None:
    ap = button_arguments(__doc__.split("\n\n")[0])
    ap.add_argument("--probes", default=",".join(PROBES), help=f"comma-separated, of {list(PROBES)}")
    args = ap.parse_args()
    names = [n.strip() for n in args.probes.split(",")]
    unknown = [n for n in names if n not in PROBES]
    if unknown:
        ap.error(f"unknown probes {unknown}; expected some of {list(PROBES)}")
    loaded, cfg, venv, env, env_pre, env_post = button_rollouts(args.checkpoint, args.task, args.split)
    print("| goal shown | pressed | closest to the cap (xy, cm), each case | lowest hand z over the cap, each case |\n"
          "|---|---|---|---|")
    for name in names:
        edit, wins, closest, lowest = PROBES[name], 0, [], []
        for seed in range(args.cases):
            obs, scene, cap = start_case(loaded, venv, env, args.task, seed)
            goal, start = obs["robot_state"]["goal_state"][0].copy(), obs["agent_pos"][0].copy()
            near, low = np.inf, np.inf
            for _ in range(cfg.episode_length):
                obs["robot_state"]["goal_state"][0] = edit(goal.copy(), start)
                action = policy_action(loaded, venv, obs, env_pre, env_post)
                obs, reward, terminated, truncated, _ = venv.step(action)
                d = float(np.linalg.norm(scene.tcp_pos[:2] - cap[:2]))
                near = min(near, d)
                if d < NEAR_CAP:
                    low = min(low, float(scene.tcp_pos[2]))
                if terminated[0] or truncated[0]:
                    wins += int(reward[0] > 0)
                    break
            closest.append(f"{100 * near:.1f}")
            lowest.append("-" if np.isinf(low) else f"{low:.3f}")
        print(f"| {name} | {wins}/{args.cases} | {' '.join(closest)} | {' '.join(lowest)} |", flush=True)


if __name__ == "__main__":
    main()
