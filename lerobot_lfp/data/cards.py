"""Dataset cards rendered from the template in `datasets_cards/`."""

from __future__ import annotations

from pathlib import Path

from lerobot_lfp.envs.scene import STATE_NAMES

TEMPLATE = Path(__file__).resolve().parents[2] / "datasets_cards" / "playground.md"

HOW = {
    "play": "A scripted operator at play: it keeps choosing among the behaviours the desk affords (the 18 tasks, "
    "several buttons in a row, moving the block between desk and shelf, opening and closing what is "
    "closed or open, wandering, pausing), in varied styles (speeds, approach heights and directions, "
    "pauses, sloppy grasps that fumble, retries). One episode is one unsegmented session; the scene "
    'is never reset within it; `task` is "play" for every frame.',
    "demos": "The scripted expert: one episode per successful demonstration of one task, from a random scene "
    "that meets the task's preconditions, ended when the task's oracle fires; `task` is the task name.",
    "random": "Random exploration: the commanded pose random-walks through the workspace and the gripper "
    'toggles at random; `task` is "random".',
}


def write_dataset_card(root: str | Path, repo_id: str, info: dict) -> Path:
    """Render the card into `<root>/README.md` (what the Hub shows for a dataset)."""
    import lerobot
    import mujoco

    import lerobot_lfp

    if not TEMPLATE.exists():
        raise FileNotFoundError(f"dataset card template not found at {TEMPLATE}")
    cameras = info.get("cameras") or []
    size = info.get("image_size", 128)
    text = TEMPLATE.read_text().format(
        repo_id=repo_id,
        kind=info["kind"],
        description=info.get("description", ""),
        version=lerobot_lfp.__version__,
        command=info.get("command", ""),
        model="lerobot_lfp/envs/assets/playground.xml",
        mujoco_version=mujoco.__version__,
        lerobot_version=lerobot.__version__,
        episodes=info["episodes"],
        frames=info["frames"],
        hours=info["frames"] / 30 / 3600,
        fps=30,
        seed=info.get("seed", ""),
        cameras_text=", ".join(cameras) if cameras else "none (state only)",
        how=HOW[info["kind"]],
        state_dim=len(STATE_NAMES),
        state_names=", ".join(f"`{n}`" for n in STATE_NAMES),
        camera_text="".join(f"`observation.images.{c}`: {size}x{size} RGB video (AV1 mp4).\n" for c in cameras),
    )
    path = Path(root) / "README.md"
    path.write_text(text)
    return path
