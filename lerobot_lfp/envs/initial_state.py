"""Seeded random initial scenes, with the preconditions each task needs and the start perturbation."""

from __future__ import annotations

import mujoco
import numpy as np

from lerobot_lfp.envs.controller import EndEffectorController
from lerobot_lfp.envs.scene import Scene, top_down_quat

DESK_REGION = (np.array([0.32, -0.10]), np.array([0.43, 0.28]))  # block x, y on the desk
SHELF_REGION = (np.array([0.60, 0.15]), np.array([0.66, 0.39]))  # block x, y on the shelf
ARM_START = np.array([0.36, 0.0, 0.26])  # nominal tool-centre start
ARM_JITTER = np.array([0.06, 0.12, 0.05])
REACHABLE = (np.array([0.15, -0.50, 0.06]), np.array([0.72, 0.50, 0.58]))  # where a perturbed start may go
SETTLE_STEPS = 8  # control steps the scene is simulated after placement so the block comes to rest
MAX_PERTURBATION = 0.4


def _block_quat(upright: bool, yaw: float) -> np.ndarray:
    qz = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    if upright:
        return qz
    qx = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0])  # long axis laid horizontal
    out = np.empty(4)
    mujoco.mju_mulQuat(out, qz, qx)
    return out


def perturbed_start(rng: np.random.Generator, base: np.ndarray, distance: float) -> np.ndarray:
    """`base` moved `distance` metres in a random direction that stays reachable."""
    if not 0.0 <= distance <= MAX_PERTURBATION:
        raise ValueError(f"perturbation {distance} m is outside [0, {MAX_PERTURBATION}] m")
    if distance == 0.0:
        return base
    for _ in range(200):
        v = rng.normal(size=3)
        p = base + distance * v / np.linalg.norm(v)
        if np.all(p >= REACHABLE[0]) and np.all(p <= REACHABLE[1]):
            return p
    raise RuntimeError(f"no reachable start {distance} m from {base.tolist()} found in 200 draws")


def sample_scene(rng: np.random.Generator, task: str | None = None) -> dict:
    """Random scene parameters; a task's preconditions constrain them so the task can be done."""
    block_in_shelf = rng.random() < 0.2
    upright = bool(rng.random() < 0.5)
    door = rng.uniform(0.0, 0.19)
    drawer = rng.uniform(0.0, 0.14)
    if task == "pull_out_of_shelf":
        block_in_shelf = True
    elif task in ("grasp_lift", "grasp_upright", "grasp_flat", "knock_object", "rotate_left", "rotate_right",
                  "sweep_object", "sweep_left", "sweep_right", "put_in_shelf"):
        block_in_shelf = False
    if task in ("grasp_upright", "knock_object"):
        upright = True
    elif task in ("grasp_flat", "sweep_object", "sweep_left", "sweep_right"):
        upright = False
    if task == "open_sliding":
        door = rng.uniform(0.0, 0.06)
    elif task == "close_sliding":
        door = rng.uniform(0.13, 0.19)
    elif task == "open_drawer":
        drawer = rng.uniform(0.0, 0.03)
    elif task == "close_drawer":
        drawer = rng.uniform(0.10, 0.14)
    lo, hi = SHELF_REGION if block_in_shelf else DESK_REGION
    if task == "sweep_object":
        lo = np.array([0.37, lo[1]])
    elif task == "sweep_left":
        hi = np.array([hi[0], 0.15])
    elif task == "sweep_right":
        lo = np.array([lo[0], 0.02])
    xy = rng.uniform(lo, hi)
    return {
        "block_xy": xy,
        "block_upright": upright,
        "block_yaw": rng.uniform(-np.pi, np.pi),
        "block_in_shelf": block_in_shelf,
        "door": door,
        "drawer": drawer,
        "lights": (rng.random(3) < 0.5).astype(np.float64),
        "arm_pos": ARM_START + rng.uniform(-1, 1, 3) * ARM_JITTER,
        "arm_yaw": rng.uniform(-0.4, 0.4),
    }


def apply_scene(scene: Scene, controller: EndEffectorController, params: dict,
                rng: np.random.Generator, perturbation: float = 0.0) -> None:
    """Put the arm, the articulations, the lights and the block where `params` says, then settle."""
    m, d = scene.model, scene.data
    mujoco.mj_resetData(m, d)
    d.qpos[:] = scene.home_qpos
    d.qpos[scene.door_qpos] = params["door"]
    d.qpos[scene.drawer_qpos] = params["drawer"]
    half_height = scene.block_half[2] if params["block_upright"] else scene.block_half[0]
    floor = scene.shelf_floor_z if params["block_in_shelf"] else 0.0
    b = scene.block_qpos
    d.qpos[b:b + 2] = params["block_xy"]
    d.qpos[b + 2] = floor + half_height + 0.001
    d.qpos[b + 3:b + 7] = _block_quat(params["block_upright"], params["block_yaw"])
    scene.lights[:] = params["lights"]
    scene.pressed[:] = 0.0
    scene.apply_lamp_colors()
    start = perturbed_start(rng, np.asarray(params["arm_pos"]), perturbation)
    scene.joint_command[:] = scene.home_qpos[scene.arm_qpos]
    place_arm(scene, controller, start, params["arm_yaw"])


def place_arm(scene: Scene, controller: EndEffectorController, pos: np.ndarray, yaw: float) -> None:
    """Put the tool centre at `pos`, pointing down at `yaw`, with the gripper open (the IK starts from the scene's
    joint command), then settle the scene."""
    m, d = scene.model, scene.data
    q = controller.solve(pos, top_down_quat(yaw), scene.joint_command.copy(), iterations=60)
    d.qpos[scene.arm_qpos] = q
    d.qpos[scene.finger_qpos] = 0.04
    d.qvel[:] = 0.0
    scene.joint_command[:] = q
    d.ctrl[scene.arm_ctrl] = q
    d.ctrl[scene.finger_ctrl] = 0.04
    mujoco.mj_forward(m, d)
    for _ in range(SETTLE_STEPS):
        mujoco.mj_step(m, d, controller.substeps)
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
