"""The desk in rerun's 3D view: every body's shapes logged once, then each moving body's pose per frame.

Entities: `world/bodies/<body>` (a transform per frame for bodies that move, static for the rest) with its
shapes below it in the body's frame; `world/ee` and `world/ee_trail` (the tool centre and its last seconds);
`world/lamps` (coloured when lit). The desk's articulations and the lights are also plotted as scalars under
`scene/` from the state vector, which is all a dataset has.
"""

from __future__ import annotations

from collections import deque

import mujoco
import numpy as np

from lerobot_lfp.envs.scene import BUTTONS, LAMP_OFF, LAMP_ON, STATE_INDEX, Scene

ARTICULATIONS = ("door", "drawer", *(f"button_{b}" for b in BUTTONS), *(f"light_{b}" for b in BUTTONS))
TRAIL_FRAMES = 90  # 3 s of tool-centre path


def _xyzw(wxyz: np.ndarray) -> np.ndarray:
    return np.asarray([wxyz[1], wxyz[2], wxyz[3], wxyz[0]], dtype=np.float32)


def _rgba(rgba: np.ndarray) -> list[int]:
    return [int(round(255 * c)) for c in rgba]


def _body_entity(scene: Scene, body: int) -> str:
    name = mujoco.mj_id2name(scene.model, mujoco.mjtObj.mjOBJ_BODY, body) or f"body_{body}"
    return f"world/bodies/{name}"


def moving_bodies(scene: Scene) -> list[int]:
    """Bodies not welded to the world (arm, fingers, block, door, drawer, buttons)."""
    m = scene.model
    return [b for b in range(1, m.nbody) if m.body_weldid[b] != 0]


def log_scene_geometry(rec, scene: Scene) -> None:
    """Log every body's shapes once (static), in its own frame; static bodies also get their fixed pose."""
    import rerun as rr

    m, d = scene.model, scene.data
    lamps = set(scene.lamp_geoms.tolist())
    shapes: dict[tuple[int, int], list[int]] = {}
    for g in range(m.ngeom):
        if g in lamps or m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE or m.geom_rgba[g][3] == 0:
            continue
        shapes.setdefault((int(m.geom_bodyid[g]), int(m.geom_type[g])), []).append(g)
    moving = set(moving_bodies(scene))
    for body in range(m.nbody):
        if body and body not in moving:
            rec.log(_body_entity(scene, body), rr.Transform3D(translation=d.xpos[body],
                                                              quaternion=_xyzw(d.xquat[body])), static=True)
    for (body, kind), geoms in shapes.items():
        path = _body_entity(scene, body) if body else "world/bodies/world"
        pos, quat = m.geom_pos[geoms], np.stack([_xyzw(q) for q in m.geom_quat[geoms]])
        size, colors = m.geom_size[geoms], [_rgba(m.geom_rgba[g]) for g in geoms]
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            shape = rr.Boxes3D(centers=pos, half_sizes=size, quaternions=quat, colors=colors, fill_mode="solid")
        elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            shape = rr.Ellipsoids3D(centers=pos, half_sizes=np.repeat(size[:, :1], 3, 1), colors=colors,
                                    fill_mode="solid")
        elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            # rerun's capsule runs from its origin along +z; MuJoCo's is centred with half-length size[1].
            starts = np.stack([p - _rotate(q, [0, 0, s[1]]) for p, q, s in zip(pos, m.geom_quat[geoms], size,
                                                                                 strict=True)])
            shape = rr.Capsules3D(lengths=2 * size[:, 1], radii=size[:, 0], translations=starts, quaternions=quat,
                                  colors=colors)
        elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
            shape = rr.Cylinders3D(lengths=2 * size[:, 1], radii=size[:, 0], centers=pos, quaternions=quat,
                                   colors=colors, fill_mode="solid")
        else:
            continue
        rec.log(f"{path}/{mujoco.mjtGeom(kind).name.removeprefix('mjGEOM_').lower()}", shape, static=True)
    rec.log("world/ee", rr.Points3D([[0.0, 0.0, 0.0]], radii=0.01, colors=[[255, 200, 0]]), static=True)


def _rotate(wxyz: np.ndarray, v) -> np.ndarray:
    out = np.empty(3)
    mujoco.mju_rotVecQuat(out, np.asarray(v, dtype=np.float64), np.asarray(wxyz, dtype=np.float64))
    return out


class ScenePoseLogger:
    """Per-frame poses of the moving bodies, the tool-centre trail, the lamps and the articulation scalars."""

    def __init__(self, scene: Scene, trail_frames: int = TRAIL_FRAMES) -> None:
        self.scene = scene
        self.bodies = [(b, _body_entity(scene, b)) for b in moving_bodies(scene)]
        self.trail: deque[np.ndarray] = deque(maxlen=trail_frames)

    def reset(self) -> None:
        self.trail.clear()

    def log(self, rec, state: np.ndarray) -> None:
        """Log the scene as it is now (`state` is its observation.state, for the scalars)."""
        import rerun as rr

        d = self.scene.data
        for body, path in self.bodies:
            rec.log(path, rr.Transform3D(translation=d.xpos[body], quaternion=_xyzw(d.xquat[body])))
        tcp = self.scene.tcp_pos
        self.trail.append(tcp)
        rec.log("world/ee", rr.Transform3D(translation=tcp))
        rec.log("world/ee_trail", rr.LineStrips3D([np.stack(self.trail)], radii=0.003, colors=[[255, 200, 0]]))
        lamp_pos = d.geom_xpos[self.scene.lamp_geoms]
        colors = [_rgba(np.array(LAMP_ON[b] if self.scene.lights[i] else LAMP_OFF)) for i, b in enumerate(BUTTONS)]
        rec.log("world/lamps", rr.Points3D(lamp_pos, radii=0.02, colors=colors))
        for name in ARTICULATIONS:
            rec.log(f"scene/{name}", rr.Scalars(float(state[STATE_INDEX[name]])))
