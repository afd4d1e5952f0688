"""End-effector commands to joint position targets by damped-least-squares IK.

Why IK to position actuators and not a mocap weld: the actuators keep their force limits, so the arm
cannot push through the desk or press a button past its stop (a weld ignores both).

The IK is warm-started from the previous joint command, so a few iterations per 30 Hz step track a
smoothly moving target; a nullspace term pulls the redundant 7th degree of freedom towards the rest
posture so the elbow does not drift over long play sessions.
"""

from __future__ import annotations

import mujoco
import numpy as np

from lerobot_lfp.envs.scene import FINGER_MAX, Scene

# Action bounds: [x, y, z] of the tool centre point in the world frame (metres), a unit quaternion
# [w, x, y, z] for the gripper frame, and the gripper command in [0 (open), 1 (closed)].
POSITION_LOW = np.array([0.05, -0.55, -0.12])  # below the desk top: into the open drawer
POSITION_HIGH = np.array([0.80, 0.55, 0.60])
ACTION_LOW = np.concatenate([POSITION_LOW, -np.ones(4), [0.0]]).astype(np.float32)
ACTION_HIGH = np.concatenate([POSITION_HIGH, np.ones(4), [1.0]]).astype(np.float32)
ACTION_NAMES = ("x", "y", "z", "qw", "qx", "qy", "qz", "gripper")
ACTION_DIM = len(ACTION_NAMES)

MAX_STEP_POS = 0.05  # metres: a farther target is approached at most this much per control step
MAX_STEP_ROT = 0.35  # radians per control step, likewise
DAMPING = 0.05  # DLS damping lambda
NULLSPACE_GAIN = 0.1
CONTROL_HZ = 30
SUBSTEPS = 12  # physics steps per control step; the MJCF's timestep is 1 / (CONTROL_HZ * SUBSTEPS)


class EndEffectorController:
    """Turns an 8-D end-effector action into actuator controls."""

    def __init__(self, scene: Scene, iterations: int = 2) -> None:
        self.scene = scene
        self.iterations = iterations
        self.substeps = SUBSTEPS
        dt = scene.model.opt.timestep * SUBSTEPS
        if abs(dt - 1.0 / CONTROL_HZ) > 1e-6:
            raise ValueError(f"model timestep gives a control period of {dt} s, expected 1/{CONTROL_HZ} s")
        self.ik_data = mujoco.MjData(scene.model)
        self.jacp = np.zeros((3, scene.model.nv))
        self.jacr = np.zeros((3, scene.model.nv))
        self.rest = scene.home_qpos[scene.arm_qpos].copy()
        self._quat = np.empty(4)
        self._err_rot = np.empty(3)
        self._jac = np.empty((6, 7))
        self._err = np.empty(6)
        self._damping = DAMPING**2 * np.eye(6)
        self._eye7 = np.eye(7)

    def reset(self) -> None:
        self.scene.joint_command[:] = self.scene.data.qpos[self.scene.arm_qpos]

    def apply(self, action: np.ndarray) -> None:
        """Validate `action`, solve IK and write `data.ctrl`."""
        action = validate_action(action)
        target_pos = np.clip(action[:3], POSITION_LOW, POSITION_HIGH)
        target_quat = action[3:7] / np.linalg.norm(action[3:7])
        scene = self.scene
        q = self.solve(target_pos, target_quat, scene.joint_command.copy())
        scene.joint_command[:] = q
        scene.data.ctrl[scene.arm_ctrl] = q
        scene.data.ctrl[scene.finger_ctrl] = FINGER_MAX * (1.0 - float(np.clip(action[7], 0.0, 1.0)))

    def step(self, action: np.ndarray) -> None:
        """One 30 Hz control step: IK, physics, then the buttons' lights."""
        self.apply(action)
        mujoco.mj_step(self.scene.model, self.scene.data, self.substeps)
        self.scene.update_lights()

    def solve(self, target_pos: np.ndarray, target_quat: np.ndarray, q: np.ndarray,
              iterations: int | None = None) -> np.ndarray:
        """Joint positions that bring the tool centre to the target pose, starting from `q`."""
        s, m, d = self.scene, self.scene.model, self.ik_data
        site, cols = s.tcp_site, s.arm_dof
        jac, err = self._jac, self._err
        for _ in range(iterations or self.iterations):
            d.qpos[s.arm_qpos] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            err[:3] = target_pos - d.site_xpos[site]
            n = np.sqrt(err[:3] @ err[:3])
            if n > MAX_STEP_POS:
                err[:3] *= MAX_STEP_POS / n
            mujoco.mju_mat2Quat(self._quat, d.site_xmat[site])
            mujoco.mju_subQuat(self._err_rot, target_quat, self._quat)  # in the current site frame
            err[3:] = d.site_xmat[site].reshape(3, 3) @ self._err_rot
            r = np.sqrt(err[3:] @ err[3:])
            if r > MAX_STEP_ROT:
                err[3:] *= MAX_STEP_ROT / r
            mujoco.mj_jacSite(m, d, self.jacp, self.jacr, site)
            jac[:3] = self.jacp[:, cols]
            jac[3:] = self.jacr[:, cols]
            jjt = jac @ jac.T + self._damping
            pinv = jac.T @ np.linalg.inv(jjt)
            dq = pinv @ err + (self._eye7 - pinv @ jac) @ (NULLSPACE_GAIN * (self.rest - q))
            q = np.minimum(np.maximum(q + dq, s.joint_low), s.joint_high)
        return q


def validate_action(action: np.ndarray) -> np.ndarray:
    """Reject actions that would silently do the wrong thing: wrong shape, NaN/inf, a zero quaternion."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (ACTION_DIM,):
        raise ValueError(f"action has shape {a.shape}, expected ({ACTION_DIM},): {list(ACTION_NAMES)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action contains NaN or inf: {a.tolist()}")
    if np.linalg.norm(a[3:7]) < 1e-6:
        raise ValueError(f"action quaternion {a[3:7].tolist()} has zero norm; expected a unit quaternion")
    return a
