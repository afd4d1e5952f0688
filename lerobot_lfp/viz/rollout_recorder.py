"""`RolloutRecorder`: log a policy's rollouts on the playground into a rerun recording, step by step.

Any loop that steps a `PlaygroundEnv` can use it (`lerobot-lfp viz rollout` does; an evaluation loop can too):

    recorder = RolloutRecorder(rec)                      # rec: a rerun.RecordingStream (see rerun_sinks)
    recorder.start_episode(obs, task=env.current_task)  # the reset observation: goal images, goal markers
    for each step:                                       # after env.step(action) -> obs, info
        recorder.log_step(action, obs, info, plan=getattr(policy, "last_plan", None))
    recorder.end_episode(success)

Timelines: `step` (the observation index within the episode; an action is logged at the step it was chosen
from), `frame` (across episodes) and `episode`. Entities: `camera/<name>` and `goal/<name>` images, the 3D
scene (`scene_3d`), `action` (8 series), for lmp `plan/z`, `plan/proposal_mean`, `plan/proposal_std` at each
re-plan, and `events/success` / `events/oracle` text logs: success, and every task oracle that turns true
relative to the episode's start (all 18 are checked, as `tasks.achieved_tasks` does).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

import numpy as np

from lerobot_lfp.envs.controller import ACTION_NAMES
from lerobot_lfp.envs.scene import STATE_DIM, Scene
from lerobot_lfp.envs.tasks import snapshot
from lerobot_lfp.viz.oracle_events import OracleEventTracker
from lerobot_lfp.viz.scene_3d import ScenePoseLogger, log_scene_geometry
from lerobot_lfp.viz.state_scene import set_scene_from_state


def log_images(rec, prefix: str, images: dict[str, np.ndarray]) -> None:
    """HxWx3 uint8 images under `<prefix>/<name>`."""
    import rerun as rr

    for name, image in images.items():
        image = np.asarray(image)
        if image.ndim != 3 or image.shape[-1] != 3 or image.dtype != np.uint8:
            raise ValueError(f"image {prefix}/{name} has shape {image.shape} and dtype {image.dtype}; "
                             "expected HxWx3 uint8")
        rec.log(f"{prefix}/{name}", rr.Image(image))


def log_action(rec, action: np.ndarray) -> None:
    import rerun as rr

    action = np.asarray(action, dtype=np.float64).reshape(-1)
    if action.shape != (len(ACTION_NAMES),):
        raise ValueError(f"action has shape {action.shape}, expected ({len(ACTION_NAMES)},)")
    rec.log("action", rr.Scalars(action))


def log_plan(rec, plan: dict[str, Any]) -> None:
    """The sampled latent plan and the proposal's mean and std (first batch row)."""
    import rerun as rr

    for key, entity in (("z", "plan/z"), ("mean", "plan/proposal_mean"), ("std", "plan/proposal_std")):
        value = plan[key]
        value = value.detach().cpu().numpy() if hasattr(value, "detach") else np.asarray(value)
        rec.log(entity, rr.Scalars(np.asarray(value, dtype=np.float64).reshape(-1, value.shape[-1])[0]))


def declare_series(rec) -> None:
    """Name the action series once (static), so the plot legend reads x, y, z, qw.. gripper."""
    import rerun as rr

    rec.log("action", rr.SeriesLines(names=list(ACTION_NAMES)), static=True)


class RolloutRecorder:
    """Logs rollouts of the playground env; `scene` is the env's own (else one is rebuilt from each state)."""

    def __init__(self, rec, scene: Scene | None = None) -> None:
        self.rec = rec
        self.own_scene = scene is None
        self.scene = Scene() if scene is None else scene
        self.poses = ScenePoseLogger(self.scene)
        self.frame = 0
        self.episode = -1
        self.step = 0
        self.events: OracleEventTracker | None = None
        self._last_plan: dict | None = None
        self._task, self._replans = "", 0
        self.summaries: list[dict] = []  # one per finished episode: task, steps, success, replans
        log_scene_geometry(rec, self.scene)
        declare_series(rec)

    # ----- timeline --------------------------------------------------------------------------------
    def _at(self, step: int) -> None:
        self.rec.set_time("episode", sequence=self.episode)
        self.rec.set_time("step", sequence=step)
        self.rec.set_time("frame", sequence=self.frame + step)

    # ----- API -------------------------------------------------------------------------------------
    def start_episode(self, observation: dict, task: str = "") -> None:
        """Log the reset observation (step 0) and the episode's goal."""
        import rerun as rr

        if self.events is not None:
            self.frame += self.step + 1
        self.episode += 1
        self.step = 0
        self.poses.reset()
        self._last_plan = None
        self._task, self._replans = task, 0
        self._at(0)
        self.rec.log("events/episode", rr.TextLog(f"episode {self.episode} starts: task {task or '?'}",
                                                  level="INFO"))
        pixels = observation.get("pixels", {})
        log_images(self.rec, "goal", {k[len("goal_"):]: v for k, v in pixels.items() if k.startswith("goal_")})
        goal = observation.get("robot_state", {}).get("goal_state")
        if goal is not None:
            goal = np.asarray(goal, dtype=np.float32).reshape(-1)
            self.rec.log("world/goal", rr.Points3D([goal[:3], goal[15:18]], radii=[0.012, 0.02],
                                                   colors=[[0, 220, 120], [0, 120, 220]],
                                                   labels=["goal ee", "goal block"]))
        self._log_observation(observation)
        self.events = OracleEventTracker(window=None)
        self.events.update(snapshot(self.scene))

    def log_step(self, action: np.ndarray, observation: dict, info: dict | None = None,
                 plan: dict | None = None) -> None:
        """One env step: `action` was chosen at the current step, `observation`/`info` are what env.step returned."""
        import rerun as rr

        if self.events is None:
            raise RuntimeError("call start_episode(reset observation) before log_step")
        self._at(self.step)
        log_action(self.rec, action)
        if plan is not None and plan is not self._last_plan:
            log_plan(self.rec, plan)
            self._last_plan = plan
            self._replans += 1
        self.step += 1
        self._at(self.step)
        self._log_observation(observation)
        for task in self.events.update(snapshot(self.scene)):
            self.rec.log("events/oracle", rr.TextLog(f"oracle: {task}", level="INFO"))
        if info and bool(info.get("is_success", False)):
            self.rec.log("events/success", rr.TextLog(f"success: {info.get('task', '')}", level="INFO"))

    def end_episode(self, success: bool) -> None:
        import rerun as rr

        self._at(self.step)
        self.rec.log("events/episode", rr.TextLog(f"episode {self.episode} ends after {self.step} steps: "
                                                  f"{'success' if success else 'failure'}",
                                                  level="INFO" if success else "WARN"))
        self.summaries.append({"task": self._task, "steps": self.step, "success": bool(success),
                               "replans": self._replans})

    # ----- helpers ---------------------------------------------------------------------------------
    def _log_observation(self, observation: dict) -> None:
        state = np.asarray(observation["agent_pos"], dtype=np.float32).reshape(-1)
        if state.shape != (STATE_DIM,):
            raise ValueError(f"agent_pos has shape {state.shape}, expected ({STATE_DIM},)")
        if self.own_scene:
            set_scene_from_state(self.scene, state)
        pixels = observation.get("pixels", {})
        log_images(self.rec, "camera", {k: v for k, v in pixels.items() if not k.startswith("goal_")})
        self.poses.log(self.rec, state)


@contextlib.contextmanager
def recording_to(path: str | None, application: str) -> Iterator[RolloutRecorder | None]:
    """A recorder saving into the .rrd file `path`, closed (flushed) at the end; None without a path."""
    if not path:
        yield None
        return
    from lerobot_lfp.viz.rerun_sinks import close_recording, open_recording

    rec = open_recording(application, save=path)
    try:
        yield RolloutRecorder(rec)
    finally:
        close_recording(rec)
