"""A still of the desk and an mp4 of the scripted expert doing a few tasks (the README's demo)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def render_desk_and_rollouts(out: str | Path, tasks: list[str], size: int = 384, seed: int = 0) -> list[Path]:
    import imageio.v2 as imageio
    import mujoco

    from lerobot_lfp.envs.playground_env import PlaygroundEnv

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    env = PlaygroundEnv(task="play", cameras=())
    renderer = mujoco.Renderer(env.scene.model, size, size)

    def frame() -> np.ndarray:
        views = []
        for cam in ("static", "gripper"):
            renderer.update_scene(env.scene.data, cam)
            views.append(renderer.render().copy())
        return np.concatenate(views, axis=1)

    env.reset(seed=seed)
    desk = out / "desk.png"
    imageio.imwrite(desk, frame())
    frames = []
    for i, task in enumerate(tasks):
        env.reset(seed=seed + i, options={"task": task})
        for action in env.test_case.expert_actions:
            env.step(action)
            frames.append(frame())
        frames.extend([frames[-1]] * 15)
    video = out / "expert_rollouts.mp4"
    imageio.mimsave(video, frames, fps=30, macro_block_size=1)
    renderer.close()
    env.close()
    return [desk, video]
