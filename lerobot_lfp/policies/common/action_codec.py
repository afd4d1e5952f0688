"""What the network predicts, and how that becomes the env's 8-D absolute action.

The playground takes absolute end-effector commands: position `x, y, z`, a unit quaternion `qw, qx, qy, qz`
and the gripper in [0 open, 1 closed]. Two codings of that for the network:

* `absolute` (the paper's): the 8 numbers as they are, min-max normalised by LeRobot's normalizer over the
  whole workspace, the gripper one more continuous dimension.
* `relative`: the command relative to the current end-effector pose, the way most later work does it
  (CALVIN's `rel_actions`): position offset / `position_scale`, rotation offset as a world-frame rotation
  vector / `rotation_scale`, each clamped to [-1, 1]. The controller moves at most 5 cm and 0.35 rad a step
  (`envs.controller.MAX_STEP_POS`, `MAX_STEP_ROT`), so these scales cover every command that has an effect,
  and a fingertip's millimetres are a visible part of the range instead of 1/1000 of the desk. Measured on
  one hour of play: 99.9% of position offsets are below 4.4 cm, of rotation offsets below 0.26 rad.

The gripper is either part of the continuous prediction (`gripper_head="continuous"`, the paper's) or a
separate open/closed logit trained with binary cross-entropy (`"binary"`, as HULC does): play closes or
opens it, nothing in between, and a continuous head sampled near 0.5 flips it every few steps.

The quaternion helpers are written for torch (batches on any device); MuJoCo's (w, x, y, z) order.
"""

from __future__ import annotations

import torch
from torch import Tensor

EE_POSITION = slice(0, 3)  # in observation.state and in the action
EE_QUAT = slice(3, 7)
GRIPPER = 7


def quat_mul(a: Tensor, b: Tensor) -> Tensor:
    """Hamilton product a * b, (..., 4) in (w, x, y, z)."""
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack([aw * bw - ax * bx - ay * by - az * bz,
                        aw * bx + ax * bw + ay * bz - az * by,
                        aw * by - ax * bz + ay * bw + az * bx,
                        aw * bz + ax * by - ay * bx + az * bw], dim=-1)


def quat_conj(q: Tensor) -> Tensor:
    return q * q.new_tensor([1.0, -1.0, -1.0, -1.0])


def quat_to_rotvec(q: Tensor) -> Tensor:
    """Unit quaternion (..., 4) -> rotation vector (..., 3), the shorter of the two equivalent rotations."""
    q = torch.where(q[..., :1] < 0, -q, q)
    w, v = q[..., :1], q[..., 1:]
    n = v.norm(dim=-1, keepdim=True)
    angle = 2 * torch.atan2(n, w)
    scale = torch.where(n > 1e-7, angle / n.clamp(min=1e-7), 2.0 / w.clamp(min=1e-7))
    return v * scale


def rotvec_to_quat(r: Tensor) -> Tensor:
    """Rotation vector (..., 3) -> unit quaternion (..., 4)."""
    angle = r.norm(dim=-1, keepdim=True)
    half = angle / 2
    # sin(half) / angle, with its limit 1/2 at 0.
    k = torch.where(angle > 1e-7, torch.sin(half) / angle.clamp(min=1e-7), torch.full_like(angle, 0.5))
    return torch.cat([torch.cos(half), r * k], dim=-1)


def normalize_quat(q: Tensor) -> Tensor:
    return q / q.norm(dim=-1, keepdim=True).clamp(min=1e-8)


class ActionCodec:
    """Encodes absolute actions into the network's targets and decodes its predictions back.

    `continuous_dim` numbers go to the continuous head; with `binary_gripper` the gripper is a separate
    0/1 target. All tensors carry any leading dims; `ee_pose` is the current (x, y, z, qw, qx, qy, qz)
    in metres, unnormalised.
    """

    def __init__(self, action_space: str, binary_gripper: bool, position_scale: float, rotation_scale: float,
                 action_dim: int) -> None:
        if action_space not in ("absolute", "relative"):
            raise ValueError(f"action_space {action_space!r} is not 'absolute' or 'relative'")
        if action_space == "relative" and action_dim != 8:
            raise ValueError(f"relative actions need the playground's 8-D action (x, y, z, quaternion, gripper); "
                             f"the dataset's action has {action_dim} dims")
        if binary_gripper and action_dim <= GRIPPER:
            raise ValueError(f"a binary gripper head needs the gripper at action dim {GRIPPER}; the action has "
                             f"{action_dim} dims (set --policy.gripper_head=continuous)")
        self.relative = action_space == "relative"
        self.binary_gripper = binary_gripper
        self.position_scale, self.rotation_scale = position_scale, rotation_scale
        self.action_dim = action_dim
        # Absolute with a binary gripper: every dim but the gripper's is continuous (dims past it too, never dropped).
        base = 6 if self.relative else (action_dim - 1 if binary_gripper else action_dim)
        self.continuous_dim = base + (1 if self.relative and not binary_gripper else 0)

    def encode(self, action: Tensor, ee_pose: Tensor | None, reach: Tensor | float = 1.0
               ) -> tuple[Tensor, Tensor | None]:
        """Absolute (normalised if the codec is absolute) actions -> (continuous targets, gripper 0/1 or None).

        `reach` (broadcast against (..., 1)) multiplies the relative scales: an action j steps ahead of
        `ee_pose` (action chunks) is scaled by j + 1.
        """
        gripper = (action[..., GRIPPER] > self._gripper_threshold).float() if self.binary_gripper else None
        if not self.relative:
            if not self.binary_gripper:
                return action, gripper
            return torch.cat([action[..., :GRIPPER], action[..., GRIPPER + 1:]], dim=-1), gripper
        if ee_pose is None:
            raise ValueError("relative actions need the raw end-effector pose (observation.ee_pose)")
        dpos = (action[..., EE_POSITION] - ee_pose[..., EE_POSITION]) / (self.position_scale * reach)
        delta = quat_mul(normalize_quat(action[..., EE_QUAT]), quat_conj(normalize_quat(ee_pose[..., EE_QUAT])))
        drot = quat_to_rotvec(delta) / (self.rotation_scale * reach)
        parts = [dpos, drot] + ([] if self.binary_gripper else [action[..., GRIPPER:] * 2 - 1])
        return torch.cat(parts, dim=-1).clamp(-1.0, 1.0), gripper

    def decode(self, continuous: Tensor, gripper_logit: Tensor | None, ee_pose: Tensor | None,
               reach: Tensor | float = 1.0) -> Tensor:
        """Network outputs -> the action in the space the postprocessor expects (absolute); `reach` as in encode."""
        if not self.relative:
            if gripper_logit is None:
                return continuous
            return torch.cat([continuous[..., :GRIPPER], self._gripper_value(gripper_logit), continuous[..., GRIPPER:]],
                             dim=-1)
        if ee_pose is None:
            raise ValueError("relative actions need the raw end-effector pose (observation.ee_pose)")
        c = continuous.clamp(-1.0, 1.0)
        pos = ee_pose[..., EE_POSITION] + c[..., 0:3] * (self.position_scale * reach)
        quat = quat_mul(rotvec_to_quat(c[..., 3:6] * (self.rotation_scale * reach)),
                        normalize_quat(ee_pose[..., EE_QUAT]))
        grip = self._gripper_value(gripper_logit) if gripper_logit is not None else (c[..., 6:7] + 1) / 2
        return torch.cat([pos, quat, grip], dim=-1)

    @property
    def _gripper_threshold(self) -> float:
        # Absolute actions reach the policy min-max normalised ([0, 1] -> [-1, 1]); relative ones raw.
        return 0.5 if self.relative else 0.0

    def _gripper_value(self, logit: Tensor) -> Tensor:
        closed = (logit > 0).to(logit.dtype)
        return closed if self.relative else closed * 2 - 1
