"""Scripted skills: the expert that makes demos and test-case goals, and the building blocks of play.

A skill is a list of end-effector waypoints computed from the scene when it starts; a
`WaypointFollower` turns them into smooth absolute actions (the commanded pose moves towards each
waypoint at a bounded speed). A `Style` varies how a skill is done (speed, approach height, grasp
offset, pauses), which is how the play agent differs from the expert: same skills, varied styles.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lerobot_lfp.envs.scene import Scene, top_down_quat
from lerobot_lfp.envs.tasks import UPRIGHT_TILT, quat_to_mat

DT = 1.0 / 30.0
ACCEL = 1.5  # m/s^2: trapezoidal speed profile; a velocity step would jerk a held block out of the fingers
YAW_SPEED = 2.0  # rad/s
# Gripper yaws the IK reaches comfortably near the desk (joint 7 sits near 1 rad at yaw 0).
YAW_MIN, YAW_MAX = -1.6, 3.4
SAFE_Z = 0.22  # travel height above the desk clutter


@dataclass
class Style:
    """How a skill is performed; the expert uses the defaults."""

    speed: float = 0.30  # m/s of the commanded pose
    approach_height: float = 0.10  # m above the grasp or contact point before descending
    grasp_offset: np.ndarray = field(default_factory=lambda: np.zeros(2))  # m, fumbles when large
    pause: int = 0  # extra control steps to wait at each waypoint
    lift: float = 0.15  # m lifted by grasp_lift


@dataclass
class Waypoint:
    pos: np.ndarray
    yaw: float
    grip: float  # 0 open, 1 closed
    speed: float
    settle: int = 0  # steps to hold once reached
    tol: float = 0.015  # m between tool centre and target to count as reached


class WaypointFollower:
    """Produces actions that move the commanded pose through waypoints, then reports done."""

    def __init__(self, waypoints: list[Waypoint], pos: np.ndarray, yaw: float, grip: float,
                 max_wait: int = 20) -> None:
        self.waypoints = list(waypoints)
        self.pos = np.array(pos, dtype=np.float64)
        self.yaw = float(yaw)
        self.grip = float(grip)
        self.max_wait = max_wait
        self._index = 0
        self._held = 0
        self._speed = 0.0

    @property
    def done(self) -> bool:
        return self._index >= len(self.waypoints)

    def action(self, scene: Scene) -> np.ndarray:
        """Next action; call `done` first. Once done it keeps commanding the last pose."""
        if not self.done:
            wp = self.waypoints[self._index]
            delta = wp.pos - self.pos
            dist = np.linalg.norm(delta)
            self._speed = min(wp.speed, self._speed + ACCEL * DT, np.sqrt(2 * ACCEL * dist) + ACCEL * DT)
            step = self._speed * DT
            self.pos = wp.pos.copy() if dist <= step else self.pos + delta * (step / dist)
            dyaw = wp.yaw - self.yaw
            self.yaw = wp.yaw if abs(dyaw) <= YAW_SPEED * DT else self.yaw + np.sign(dyaw) * YAW_SPEED * DT
            changed_grip = wp.grip != self.grip
            self.grip = wp.grip
            arrived = dist <= step and self.yaw == wp.yaw
            if arrived:
                close = np.linalg.norm(scene.tcp_pos - wp.pos) < wp.tol
                self._held += 1
                needed = wp.settle + (10 if changed_grip else 0)
                if self._held > needed and (close or self._held > needed + self.max_wait):
                    self._index += 1
                    self._held = 0
                    self._speed = 0.0
        return np.concatenate([self.pos, top_down_quat(self.yaw), [self.grip]]).astype(np.float32)


# ----- geometry helpers --------------------------------------------------------------------------
def wrap_yaw(yaw: float, period: float, lo: float = YAW_MIN, hi: float = YAW_MAX,
             prefer: float = 0.0) -> float:
    """The equivalent of `yaw` (mod `period`) inside [lo, hi] closest to `prefer`."""
    candidates = [yaw + k * period for k in range(-8, 9)]
    inside = [c for c in candidates if lo <= c <= hi]
    return min(inside or candidates, key=lambda c: abs(c - prefer))


def block_axes(scene: Scene) -> tuple[np.ndarray, bool]:
    """Block rotation matrix and whether it stands upright."""
    rot = quat_to_mat(scene.block_quat)
    tilt = np.degrees(np.arccos(np.clip(abs(rot[2, 2]), 0.0, 1.0)))
    return rot, bool(tilt < UPRIGHT_TILT)


def block_half_height(scene: Scene) -> float:
    """Half of the block's vertical extent in its current orientation."""
    rot, _ = block_axes(scene)
    return float(np.abs(rot[2]) @ scene.block_half)


def grasp_yaw(scene: Scene, prefer: float = 0.0, lo: float = YAW_MIN, hi: float = YAW_MAX) -> float:
    """A gripper yaw whose fingers close across two opposite faces of the block's short sides.

    Fingers close along (sin yaw, -cos yaw): they must be parallel to a face normal of a short side.
    """
    rot, upright = block_axes(scene)
    # A horizontal normal of a short side: upright, the block's local x; lying flat, the horizontal
    # direction across its long (local z) axis.
    axis = rot[:, 0] if upright else np.cross([0.0, 0.0, 1.0], rot[:, 2])
    normal_yaw = float(np.arctan2(axis[1], axis[0]))
    yaw = normal_yaw + np.pi / 2  # fingers along the normal
    return wrap_yaw(yaw, np.pi / 2 if upright else np.pi, lo, hi, prefer)


# ----- skills --------------------------------------------------------------------------------------
def _grasp_waypoints(scene: Scene, style: Style, yaw: float, lift_to: float) -> list[Waypoint]:
    b = scene.block_pos
    grasp = np.array([b[0] + style.grasp_offset[0], b[1] + style.grasp_offset[1], b[2] + 0.005])
    above = grasp + [0, 0, style.approach_height]
    v, p = style.speed, style.pause
    return [
        Waypoint(above, yaw, 0.0, v, settle=p),
        Waypoint(grasp, yaw, 0.0, v * 0.6, settle=p, tol=0.01),
        Waypoint(grasp, yaw, 1.0, v, settle=4),
        Waypoint(np.array([grasp[0], grasp[1], lift_to]), yaw, 1.0, v * 0.7, settle=p),
    ]


def skill_grasp_lift(scene: Scene, style: Style, height: float | None = None) -> list[Waypoint]:
    lift = style.lift if height is None else height
    return _grasp_waypoints(scene, style, grasp_yaw(scene), scene.block_pos[2] + lift + 0.005)


def skill_place(scene: Scene, style: Style, target: np.ndarray, carry_z: float = SAFE_Z,
                support_z: float = 0.0) -> list[Waypoint]:
    """Grasp the block, carry it at `carry_z` and set it down at `target` (x, y) on a surface at height
    `support_z` (desk 0, shelf floor, drawer floor), then retreat."""
    yaw = grasp_yaw(scene)
    grasp = _grasp_waypoints(scene, style, yaw, max(carry_z, scene.block_pos[2] + 0.05))
    return grasp + set_down_waypoints(scene, style, target, yaw, carry_z, support_z)


def set_down_waypoints(scene: Scene, style: Style, target: np.ndarray, yaw: float, carry_z: float = SAFE_Z,
                       support_z: float = 0.0) -> list[Waypoint]:
    """Carry the held block over `target` (x, y), lower it onto a surface at `support_z`, release, retreat."""
    drop_z = support_z + block_half_height(scene) + 0.015  # TCP is 5 mm above the block centre; 1 cm drop
    over = np.array([target[0], target[1], carry_z])
    down = np.array([target[0], target[1], drop_z])
    v = style.speed
    return [Waypoint(over, yaw, 1.0, v, settle=style.pause), Waypoint(down, yaw, 1.0, v * 0.6),
            Waypoint(down, yaw, 0.0, v, settle=2), Waypoint(over, yaw, 0.0, v)]


def rotate_grasp_yaw(scene: Scene, direction: float, angle: float = np.pi / 2) -> float:
    """The grasp yaw of `skill_rotate`: one that leaves the wrist room to turn by `angle` in `direction`."""
    lo, hi = (YAW_MIN, YAW_MAX - angle) if direction > 0 else (YAW_MIN + angle, YAW_MAX)
    return grasp_yaw(scene, prefer=(lo + hi) / 2, lo=lo, hi=hi)


def skill_rotate(scene: Scene, style: Style, direction: float, angle: float = np.pi / 2) -> list[Waypoint]:
    """Grasp, lift a little, turn the block by `angle` (counter-clockwise for direction +1), set down."""
    yaw = rotate_grasp_yaw(scene, direction, angle)
    b = scene.block_pos
    wps = _grasp_waypoints(scene, style, yaw, b[2] + 0.03)
    up = wps[-1].pos
    turned = yaw + direction * angle
    down = up - [0, 0, 0.02]
    v = style.speed
    wps += [Waypoint(up, turned, 1.0, v, settle=style.pause), Waypoint(down, turned, 1.0, v * 0.5),
            Waypoint(down, turned, 0.0, v, settle=2), Waypoint(down + [0, 0, style.approach_height], turned, 0.0, v)]
    return wps


def skill_push(scene: Scene, style: Style, start: np.ndarray, end: np.ndarray, yaw: float,
               retreat: float | None = None) -> list[Waypoint]:
    """Closed gripper lowered at `start`, moved in a straight line to `end`, lifted away."""
    v, p = style.speed, style.pause
    up = np.array([0, 0, style.approach_height if retreat is None else retreat])
    return [
        Waypoint(start + up, yaw, 1.0, v, settle=p),
        Waypoint(start, yaw, 1.0, v * 0.6, settle=p, tol=0.012),
        Waypoint(end, yaw, 1.0, v * 0.6, tol=0.03),
        Waypoint(end + up, yaw, 1.0, v),
    ]


def skill_sweep(scene: Scene, style: Style, direction: np.ndarray, distance: float) -> list[Waypoint]:
    """Push the block along the desk in `direction` (unit, horizontal) by about `distance`."""
    b = scene.block_pos
    direction = np.array([direction[0], direction[1], 0.0])
    yaw = wrap_yaw(float(np.arctan2(direction[1], direction[0])), np.pi)
    back = 0.07  # start behind the block's far extent (half length 4 cm + clearance)
    start = np.array([b[0], b[1], 0.03]) - direction * back
    start[:2] += style.grasp_offset
    end = start + direction * (distance + back - 0.03)
    return skill_push(scene, style, start, end, yaw)


def skill_knock(scene: Scene, style: Style, direction: np.ndarray) -> list[Waypoint]:
    """Push the upright block's top so it falls over in `direction`."""
    b = scene.block_pos
    direction = np.array([direction[0], direction[1], 0.0])
    yaw = wrap_yaw(float(np.arctan2(direction[1], direction[0])), np.pi)
    start = np.array([b[0], b[1], 0.075]) - direction * 0.06
    end = start + direction * 0.14
    return skill_push(scene, style, start, end, yaw)


def skill_button(scene: Scene, style: Style, index: int, depth: float = 0.018) -> list[Waypoint]:
    cap = scene.model.geom(f"button_{('red', 'green', 'blue')[index]}_cap").id
    c = scene.geom_pos(cap)
    rest_top = c[2] + scene.model.geom_size[cap][1] - scene.data.qpos[scene.button_qpos[index]]
    # Finger tips sit 2 cm below the TCP; the commanded depth goes past the cap's 12 mm stop on purpose.
    press = np.array([c[0], c[1], rest_top - depth + 0.02])
    v, p = style.speed, style.pause
    above = press + [0, 0, style.approach_height]
    return [Waypoint(above, 0.0, 1.0, v, settle=p), Waypoint(press, 0.0, 1.0, v * 0.5, settle=4, tol=0.008),
            Waypoint(above, 0.0, 1.0, v)]


def skill_drawer(scene: Scene, style: Style, distance: float) -> list[Waypoint]:
    """Grasp the drawer's handle post and move it by `distance` (> 0 pulls it out)."""
    h = scene.geom_pos(scene.drawer_handle_geom)
    half = scene.model.geom_size[scene.drawer_handle_geom][1]
    top = h[2] + half
    grasp = np.array([h[0], h[1], top - 0.03])
    moved = grasp + [-distance, 0, 0]
    v, p = style.speed, style.pause
    yaw = np.pi / 2  # fingers close along x, so pulling presses a pad face against the post
    return [
        Waypoint(grasp + [0, 0, style.approach_height], yaw, 0.0, v, settle=p),
        Waypoint(grasp, yaw, 0.0, v * 0.6, settle=p, tol=0.01),
        Waypoint(grasp, yaw, 1.0, v, settle=3),
        Waypoint(moved, yaw, 1.0, v * 0.5, tol=0.03),
        Waypoint(moved, yaw, 0.0, v, settle=2),
        Waypoint(moved + [0, 0, style.approach_height], yaw, 0.0, v),
    ]


def skill_door(scene: Scene, style: Style, distance: float) -> list[Waypoint]:
    """Push the sliding door's handle sideways by `distance` (> 0 opens, along +y)."""
    h = scene.geom_pos(scene.door_handle_geom)
    side = 1.0 if distance > 0 else -1.0
    start = np.array([h[0], h[1] - side * 0.045, h[2] + 0.01])
    end = start + [0, distance + side * 0.02, 0]
    return skill_push(scene, style, start, end, yaw=np.pi / 2, retreat=0.12)


# Where a withdrawn-hand goal leaves the arm (`skill_withdraw`): the nominal start of every scene
# (`initial_state.ARM_START`), pointing down at yaw 0 with the gripper open.
REST_POS = np.array([0.36, 0.0, 0.26])
REST_YAW = 0.0


def skill_withdraw(style: Style, pos: np.ndarray, yaw: float) -> list[Waypoint]:
    """From the commanded pose (`pos`, `yaw`): open the gripper, rise clear of the desk, go to the rest pose
    (REST_POS, open). What a user does before showing the desk they want, so the goal shows the scene and not the
    hand at its work."""
    here = np.asarray(pos, dtype=np.float64).copy()
    up = np.array([here[0], here[1], max(here[2], REST_POS[2], SAFE_Z)])
    return [Waypoint(here, yaw, 0.0, style.speed), Waypoint(up, yaw, 0.0, style.speed),
            Waypoint(REST_POS.copy(), REST_YAW, 0.0, style.speed, settle=5)]


def skill_move_to(scene: Scene, style: Style, pos: np.ndarray, yaw: float, grip: float) -> list[Waypoint]:
    return [Waypoint(np.asarray(pos, dtype=np.float64), yaw, grip, style.speed, settle=style.pause)]


# ----- the expert ----------------------------------------------------------------------------------
DESK_DROP_REGION = (np.array([0.32, -0.10]), np.array([0.44, 0.28]))
SHELF_DROP_REGION = (np.array([0.60, 0.14]), np.array([0.66, 0.40]))


def expert_plan(task: str, scene: Scene, rng: np.random.Generator, style: Style | None = None) -> list[Waypoint]:
    """Waypoints that achieve `task` from the current scene (the scripted expert)."""
    style = style or Style()
    b = scene.block_pos
    if task == "grasp_lift":
        return skill_grasp_lift(scene, style)
    if task in ("grasp_upright", "grasp_flat"):
        return skill_grasp_lift(scene, style, height=0.08)
    if task == "open_sliding":
        return skill_door(scene, style, 0.11)
    if task == "close_sliding":
        return skill_door(scene, style, -0.11)
    if task == "open_drawer":  # as far as it goes, less a margin
        return skill_drawer(scene, style, max(0.10, scene.drawer_range[1] - 0.005 - scene.drawer))
    if task == "close_drawer":
        return skill_drawer(scene, style, -min(0.11, scene.drawer))
    if task == "sweep_object":
        return skill_sweep(scene, style, np.array([-1.0, 0.0]), 0.10)
    if task == "sweep_left":
        return skill_sweep(scene, style, np.array([0.0, 1.0]), 0.13)
    if task == "sweep_right":
        return skill_sweep(scene, style, np.array([0.0, -1.0]), 0.13)
    if task == "knock_object":
        direction = np.array([0.0, 1.0]) if b[1] < 0.1 else np.array([0.0, -1.0])
        return skill_knock(scene, style, direction)
    if task.startswith("push_") and task.endswith("_button"):
        return skill_button(scene, style, ("red", "green", "blue").index(task.split("_")[1]))
    if task == "rotate_left":
        return skill_rotate(scene, style, 1.0)
    if task == "rotate_right":
        return skill_rotate(scene, style, -1.0)
    if task == "put_in_shelf":
        target = rng.uniform(*SHELF_DROP_REGION)
        return skill_place(scene, style, target, carry_z=0.30, support_z=scene.shelf_floor_z)
    if task == "pull_out_of_shelf":
        return skill_place(scene, style, rng.uniform(*DESK_DROP_REGION), carry_z=0.30)
    raise ValueError(f"no expert for task {task!r}")
