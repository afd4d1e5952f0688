"""`lerobot-lfp collect {play,demos,random}`: generate episodes in worker processes, write them durably.

Each episode is a pure function of its spec (kind, index, seed), so a resumed collection makes the
same episodes a straight run would; workers simulate (and render) in parallel, the main process
writes in episode order with `EpisodeWriter`, which keeps every completed episode on disk.
"""

from __future__ import annotations

import faulthandler
import math
import multiprocessing as mp
import os
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_lfp.envs.controller import ACTION_DIM, ACTION_NAMES, CONTROL_HZ
from lerobot_lfp.envs.scene import STATE_DIM, STATE_NAMES
from lerobot_lfp.process_lifetime import die_with_parent

FPS = CONTROL_HZ
PLAY_TASK = "play"
RANDOM_TASK = "random"


@dataclass(frozen=True)
class EpisodeSpec:
    kind: str  # "play", "demo" or "random"
    index: int
    seed: int
    frames: int = 0  # play / random length
    task: str = ""  # demo task
    attempts: int = 10  # demo: scenes tried (fresh seeds) before the expert counts as failed
    cameras: tuple[str, ...] = ()
    image_size: int = 128
    noise: float = 0.0  # play: std (m) of the slow offset added to the executed hand position (ExecutionNoise)
    noise_moving: float | None = None  # play: ExecutionNoise's `moving` (the offset only while the command moves)
    noise_clear: float | None = None  # play: ExecutionNoise's `clear` (the offset fades near the block and handles)


def dataset_features(cameras: tuple[str, ...], image_size: int) -> dict:
    """LeRobot feature dict of the playground's datasets."""
    features = {
        "observation.state": {"dtype": "float32", "shape": (STATE_DIM,), "names": list(STATE_NAMES)},
        "action": {"dtype": "float32", "shape": (ACTION_DIM,), "names": list(ACTION_NAMES)},
    }
    for cam in cameras:
        features[f"observation.images.{cam}"] = {
            "dtype": "video",
            "shape": (image_size, image_size, 3),
            "names": ["height", "width", "channels"],
        }
    return features


class _Recorder:
    """Collects (observation, action) pairs: the observation before each action, LeRobot's convention."""

    def __init__(self, spec: EpisodeSpec) -> None:
        from lerobot_lfp.envs.controller import EndEffectorController
        from lerobot_lfp.envs.scene import Scene

        self.scene = Scene()
        self.controller = EndEffectorController(self.scene)
        self.cameras = spec.cameras
        self.renderer = None
        if spec.cameras:
            import mujoco

            self.renderer = mujoco.Renderer(self.scene.model, spec.image_size, spec.image_size)
        self.states: list[np.ndarray] = []
        self.actions: list[np.ndarray] = []
        self.images: dict[str, list[np.ndarray]] = {c: [] for c in spec.cameras}

    def step(self, action: np.ndarray, executed: np.ndarray | None = None) -> None:
        """Record `action` for the current observation and step the robot with `executed` (default: the same)."""
        self.states.append(self.scene.observation_state())
        for cam in self.cameras:
            self.renderer.update_scene(self.scene.data, cam)
            self.images[cam].append(self.renderer.render().copy())
        self.actions.append(np.asarray(action, dtype=np.float32))
        self.controller.step(action if executed is None else executed)

    def episode(self) -> dict[str, np.ndarray]:
        out = {"observation.state": np.stack(self.states), "action": np.stack(self.actions)}
        for cam, frames in self.images.items():
            out[f"observation.images.{cam}"] = np.stack(frames)
        if self.renderer is not None:
            self.renderer.close()
        return out


def make_episode(spec: EpisodeSpec) -> tuple[EpisodeSpec, dict[str, np.ndarray] | None, str]:
    """Simulate one episode; returns (spec, frames or None if the expert failed, task string)."""
    from lerobot_lfp.envs.initial_state import apply_scene, sample_scene

    rec = _Recorder(spec)
    rng = np.random.default_rng(spec.seed)
    if spec.kind == "play":
        from lerobot_lfp.envs.play_agent import PlayAgent

        apply_scene(rec.scene, rec.controller, sample_scene(rng), rng)
        rec.controller.reset()
        actions = PlayAgent(rec.scene, rec.controller, rng).actions()
        noise = (ExecutionNoise(spec.noise, np.random.default_rng([spec.seed, 1]), moving=spec.noise_moving,
                                clear=spec.noise_clear) if spec.noise > 0 else None)
        for _ in range(spec.frames):
            action = next(actions)
            if noise is None:
                rec.step(action)
            else:
                rec.step(action, noise.perturb(action, contact_points(rec.scene) if noise.clear else None))
        return spec, rec.episode(), PLAY_TASK
    if spec.kind == "random":
        apply_scene(rec.scene, rec.controller, sample_scene(rng), rng)
        rec.controller.reset()
        for action in random_actions(rec.scene, rng, spec.frames):
            rec.step(action)
        return spec, rec.episode(), RANDOM_TASK
    if spec.kind == "demo":
        return spec, _demo(rec, spec, rng), spec.task
    raise ValueError(f"unknown episode kind {spec.kind!r}; expected 'play', 'demo' or 'random'")


class ExecutionNoise:
    """A slowly drifting offset on the executed hand position (an Ornstein-Uhlenbeck process, stationary std `std`
    metres, time constant `tau` seconds): the operator's commands are recorded as the actions, the robot executes them
    plus the offset, so play visits states just off the operator's paths and labels each with the operator's command
    from there (noise injected into the supervisor's execution, as in DART, Laskey et al. 2017). Scripted play is
    otherwise too clean: its paths are straight lines that a policy's small errors leave at once.

    `moving` (m per frame, optional): the offset only applies while the commanded hand moves at least this fast,
    fading in and out over a few frames, so the operator's grasps, presses and pulls, which settle first, happen where
    the operator meant them to.

    `clear` (m, optional): the offset fades out linearly as the command comes within 2 x `clear` of a contact point
    (`perturb`'s `contacts`: the block and the two handles, `contact_points`) and is gone within `clear`, so the
    open-loop operator's grasps and pulls land where it aimed while its approaches (and the buttons) stay noisy."""

    def __init__(self, std: float, rng: np.random.Generator, tau: float = 0.5, moving: float | None = None,
                 clear: float | None = None) -> None:
        if std < 0 or tau <= 0 or (moving is not None and moving < 0) or (clear is not None and clear <= 0):
            raise ValueError(f"execution noise needs std >= 0, tau > 0, moving >= 0 and clear > 0; got std={std}, "
                             f"tau={tau}, moving={moving}, clear={clear}")
        self.std, self.rng, self.decay, self.moving, self.clear = std, rng, 1.0 / (tau * FPS), moving, clear
        self.offset = np.zeros(3)
        self.gain = 0.0 if moving is not None else 1.0
        self._last: np.ndarray | None = None

    def perturb(self, action: np.ndarray, contacts: np.ndarray | None = None) -> np.ndarray:
        """The executed action: `action` with the offset on its position (`contacts`: (k, 3) points, for `clear`)."""
        self.offset += -self.decay * self.offset + self.std * np.sqrt(2 * self.decay) * self.rng.standard_normal(3)
        if self.moving is not None:
            speed = 0.0 if self._last is None else float(np.linalg.norm(action[:3] - self._last))
            self.gain += 0.2 * (float(speed >= self.moving) - self.gain)
            self._last = np.array(action[:3], dtype=np.float64)
        gain = self.gain
        if self.clear is not None:
            if contacts is None:
                raise ValueError("ExecutionNoise with `clear` needs the contact points in perturb(action, contacts)")
            near = float(np.min(np.linalg.norm(np.asarray(contacts) - action[:3], axis=-1)))
            gain *= float(np.clip(near / self.clear - 1.0, 0.0, 1.0))
        out = np.array(action, dtype=np.float32, copy=True)
        out[:3] += (gain * self.offset).astype(np.float32)
        return out


def contact_points(scene) -> np.ndarray:
    """Where the operator's precise contacts are (ExecutionNoise's `clear`): the block and the two handles."""
    return np.stack([scene.block_pos, scene.geom_pos(scene.door_handle_geom), scene.geom_pos(scene.drawer_handle_geom)])


def _demo(rec: _Recorder, spec: EpisodeSpec, rng: np.random.Generator) -> dict[str, np.ndarray] | None:
    from lerobot_lfp.envs.expert import WaypointFollower, expert_plan
    from lerobot_lfp.envs.initial_state import apply_scene, sample_scene
    from lerobot_lfp.envs.tasks import achieved, snapshot
    from lerobot_lfp.envs.test_cases import EXPERT_MAX_STEPS, current_yaw

    apply_scene(rec.scene, rec.controller, sample_scene(rng, spec.task), rng)
    rec.controller.reset()
    start = snapshot(rec.scene)
    follower = WaypointFollower(expert_plan(spec.task, rec.scene, rng), rec.scene.tcp_pos, current_yaw(rec.scene), 0.0)
    for _ in range(EXPERT_MAX_STEPS):
        rec.step(follower.action(rec.scene))
        if achieved(spec.task, start, snapshot(rec.scene)):
            return rec.episode()
    rec.episode()
    return None


def random_actions(scene, rng: np.random.Generator, frames: int):
    """Random exploration: the commanded pose random-walks through the workspace, the gripper flips."""
    from lerobot_lfp.envs.controller import POSITION_HIGH, POSITION_LOW
    from lerobot_lfp.envs.scene import top_down_quat

    low, high = np.array([0.15, -0.45, 0.0]), np.array([0.70, 0.45, 0.45])
    pos = np.clip(scene.tcp_pos, low, high)
    vel = np.zeros(3)
    yaw, grip = 0.0, 0.0
    for _ in range(frames):
        vel = 0.9 * vel + rng.normal(0, 0.004, 3)
        pos = np.clip(pos + vel, np.maximum(low, POSITION_LOW), np.minimum(high, POSITION_HIGH))
        vel[(pos <= low) | (pos >= high)] *= -1
        yaw = float(np.clip(yaw + rng.normal(0, 0.05), -1.5, 1.5))
        if rng.random() < 0.02:
            grip = 1.0 - grip
        yield np.concatenate([pos, top_down_quat(yaw), [grip]]).astype(np.float32)


# ----- collection ----------------------------------------------------------------------------------
def play_specs(
    minutes: float, seed: int, episode_minutes: float, cameras: tuple[str, ...], image_size: int, kind: str = "play",
    noise: float = 0.0, noise_moving: float | None = None, noise_clear: float | None = None,
) -> list[EpisodeSpec]:
    total = _frames_of("--minutes", minutes)
    per = _frames_of("--episode-minutes", episode_minutes)
    if not math.isfinite(noise):
        raise ValueError(f"--noise must be a finite number (m), got {noise}")
    if noise < 0 or (noise > 0 and kind != "play"):
        raise ValueError(f"--noise must be >= 0 and is for play only; got {noise} for {kind!r}")
    n = math.ceil(total / per)
    return [
        EpisodeSpec(
            kind, i, seed * 100_003 + i, frames=min(per, total - i * per), cameras=cameras, image_size=image_size,
            noise=noise, noise_moving=noise_moving, noise_clear=noise_clear,
        )
        for i in range(n)
    ]


def _frames_of(flag: str, minutes: float) -> int:
    """`minutes` as a whole number of frames at FPS, at least one; inf, nan and lengths under one frame are
    refused naming the flag (they would make no episode, or never end)."""
    if not math.isfinite(minutes) or minutes <= 0:
        raise ValueError(f"{flag} must be > 0 and finite, got {minutes}")
    frames = int(round(minutes * 60 * FPS))
    if frames < 1:
        raise ValueError(f"{flag} {minutes} is shorter than one frame (1/{FPS} s = {1 / (60 * FPS):.2g} minutes)")
    return frames


def demo_specs(
    tasks: list[str], per_task: int, seed: int, cameras: tuple[str, ...], image_size: int
) -> list[EpisodeSpec]:
    """Demo specs, task-major; each demo has a few seeds to try in case the expert fails one."""
    from lerobot_lfp.envs.test_cases import case_seed

    if per_task <= 0:
        raise ValueError(f"--per-task must be > 0, got {per_task}")
    specs = []
    for task in tasks:
        for k in range(per_task):
            base = case_seed(task, k, "train") + 1_000_000 * seed
            specs.append(EpisodeSpec("demo", len(specs), base, task=task, cameras=cameras, image_size=image_size))
    return specs


def _make_demo_with_retries(spec: EpisodeSpec):
    """A demo that succeeded; the expert fails about 1 scene in 20 on its worst task, so try fresh seeds."""
    for attempt in range(spec.attempts):
        trial = EpisodeSpec(
            spec.kind,
            spec.index,
            spec.seed + 7919 * attempt,
            task=spec.task,
            cameras=spec.cameras,
            image_size=spec.image_size,
        )
        _, frames, task = make_episode(trial)
        if frames is not None:
            return spec, frames, task
    raise RuntimeError(f"the expert failed {spec.attempts} scenes in a row for {spec.task} demo {spec.index}")


def _run_spec(spec: EpisodeSpec):
    return _make_demo_with_retries(spec) if spec.kind == "demo" else make_episode(spec)


def collect(
    specs: list[EpisodeSpec],
    root: str | Path,
    repo_id: str,
    *,
    resume: bool = False,
    workers: int = 2,
    card: dict | None = None,
    progress: bool = True,
    identity: dict | None = None,
) -> dict:
    """Generate `specs` (skipping those already on disk when resuming) and write them to `root`.

    `identity`: what makes the episodes (kind, seed, episode length: `collection_identity`); a resumed dataset must
    have been collected with the same, else the new episodes would silently differ from the old."""
    from lerobot_lfp.data.cards import write_dataset_card
    from lerobot_lfp.data.collection_identity import claim_identity, release_identity
    from lerobot_lfp.data.episode_writer import EpisodeWriter

    if not specs:
        raise ValueError("nothing to collect: the collection has no episodes")
    cameras = specs[0].cameras
    image_size = specs[0].image_size
    features = dataset_features(cameras, image_size)
    with EpisodeWriter(root, repo_id, FPS, features, use_videos=bool(cameras), resume=resume) as writer:
        if identity is not None:  # under the writer's lock: another collection cannot claim the root meanwhile
            claim_identity(root, identity, writer.num_episodes)
        try:
            summary = _write_all(writer, specs, root, resume, workers, progress)
        finally:
            if identity is not None and writer.num_episodes == 0:
                release_identity(root)  # a dataset that got no episode is removed whole by the writer
        if card is not None and writer.num_episodes:  # under the lock too: the last writer's card is its data's
            write_dataset_card(root, repo_id, {**card, **summary, "cameras": list(cameras), "image_size": image_size})
    return summary


def _write_all(writer, specs: list[EpisodeSpec], root, resume: bool, workers: int, progress: bool) -> dict:
    """Generate the specs not on disk yet (in worker processes when `workers` > 1) and write them in order."""
    from tqdm import tqdm

    cameras = specs[0].cameras
    done = writer.num_episodes
    todo = [s for s in specs if s.index >= done] if resume else specs
    if resume and done > len(specs):
        raise ValueError(f"{root} already holds {done} episodes, more than the {len(specs)} this collection makes")
    demos = bool(todo) and todo[0].kind == "demo"  # a demo's length is unknown until the expert succeeds
    bar = tqdm(
        total=len(todo) if demos else sum(s.frames for s in todo),
        unit="demo" if demos else "frame",
        disable=not progress,
        smoothing=0.1,
        dynamic_ncols=True,
    )
    # An executor, not multiprocessing.Pool: a worker that dies (killed, or crashed in the renderer) breaks the
    # executor and the collection stops with an error, where Pool.imap waited for its lost episode forever.
    # faulthandler: a worker that crashes prints its Python stack first.
    ctx = mp.get_context("spawn" if cameras else "fork")
    pool = (ProcessPoolExecutor(workers, mp_context=ctx, initializer=_worker_start, initargs=(os.getpid(),))
            if workers > 1 else None)
    try:
        results = pool.map(_run_spec, todo) if pool else map(_run_spec, todo)
        for spec, frames, task in results:
            writer.write_episode(frames, task)
            bar.update(1 if demos else spec.frames)
    except BrokenProcessPool as e:
        raise CollectionStopped(
            f"a collection worker died (killed, e.g. out of memory, or crashed: a crash's stack is printed above) "
            f"with {writer.num_episodes} of {len(specs)} episodes written to {root}; every written episode is "
            f"kept: rerun with --resume to go on from there") from e
    finally:
        bar.close()
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    return {"episodes": writer.num_episodes, "frames": writer.num_frames}


class CollectionStopped(RuntimeError):
    """A worker died; every episode written so far is kept and `--resume` goes on from there. Not a UserError: the
    traceback (and a crashed worker's stack above it) is what tells why."""


def _worker_start(parent: int) -> None:
    """A pool worker's first act: end when the collection's process dies (even by SIGKILL, when nothing in it runs
    to stop the pool; `process_lifetime`), and print the Python stack if it crashes."""
    die_with_parent(parent)
    faulthandler.enable()
