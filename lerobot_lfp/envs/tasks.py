"""The paper's 18 tasks and their success oracles.

Each oracle compares the episode's start state with the current state (relative predicates in the
style of CALVIN's task oracle), so it works from any initial scene. `TASK_TABLE` is the single
source of the definitions and thresholds; the README's table is rendered from it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from lerobot_lfp.envs.scene import BUTTONS, Scene

DOOR_DELTA = 0.08  # m the sliding door must move
DRAWER_DELTA = 0.07  # m the drawer must move
LIFT_HIGH = 0.10  # m above its start for grasp_lift
LIFT_LOW = 0.05  # m above its start for grasp_upright / grasp_flat
UPRIGHT_TILT = 20.0  # degrees: the long axis within this of vertical counts as upright
FLAT_TILT = 70.0  # degrees: the long axis beyond this from vertical counts as lying flat
ROTATE_YAW = 60.0  # degrees about world z
ROTATE_MAX_TILT = 30.0  # degrees of change in the long axis' tilt allowed while rotating
SWEEP_DISTANCE = 0.10  # m along y (sweep_left / sweep_right)
SWEEP_OBJECT_DISTANCE = 0.08  # m towards the robot (sweep_object)
ON_DESK_MAX_Z = 0.045  # m: block centre at most this high (and above the desk top) means it rests on the desk
SHELF_MARGIN = 0.005  # m


@dataclass(frozen=True)
class BlockFacts:
    """What the oracles need to know about the block at one instant."""

    pos: np.ndarray
    rot: np.ndarray  # 3x3 world rotation
    tilt: float  # degrees between the long axis and vertical
    on_desk: bool
    in_shelf: bool
    held: bool  # touched by a finger and by nothing but the gripper
    touched_by_gripper: bool


@dataclass(frozen=True)
class Snapshot:
    """The scene quantities the oracles compare."""

    block: BlockFacts
    door: float
    drawer: float
    lights: np.ndarray


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, np.asarray(q, dtype=np.float64) / np.linalg.norm(q))
    return out.reshape(3, 3)


def in_shelf(scene: Scene, pos: np.ndarray) -> bool:
    lo = scene.shelf_center - scene.shelf_half - SHELF_MARGIN
    hi = scene.shelf_center + scene.shelf_half + SHELF_MARGIN
    return bool(np.all(pos >= lo) and np.all(pos <= hi))


def snapshot(scene: Scene) -> Snapshot:
    pos = scene.block_pos
    rot = quat_to_mat(scene.block_quat)
    tilt = float(np.degrees(np.arccos(np.clip(abs(rot[2, 2]), 0.0, 1.0))))
    touching = scene.block_contacts()
    gripper = touching & scene.arm_geoms
    held = bool(touching & scene.finger_geoms) and touching <= scene.arm_geoms
    block = BlockFacts(pos=pos, rot=rot, tilt=tilt, on_desk=bool(0.0 < pos[2] < ON_DESK_MAX_Z),
                       in_shelf=in_shelf(scene, pos), held=held, touched_by_gripper=bool(gripper))
    return Snapshot(block=block, door=scene.door, drawer=scene.drawer, lights=scene.lights.copy())


def yaw_change(start: BlockFacts, now: BlockFacts) -> float:
    """Signed rotation about world z between two block orientations, degrees (counter-clockwise > 0)."""
    rel = now.rot @ start.rot.T
    return float(np.degrees(np.arctan2(rel[1, 0] - rel[0, 1], rel[0, 0] + rel[1, 1])))


def _lifted(s: Snapshot, n: Snapshot, height: float) -> bool:
    return n.block.held and n.block.pos[2] - s.block.pos[2] >= height


def _slid(s: Snapshot, n: Snapshot) -> np.ndarray | None:
    """Block displacement if it stayed on the desk and is not being carried, else None."""
    if n.block.held or not n.block.on_desk or not s.block.on_desk:
        return None
    return n.block.pos - s.block.pos


def _rotated(s: Snapshot, n: Snapshot, sign: float) -> bool:
    return abs(n.block.tilt - s.block.tilt) < ROTATE_MAX_TILT and sign * yaw_change(s.block, n.block) > ROTATE_YAW


def _light(i: int) -> Callable[[Snapshot, Snapshot], bool]:
    return lambda s, n: bool(n.lights[i] != s.lights[i])


def _grasp_upright(s: Snapshot, n: Snapshot) -> bool:
    return s.block.tilt < UPRIGHT_TILT and _lifted(s, n, LIFT_LOW) and n.block.tilt < UPRIGHT_TILT


def _grasp_flat(s: Snapshot, n: Snapshot) -> bool:
    return s.block.tilt > FLAT_TILT and _lifted(s, n, LIFT_LOW) and n.block.tilt > FLAT_TILT


def _swept(axis: int, distance: float) -> Callable[[Snapshot, Snapshot], bool]:
    """Slid along the desk by `distance` (signed) along world `axis`."""

    def oracle(s: Snapshot, n: Snapshot) -> bool:
        d = _slid(s, n)
        return d is not None and np.sign(distance) * d[axis] >= abs(distance)

    return oracle


def _knocked(s: Snapshot, n: Snapshot) -> bool:
    return s.block.tilt < UPRIGHT_TILT and n.block.tilt > FLAT_TILT and n.block.on_desk and not n.block.held


def _put_in_shelf(s: Snapshot, n: Snapshot) -> bool:
    return not s.block.in_shelf and n.block.in_shelf and not n.block.touched_by_gripper


def _pulled_out_of_shelf(s: Snapshot, n: Snapshot) -> bool:
    return s.block.in_shelf and n.block.on_desk and not n.block.touched_by_gripper


@dataclass(frozen=True)
class TaskSpec:
    name: str
    definition: str  # human-readable, rendered into the docs
    oracle: Callable[[Snapshot, Snapshot], bool]


_HELD = "held only by the gripper"
TASK_TABLE: tuple[TaskSpec, ...] = (
    TaskSpec("grasp_lift", f"block {_HELD}, >= {LIFT_HIGH} m above its start height",
             lambda s, n: _lifted(s, n, LIFT_HIGH)),
    TaskSpec("grasp_upright", f"block started upright (long axis < {UPRIGHT_TILT} deg from vertical); now {_HELD}, "
             f">= {LIFT_LOW} m up and still upright", _grasp_upright),
    TaskSpec("grasp_flat", f"block started lying flat (long axis > {FLAT_TILT} deg from vertical); now {_HELD}, "
             f">= {LIFT_LOW} m up and still flat", _grasp_flat),
    TaskSpec("open_sliding", f"sliding door moved >= {DOOR_DELTA} m towards open",
             lambda s, n: n.door - s.door >= DOOR_DELTA),
    TaskSpec("close_sliding", f"sliding door moved >= {DOOR_DELTA} m towards closed",
             lambda s, n: s.door - n.door >= DOOR_DELTA),
    TaskSpec("open_drawer", f"drawer pulled out >= {DRAWER_DELTA} m", lambda s, n: n.drawer - s.drawer >= DRAWER_DELTA),
    TaskSpec("close_drawer", f"drawer pushed in >= {DRAWER_DELTA} m", lambda s, n: s.drawer - n.drawer >= DRAWER_DELTA),
    TaskSpec("sweep_object", f"block slid >= {SWEEP_OBJECT_DISTANCE} m towards the robot (-x) along the desk, "
             "not carried", _swept(0, -SWEEP_OBJECT_DISTANCE)),
    TaskSpec("knock_object", f"block started upright (< {UPRIGHT_TILT} deg) and now lies on the desk "
             f"(> {FLAT_TILT} deg), not held", _knocked),
    TaskSpec("push_red_button", "red light changed state", _light(0)),
    TaskSpec("push_green_button", "green light changed state", _light(1)),
    TaskSpec("push_blue_button", "blue light changed state", _light(2)),
    TaskSpec("rotate_left", f"block turned > {ROTATE_YAW} deg counter-clockwise about z (seen from above), "
             f"tilt changed < {ROTATE_MAX_TILT} deg", lambda s, n: _rotated(s, n, 1.0)),
    TaskSpec("rotate_right", f"block turned > {ROTATE_YAW} deg clockwise about z, tilt changed "
             f"< {ROTATE_MAX_TILT} deg", lambda s, n: _rotated(s, n, -1.0)),
    TaskSpec("sweep_left", f"block slid >= {SWEEP_DISTANCE} m to the robot's left (+y) along the desk, not carried",
             _swept(1, SWEEP_DISTANCE)),
    TaskSpec("sweep_right", f"block slid >= {SWEEP_DISTANCE} m to the robot's right (-y) along the desk, "
             "not carried", _swept(1, -SWEEP_DISTANCE)),
    TaskSpec("put_in_shelf", "block was outside the shelf and now rests in it, released by the gripper",
             _put_in_shelf),
    TaskSpec("pull_out_of_shelf", "block was in the shelf and now rests on the desk, released by the gripper",
             _pulled_out_of_shelf),
)  # fmt: skip
TASKS: tuple[str, ...] = tuple(t.name for t in TASK_TABLE)
TASK_SPECS = {t.name: t for t in TASK_TABLE}
assert len(TASKS) == 18 and len(BUTTONS) == 3


def check_task_name(task: str) -> str:
    """Return `task` if it is one of the 18 tasks, else raise naming the valid ones."""
    if task not in TASK_SPECS:
        raise ValueError(f"unknown task {task!r}; expected one of: {', '.join(TASKS)}")
    return task


def achieved(task: str, start: Snapshot, now: Snapshot) -> bool:
    return bool(TASK_SPECS[check_task_name(task)].oracle(start, now))


def achieved_tasks(start: Snapshot, now: Snapshot) -> list[str]:
    """Every task whose oracle holds between `start` and `now` (used to label play)."""
    return [t.name for t in TASK_TABLE if t.oracle(start, now)]
