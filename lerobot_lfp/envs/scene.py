"""The play desk's MuJoCo model: named handles, the state vector, buttons that toggle lights.

Everything that knows MJCF names lives here, so the controller, the oracles, the expert and the
gymnasium env speak in terms of "block pose" or "drawer opening" rather than qpos addresses.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources

import mujoco
import numpy as np

ARM_JOINTS = tuple(f"joint{i}" for i in range(1, 8))
FINGER_JOINTS = ("finger_left", "finger_right")
BUTTONS = ("red", "green", "blue")
FINGER_MAX = 0.04  # metres of travel of each finger (opening = 2 x this)

# A button counts as pressed below PRESS_DEPTH and as released above RELEASE_DEPTH (hysteresis, so one
# press toggles its light exactly once).
PRESS_DEPTH = -0.008
RELEASE_DEPTH = -0.004

LAMP_ON = {"red": (1.0, 0.1, 0.1, 1.0), "green": (0.1, 1.0, 0.2, 1.0), "blue": (0.2, 0.4, 1.0, 1.0)}
LAMP_OFF = (0.12, 0.12, 0.12, 1.0)

# Names of the entries of observation.state, in order.
STATE_NAMES: tuple[str, ...] = (
    "ee_x", "ee_y", "ee_z", "ee_qw", "ee_qx", "ee_qy", "ee_qz", "gripper_width",
    *(f"{j}_pos" for j in ARM_JOINTS),
    "block_x", "block_y", "block_z", "block_qw", "block_qx", "block_qy", "block_qz",
    "door", "drawer",
    *(f"button_{b}" for b in BUTTONS),
    *(f"light_{b}" for b in BUTTONS),
)  # fmt: skip
STATE_DIM = len(STATE_NAMES)
STATE_INDEX = {name: i for i, name in enumerate(STATE_NAMES)}


def model_path() -> str:
    """Path of the MJCF shipped inside the package."""
    return str(resources.files("lerobot_lfp.envs") / "assets" / "playground.xml")


# The gripper pointing straight down with yaw 0; gripper quaternions are signed to lie in its hemisphere.
TOP_DOWN_QUAT = np.array([0.0, 1.0, 0.0, 0.0])
IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])


def canonical_quat(q: np.ndarray, reference: np.ndarray = IDENTITY_QUAT) -> np.ndarray:
    """Unit quaternion on the same side as `reference` (q and -q are one rotation; one sign keeps data
    continuous: the gripper's quaternions are signed against TOP_DOWN_QUAT, since it never points up)."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q)
    return -q if float(q @ reference) < 0 else q


def top_down_quat(yaw: float) -> np.ndarray:
    """Gripper pointing down (-z), rotated by `yaw` about the world z axis."""
    return np.array([0.0, np.cos(yaw / 2), np.sin(yaw / 2), 0.0])


@dataclass
class SceneState:
    """Everything needed to put the scene back exactly: physics plus the lights' latch logic."""

    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    lights: np.ndarray
    pressed: np.ndarray
    joint_command: np.ndarray = field(default_factory=lambda: np.zeros(7))


class Scene:
    """One model + data pair with named views into it."""

    def __init__(self) -> None:
        self.model = mujoco.MjModel.from_xml_path(model_path())
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.arm_qpos = np.array([m.joint(j).qposadr[0] for j in ARM_JOINTS])
        self.arm_dof = np.array([m.joint(j).dofadr[0] for j in ARM_JOINTS])
        self.arm_ctrl = np.array([m.actuator(j).id for j in ARM_JOINTS])
        self.finger_qpos = np.array([m.joint(j).qposadr[0] for j in FINGER_JOINTS])
        self.finger_ctrl = np.array([m.actuator(j).id for j in FINGER_JOINTS])
        self.joint_low = m.jnt_range[[m.joint(j).id for j in ARM_JOINTS], 0].copy()
        self.joint_high = m.jnt_range[[m.joint(j).id for j in ARM_JOINTS], 1].copy()
        self.door_qpos = m.joint("door").qposadr[0]
        self.drawer_qpos = m.joint("drawer").qposadr[0]
        self.door_range = tuple(m.joint("door").range)
        self.drawer_range = tuple(m.joint("drawer").range)
        self.button_qpos = np.array([m.joint(f"button_{b}").qposadr[0] for b in BUTTONS])
        self.block_qpos = m.joint("block").qposadr[0]
        self.block_qvel = m.joint("block").dofadr[0]
        self.block_body = m.body("block").id
        self.block_geom = m.geom("block").id
        self.block_half = m.geom_size[self.block_geom].copy()
        self.tcp_site = m.site("tcp").id
        self.lamp_geoms = np.array([m.geom(f"lamp_{b}").id for b in BUTTONS])
        self.finger_geoms = frozenset(m.geom(g).id for g in ("left_pad", "right_pad"))
        arm_bodies = {m.body(n).id for n in ("link0", "hand", "left_finger", "right_finger")}
        arm_bodies |= {m.body(f"link{i}").id for i in range(1, 8)}
        self.arm_geoms = frozenset(g for g in range(m.ngeom) if m.geom_bodyid[g] in arm_bodies)
        shelf = m.site("shelf_region").id
        self.shelf_center = m.site_pos[shelf].copy()
        self.shelf_half = m.site_size[shelf].copy()
        self.shelf_floor_z = float(m.geom("shelf_floor").pos[2] + m.geom("shelf_floor").size[2])
        self.door_handle_geom = m.geom("door_handle").id
        self.drawer_handle_geom = m.geom("drawer_handle").id
        self.drawer_floor_geom = m.geom("drawer_bottom").id
        desk = m.geom("desk_top")
        self.desk_front_x = float(desk.pos[0] - desk.size[0])
        self.home_qpos = m.key("home").qpos.copy()
        self.lights = np.zeros(3)
        self.pressed = np.zeros(3)
        self.joint_command = self.data.qpos[self.arm_qpos].copy()

    # ----- state ---------------------------------------------------------------------------------
    def get_state(self) -> SceneState:
        d = self.data
        return SceneState(d.qpos.copy(), d.qvel.copy(), d.ctrl.copy(), self.lights.copy(),
                          self.pressed.copy(), self.joint_command.copy())

    def set_state(self, state: SceneState) -> None:
        d = self.data
        d.qpos[:] = state.qpos
        d.qvel[:] = state.qvel
        d.ctrl[:] = state.ctrl
        d.act[:] = 0
        self.lights[:] = state.lights
        self.pressed[:] = state.pressed
        self.joint_command[:] = state.joint_command
        self.apply_lamp_colors()
        mujoco.mj_forward(self.model, d)

    def observation_state(self) -> np.ndarray:
        """The `observation.state` vector (see STATE_NAMES)."""
        d = self.data
        q = d.qpos
        ee_quat = np.empty(4)
        mujoco.mju_mat2Quat(ee_quat, d.site_xmat[self.tcp_site])
        b = self.block_qpos
        return np.concatenate([
            d.site_xpos[self.tcp_site], canonical_quat(ee_quat, TOP_DOWN_QUAT), [q[self.finger_qpos].sum()],
            q[self.arm_qpos], q[b:b + 3], canonical_quat(q[b + 3:b + 7]),
            [q[self.door_qpos], q[self.drawer_qpos]], q[self.button_qpos], self.lights,
        ]).astype(np.float32)  # fmt: skip

    # ----- objects -------------------------------------------------------------------------------
    @property
    def tcp_pos(self) -> np.ndarray:
        return self.data.site_xpos[self.tcp_site].copy()

    @property
    def tcp_mat(self) -> np.ndarray:
        return self.data.site_xmat[self.tcp_site].reshape(3, 3).copy()

    @property
    def block_pos(self) -> np.ndarray:
        return self.data.qpos[self.block_qpos:self.block_qpos + 3].copy()

    @property
    def block_quat(self) -> np.ndarray:
        return self.data.qpos[self.block_qpos + 3:self.block_qpos + 7].copy()

    @property
    def door(self) -> float:
        return float(self.data.qpos[self.door_qpos])

    @property
    def drawer(self) -> float:
        return float(self.data.qpos[self.drawer_qpos])

    def drawer_opening_region(self, margin: float = 0.045) -> tuple[np.ndarray, np.ndarray, float]:
        """(xy low, xy high, floor z) of the part of the drawer's inside that is out from under the desk."""
        m = self.model
        floor = self.data.geom_xpos[self.drawer_floor_geom]
        half = m.geom_size[self.drawer_floor_geom]
        lo = np.array([floor[0] - half[0] + margin, floor[1] - half[1] + margin])
        hi = np.array([self.desk_front_x - margin, floor[1] + half[1] - margin])
        return lo, hi, float(floor[2] + half[2])

    def block_in_drawer(self) -> bool:
        b = self.block_pos
        lo, hi, floor = self.drawer_opening_region(margin=0.0)
        inside_y = lo[1] <= b[1] <= hi[1]
        return bool(inside_y and b[2] < floor + 0.05 and b[0] < self.desk_front_x + 0.25)

    def geom_pos(self, geom_id: int) -> np.ndarray:
        return self.data.geom_xpos[geom_id].copy()

    def block_contacts(self) -> set[int]:
        """Geoms touching the block right now."""
        d = self.data
        if d.ncon == 0:
            return set()
        pairs = d.contact.geom[: d.ncon]
        b = self.block_geom
        other = np.concatenate([pairs[pairs[:, 0] == b, 1], pairs[pairs[:, 1] == b, 0]])
        return set(other.tolist())

    # ----- buttons and lights --------------------------------------------------------------------
    def update_lights(self) -> None:
        """Toggle a light on each new press of its button (called once per control step)."""
        depth = self.data.qpos[self.button_qpos]
        newly = (depth < PRESS_DEPTH) & (self.pressed == 0)
        released = depth > RELEASE_DEPTH
        if newly.any():
            self.lights[newly] = 1.0 - self.lights[newly]
            self.apply_lamp_colors()
        self.pressed[newly] = 1.0
        self.pressed[released] = 0.0

    def apply_lamp_colors(self) -> None:
        for i, name in enumerate(BUTTONS):
            self.model.geom_rgba[self.lamp_geoms[i]] = LAMP_ON[name] if self.lights[i] else LAMP_OFF
