"""A scripted operator at play: keeps choosing something to do on the desk and doing it, never resetting.

It picks among the behaviours the scene affords right now (the 18 tasks plus pressing several
buttons in a row, moving the block around, wandering and pausing), draws a style for each (speed,
approach height and via-point, pauses, grasp accuracy: a sloppy grasp is a fumble), checks the
result with the task oracles and sometimes retries what failed, as a person would.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator

import numpy as np

from lerobot_lfp.envs.controller import EndEffectorController
from lerobot_lfp.envs.expert import (
    DESK_DROP_REGION,
    SAFE_Z,
    Style,
    Waypoint,
    WaypointFollower,
    block_axes,
    expert_plan,
    grasp_yaw,
    set_down_waypoints,
    skill_button,
    skill_move_to,
    skill_place,
)
from lerobot_lfp.envs.scene import Scene
from lerobot_lfp.envs.tasks import TASK_SPECS, achieved, achieved_tasks, snapshot
from lerobot_lfp.envs.test_cases import current_yaw

FUMBLE_PROBABILITY = 0.08
RETRY_PROBABILITY = 0.7
MAX_BEHAVIOUR_STEPS = 450


def draw_style(rng: np.random.Generator) -> Style:
    fumble = rng.random() < FUMBLE_PROBABILITY
    angle = rng.uniform(0, 2 * np.pi)
    radius = rng.uniform(0.02, 0.035) if fumble else abs(rng.normal(0, 0.003))
    offset = radius * np.array([np.cos(angle), np.sin(angle)])
    return Style(
        speed=float(rng.uniform(0.18, 0.40)),
        approach_height=float(rng.uniform(0.07, 0.14)),
        grasp_offset=offset,
        pause=int(rng.integers(3, 15)) if rng.random() < 0.25 else 0,
        lift=float(rng.uniform(0.11, 0.20)),
    )


PALM_HALF = np.array([0.025, 0.062])  # the palm's half extent along the hand's x and y (finger) axes, m
OPEN_FINGERS_HALF = np.array([0.009, 0.056])  # the open fingers' half extent along the same axes, m


def drawer_drop_region(scene: Scene) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Where the held block can be set into the open drawer without the palm hitting the desk's edge.

    None when the drawer is not open far enough for this block in its current orientation.
    """
    lo, hi, floor = scene.drawer_opening_region(margin=0.0)
    rot, _ = block_axes(scene)
    block_x = float(np.abs(rot[0]) @ scene.block_half)  # half extent of the block along world x
    yaw = grasp_yaw(scene)
    finger = np.array([np.sin(yaw), -np.cos(yaw)])
    palm_x = PALM_HALF[1] * abs(finger[0]) + PALM_HALF[0] * abs(finger[1])
    fingers_x = OPEN_FINGERS_HALF[1] * abs(finger[0]) + OPEN_FINGERS_HALF[0] * abs(finger[1])
    lo = lo + [max(block_x, fingers_x) + 0.01, 0.06]  # clear of the drawer's front panel
    hi = hi - [max(block_x, palm_x, fingers_x) + 0.01, 0.06]  # clear of the desk top's edge
    return (lo, hi, floor) if np.all(lo <= hi) else None


def affordances(scene: Scene) -> dict[str, float]:
    """Behaviours possible in the current scene, with how likely the operator is to pick each."""
    s = snapshot(scene)
    b = s.block
    out: dict[str, float] = {"push_red_button": 1.0, "push_green_button": 1.0, "push_blue_button": 1.0,
                             "button_sequence": 0.6, "wander": 0.5}
    if scene.door < 0.08:
        out["open_sliding"] = 2.0
    if scene.door > 0.11:
        out["close_sliding"] = 2.0
    if scene.drawer < 0.04:
        out["open_drawer"] = 2.0
    if scene.drawer > 0.09:
        out["close_drawer"] = 2.0
    lo, hi = DESK_DROP_REGION
    x, y = b.pos[0], b.pos[1]
    reachable_on_desk = b.on_desk and lo[0] - 0.04 <= x <= hi[0] + 0.05 and lo[1] - 0.06 <= y <= hi[1] + 0.04
    if reachable_on_desk:
        upright = b.tilt < 20
        out["grasp_lift"] = 2.0
        out["rotate_left"] = 1.2
        out["rotate_right"] = 1.2
        out["put_in_shelf"] = 1.5
        out["move_block"] = 1.0
        if upright:
            out["knock_object"] = 1.0
        if not upright and b.tilt > 70:
            if b.pos[1] <= 0.17:
                out["sweep_left"] = 1.2
            if b.pos[1] >= 0.0:
                out["sweep_right"] = 1.2
            if b.pos[0] >= 0.37:
                out["sweep_object"] = 2.5
    if b.in_shelf and not b.touched_by_gripper:
        out["pull_out_of_shelf"] = 3.0
    if reachable_on_desk and b.tilt > 70 and drawer_drop_region(scene) is not None:
        out["put_in_drawer"] = 6.0  # flat only: an upright block would jam the drawer against the desk top
    in_drawer = scene.block_in_drawer()
    region = drawer_drop_region(scene) if in_drawer else None
    if region is not None and np.all(b.pos[:2] >= region[0] - 0.01) and np.all(b.pos[:2] <= region[1] + 0.01):
        out["take_out_of_drawer"] = 4.0
    if not reachable_on_desk and not b.in_shelf and not in_drawer:
        out.pop("wander")  # block somewhere odd: keep playing with the rest of the desk
    return out


def behaviour_plan(name: str, scene: Scene, rng: np.random.Generator, style: Style) -> list[Waypoint]:
    """Waypoints for one behaviour; grasps end by putting the block back down (no resets in play)."""
    if name == "button_sequence":
        order = rng.permutation(3)[: int(rng.integers(2, 4))]
        return [w for i in order for w in skill_button(scene, style, int(i))]
    if name == "wander":
        pos = rng.uniform([0.25, -0.3, 0.12], [0.55, 0.35, 0.4])
        return skill_move_to(scene, style, pos, float(rng.uniform(-0.6, 0.6)), float(rng.random() < 0.5))
    if name in ("move_block", "take_out_of_drawer"):
        return skill_place(scene, style, rng.uniform(*DESK_DROP_REGION))
    if name == "put_in_drawer":
        lo, hi, floor = drawer_drop_region(scene)
        return skill_place(scene, style, rng.uniform(lo, hi), support_z=floor)
    plan = expert_plan(name, scene, rng, style)
    if name in ("grasp_lift", "grasp_upright", "grasp_flat"):
        last = plan[-1]
        hold = Waypoint(last.pos, last.yaw, 1.0, style.speed, settle=int(rng.integers(3, 20)))
        plan += [hold, *set_down_waypoints(scene, style, rng.uniform(*DESK_DROP_REGION), last.yaw,
                                           carry_z=max(SAFE_Z, last.pos[2]))]
    return plan


class PlayAgent:
    """Generates an endless play stream of actions from the scene's current state."""

    def __init__(self, scene: Scene, controller: EndEffectorController, rng: np.random.Generator) -> None:
        self.scene = scene
        self.controller = controller
        self.rng = rng
        self.events: Counter[str] = Counter()  # oracle events seen, when counting is on
        self.behaviours: Counter[str] = Counter()  # behaviours attempted

    def actions(self, count_events: bool = False) -> Iterator[np.ndarray]:
        """Yield one action per control step forever; the caller steps the controller with it."""
        scene, rng = self.scene, self.rng
        grip = 0.0
        retry: str | None = None
        while True:
            options = affordances(scene)
            if retry is not None and retry in options:
                name = retry
            else:
                names = sorted(options)
                weights = np.array([options[n] for n in names])
                name = names[int(rng.choice(len(names), p=weights / weights.sum()))]
            retry = None
            self.behaviours[name] += 1
            style = draw_style(rng)
            plan = behaviour_plan(name, scene, rng, style)
            if rng.random() < 0.3:  # come in from a different direction now and then
                via = plan[0].pos + np.append(rng.uniform(-0.1, 0.1, 2), rng.uniform(0.02, 0.1))
                plan.insert(0, Waypoint(via, plan[0].yaw, plan[0].grip, style.speed))
            follower = WaypointFollower(plan, scene.tcp_pos, current_yaw(scene), grip)
            start = snapshot(scene)
            seen: set[str] = set()
            task = name if name in TASK_SPECS else None
            success = False
            for _ in range(MAX_BEHAVIOUR_STEPS):
                if follower.done:
                    break
                action = follower.action(scene)
                grip = float(action[7])
                yield action
                if count_events:
                    seen.update(achieved_tasks(start, snapshot(scene)))
                elif task and not success:
                    success = achieved(task, start, snapshot(scene))
            self.events.update(seen)
            success = success or (task in seen)
            if task and not success and rng.random() < RETRY_PROBABILITY:
                retry = task
            if rng.random() < 0.2:  # a short pause between behaviours
                hold = follower.action(scene)
                for _ in range(int(rng.integers(5, 30))):
                    yield hold


def _session_events(args: tuple[int, int]) -> tuple[Counter, Counter]:
    from lerobot_lfp.envs.initial_state import apply_scene, sample_scene

    seed, frames = args
    scene = Scene()
    controller = EndEffectorController(scene)
    rng = np.random.default_rng(seed)
    apply_scene(scene, controller, sample_scene(rng), rng)
    controller.reset()
    agent = PlayAgent(scene, controller, rng)
    stream = agent.actions(count_events=True)
    for _ in range(frames):
        controller.step(next(stream))
    return agent.events, agent.behaviours


def play_event_counts(minutes: float, seed: int = 0, episode_minutes: float = 3.0,
                      workers: int = 2) -> tuple[Counter, Counter]:
    """Run the oracles over `minutes` of play (sessions as `lerobot-lfp collect play` makes them).

    Returns (oracle events per task, behaviours attempted). An event is counted once per behaviour in
    which the task's oracle held at some step, relative to the scene when that behaviour began.
    """
    import multiprocessing as mp

    total = int(round(minutes * 60 * 30))
    per = int(round(episode_minutes * 60 * 30))
    jobs = [(seed * 100_003 + i, min(per, total - i * per)) for i in range(-(-total // per))]
    events: Counter[str] = Counter()
    behaviours: Counter[str] = Counter()
    with mp.get_context("fork").Pool(workers) as pool:
        for e, b in pool.imap(_session_events, jobs):
            events.update(e)
            behaviours.update(b)
    return events, behaviours
