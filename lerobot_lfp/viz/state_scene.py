"""Put a `Scene` into the configuration an `observation.state` vector describes.

Datasets store only the 30-d state, yet the 3D view and the task oracles need the whole MuJoCo scene
(body poses, contacts). Every joint of the desk is in the state, so forward kinematics rebuilds it.
"""

from __future__ import annotations

import mujoco
import numpy as np

from lerobot_lfp.envs.scene import STATE_DIM, STATE_INDEX, Scene

_ARM = slice(STATE_INDEX["joint1_pos"], STATE_INDEX["joint7_pos"] + 1)
_BLOCK_POS = slice(STATE_INDEX["block_x"], STATE_INDEX["block_z"] + 1)
_BLOCK_QUAT = slice(STATE_INDEX["block_qw"], STATE_INDEX["block_qz"] + 1)
_BUTTONS = slice(STATE_INDEX["button_red"], STATE_INDEX["button_blue"] + 1)
_LIGHTS = slice(STATE_INDEX["light_red"], STATE_INDEX["light_blue"] + 1)


def set_scene_from_state(scene: Scene, state: np.ndarray) -> None:
    """Set joints, block, door, drawer, buttons and lights from `state` (see `scene.STATE_NAMES`); velocities 0."""
    state = np.asarray(state, dtype=np.float64)
    if state.shape != (STATE_DIM,):
        raise ValueError(f"observation.state has shape {state.shape}, expected ({STATE_DIM},)")
    if not np.all(np.isfinite(state)):
        raise ValueError(f"observation.state holds NaN or inf: {state}")
    d = scene.data
    q = d.qpos
    q[scene.arm_qpos] = state[_ARM]
    q[scene.finger_qpos] = state[STATE_INDEX["gripper_width"]] / 2  # the width is the sum of both fingers
    b = scene.block_qpos
    q[b:b + 3] = state[_BLOCK_POS]
    q[b + 3:b + 7] = state[_BLOCK_QUAT] / np.linalg.norm(state[_BLOCK_QUAT])
    q[scene.door_qpos] = state[STATE_INDEX["door"]]
    q[scene.drawer_qpos] = state[STATE_INDEX["drawer"]]
    q[scene.button_qpos] = state[_BUTTONS]
    d.qvel[:] = 0
    scene.lights[:] = state[_LIGHTS]
    scene.apply_lamp_colors()
    mujoco.mj_forward(scene.model, d)
