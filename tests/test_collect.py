"""`lerobot-lfp collect`: real datasets on disk, loaded offline by LeRobot; kills lose at most one episode."""

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import run_bounded


def _lfp(bin_dir: Path, *args: str) -> list[str]:
    return [str(bin_dir / "lerobot-lfp"), *args]


def _load(root: Path, repo_id: str):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(repo_id, root=root, video_backend="pyav")


def _run(cmd, env, timeout=600):
    return run_bounded(cmd, env, timeout)


def test_a_collection_past_its_timeout_fails_with_the_stacks_of_all_its_processes(tmp_path, bin_dir, subprocess_env):
    """What CI shows if a collection hangs: the parent's and each pool worker's Python stacks, none left running."""
    # 6 min of play with cameras takes about 60 s on an idle machine (1.5 min took 18 s, too close to the timeout); the
    # processes print their stacks one after the other, so the count below holds however their writes would interleave
    cmd = _lfp(bin_dir, "collect", "play", "--minutes", "6", "--episode-minutes", "0.5", "--image-size", "32",
               "--workers", "2", "--no-progress", "--root", str(tmp_path / "slow"))
    with pytest.raises(pytest.fail.Exception, match="ran past 30 s") as failure:
        run_bounded(cmd, subprocess_env, timeout=30)
    message = str(failure.value)
    assert message.count("Fatal Python error: Aborted") >= 3, message[-3000:]  # the collection and its two workers
    assert "spawn_main" in message and "lerobot_lfp/cli.py" in message, message[-3000:]


def _pool_workers(pid: int) -> list[int]:
    """The spawned pool workers among `pid`'s children (Linux /proc); a child gone while read is skipped."""
    workers = []
    for child in (int(c) for t in Path(f"/proc/{pid}/task").iterdir() for c in (t / "children").read_text().split()):
        try:
            if b"spawn_main" in Path(f"/proc/{child}/cmdline").read_bytes():
                workers.append(child)
        except FileNotFoundError:
            pass
    return workers


def test_a_collection_whose_worker_dies_stops_with_an_error_instead_of_waiting(tmp_path, bin_dir, subprocess_env):
    """A pool worker killed mid-episode (the OOM killer, a crash in the renderer) ends the collection with an error
    that names --resume; with multiprocessing.Pool the collection waited for the lost episode forever."""
    cmd = _lfp(bin_dir, "collect", "play", "--minutes", "3", "--episode-minutes", "0.5", "--image-size", "32",
               "--workers", "2", "--no-progress", "--root", str(tmp_path / "broken"))
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=subprocess_env,
                            start_new_session=True)
    try:
        deadline = time.time() + 120
        workers: list[int] = []
        while len(workers) < 2 and time.time() < deadline and proc.poll() is None:
            time.sleep(0.2)
            workers = _pool_workers(proc.pid)
        assert len(workers) == 2, f"the collection never ran two workers (exit {proc.poll()})"
        time.sleep(1.0)  # both inside their first episode (one takes several seconds)
        os.kill(workers[0], signal.SIGKILL)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 1, err[-3000:]
    assert "a collection worker died" in err and "--resume" in err, err[-3000:]
    survivor = Path(f"/proc/{workers[1]}/cmdline")
    assert not survivor.exists() or b"spawn_main" not in survivor.read_bytes(), "the other worker was left running"


def test_play_state_only_dataset(tmp_path, bin_dir, subprocess_env):
    root = tmp_path / "play"
    proc = _run(
        _lfp(
            bin_dir,
            "collect",
            "play",
            "--minutes",
            "0.5",
            "--episode-minutes",
            "0.25",
            "--seed",
            "3",
            "--root",
            str(root),
            "--repo-id",
            "test/play",
            "--no-images",
            "--no-progress",
        ),
        subprocess_env,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    ds = _load(root, "test/play")
    assert ds.fps == 30 and ds.meta.total_episodes == 2 and len(ds) == 900
    item = ds[0]
    assert item["action"].shape == (8,) and item["observation.state"].shape == (30,)
    assert item["task"] == "play"
    card = (root / "README.md").read_text()
    assert "test/play" in card and "observation.state" in card and "900" in card


def test_demos_with_cameras_and_random(tmp_path, bin_dir, subprocess_env):
    demos = tmp_path / "demos"
    quiet_by_default = {k: v for k, v in subprocess_env.items() if k != "SVT_LOG"}  # not set by the user
    proc = _run(
        _lfp(
            bin_dir,
            "collect",
            "demos",
            "--tasks",
            "push_red_button,open_drawer",
            "--per-task",
            "1",
            "--root",
            str(demos),
            "--repo-id",
            "test/demos",
            "--image-size",
            "32",
            "--no-progress",
        ),
        quiet_by_default,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Svt[" not in proc.stderr  # the AV1 encoder's banner, once per video, stays out of the log
    ds = _load(demos, "test/demos")
    assert ds.meta.total_episodes == 2
    tasks = {ds[int(i)]["task"] for i in (0, len(ds) - 1)}
    assert tasks == {"push_red_button", "open_drawer"}
    frame = ds[0]
    assert frame["observation.images.static"].shape == (3, 32, 32)
    assert frame["observation.images.gripper"].shape == (3, 32, 32)

    rand = tmp_path / "random"
    proc = _run(
        _lfp(
            bin_dir,
            "collect",
            "random",
            "--minutes",
            "0.1",
            "--root",
            str(rand),
            "--repo-id",
            "test/rand",
            "--no-images",
            "--no-progress",
        ),
        subprocess_env,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert _load(rand, "test/rand")[0]["task"] == "random"


def test_bad_input_errors(tmp_path, bin_dir, subprocess_env):
    root = tmp_path / "play"
    args = ["collect", "play", "--minutes", "0.05", "--root", str(root), "--no-images", "--no-progress"]
    assert _run(_lfp(bin_dir, *args), subprocess_env).returncode == 0
    again = _run(_lfp(bin_dir, *args), subprocess_env)
    assert again.returncode == 2 and str(root) in again.stderr and "--resume" in again.stderr
    bad_task = _run(
        _lfp(bin_dir, "collect", "demos", "--tasks", "juggle", "--per-task", "1", "--root", str(tmp_path / "d")),
        subprocess_env,
    )
    assert bad_task.returncode == 2 and "unknown task 'juggle'" in bad_task.stderr
    bad_minutes = _run(
        _lfp(bin_dir, "collect", "play", "--minutes", "-1", "--root", str(tmp_path / "m")), subprocess_env
    )
    assert bad_minutes.returncode == 2 and "--minutes must be > 0" in bad_minutes.stderr


def _episodes_on_disk(root: Path) -> int:
    info = root / "meta" / "info.json"
    try:
        return json.loads(info.read_text())["total_episodes"]
    except (FileNotFoundError, json.JSONDecodeError, KeyError):
        return 0


@pytest.mark.slow
def test_killed_collection_keeps_completed_episodes_and_resumes(tmp_path, bin_dir, subprocess_env):
    args = [
        "collect",
        "play",
        "--minutes",
        "1.5",
        "--episode-minutes",
        "0.25",
        "--seed",
        "9",
        "--no-images",
        "--workers",
        "1",
        "--no-progress",
        "--repo-id",
        "test/kill",
    ]
    root = tmp_path / "killed"
    child = subprocess.Popen(
        _lfp(bin_dir, *args, "--root", str(root)),
        env=subprocess_env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 300
    while _episodes_on_disk(root) < 2 and time.time() < deadline and child.poll() is None:
        time.sleep(0.05)
    child.send_signal(signal.SIGKILL)
    child.wait()
    kept = _episodes_on_disk(root)
    assert 2 <= kept < 6, f"kill came too late to test anything ({kept} episodes)"
    ds = _load(root, "test/kill")
    assert ds.meta.total_episodes == kept and len(ds) == kept * 450
    _ = ds[len(ds) - 1]  # the last kept frame is readable

    resumed = _run(_lfp(bin_dir, *args, "--root", str(root), "--resume"), subprocess_env)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    straight_root = tmp_path / "straight"
    straight = _run(_lfp(bin_dir, *args, "--root", str(straight_root)), subprocess_env)
    assert straight.returncode == 0, straight.stderr[-2000:]
    a, b = _load(root, "test/kill"), _load(straight_root, "test/kill")
    assert a.meta.total_episodes == b.meta.total_episodes == 6
    for key in ("observation.state", "action"):
        np.testing.assert_array_equal(np.asarray(a.hf_dataset[key]), np.asarray(b.hf_dataset[key]))


def test_execution_noise_drifts_slowly_at_its_std_and_play_records_the_operator_commands():
    from lerobot_lfp.data.collect import ExecutionNoise, make_episode, play_specs

    noise = ExecutionNoise(0.02, np.random.default_rng(0))
    offsets = np.array([noise.perturb(np.zeros(8))[:3] for _ in range(30_000)])
    assert 0.015 < offsets[1000:].std() < 0.025  # the stationary std it was given
    step = np.abs(np.diff(offsets, axis=0)).mean()
    assert step < 0.5 * offsets.std()  # a drift (white noise of this std would step ~1.1x it per frame)
    gated = ExecutionNoise(0.02, np.random.default_rng(0), moving=0.003)
    still = [gated.perturb(np.zeros(8))[:3] for _ in range(50)]  # a settling operator: executed as commanded
    assert np.abs(still).max() == 0.0
    path = np.zeros((100, 8))
    path[:, 0] = 0.01 * np.arange(100)  # 1 cm a frame: in transit, the offset fades in
    moved = np.array([gated.perturb(a)[:3] - a[:3] for a in path])
    assert np.abs(moved[-50:]).max() > 0.005 and gated.gain > 0.99
    clean, noisy = (make_episode(play_specs(0.2, 5, 0.2, (), 32, noise=n)[0])[1] for n in (0.0, 0.02))

    def lag(ep):  # how far each recorded command is from where the hand got next
        return np.linalg.norm(ep["action"][:-1, :3] - ep["observation.state"][1:, :3], axis=1).mean()

    assert lag(noisy) > 1.5 * lag(clean)  # the robot executed command + offset; the command is what was recorded
    assert np.isin(noisy["action"][:, 7], [0.0, 1.0]).all()  # the gripper is never perturbed
    with pytest.raises(ValueError, match="--noise must be >= 0 and is for play only; got 0.01 for 'random'"):
        play_specs(1, 0, 1, (), 32, kind="random", noise=0.01)
    with pytest.raises(ValueError, match="got -0.1"):
        play_specs(1, 0, 1, (), 32, noise=-0.1)


def test_execution_noise_fades_near_the_contact_points_and_play_uses_the_scene_s():
    from lerobot_lfp.data.collect import ExecutionNoise, contact_points, make_episode, play_specs
    from lerobot_lfp.envs.scene import Scene

    noise = ExecutionNoise(0.02, np.random.default_rng(0), clear=0.05)
    contacts = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    far = np.array([noise.perturb(np.array([0.5, 0, 0, 1, 0, 0, 0, 0]), contacts)[:3] for _ in range(400)])
    assert np.abs(far - [0.5, 0, 0]).max() > 0.01  # 50 cm from both points: the full offset
    near = np.array([noise.perturb(np.array([0.04, 0, 0, 1, 0, 0, 0, 0]), contacts)[:3] for _ in range(50)])
    np.testing.assert_array_equal(near, np.tile([0.04, 0, 0], (50, 1)).astype(np.float32))  # within `clear`: none
    half = noise.perturb(np.array([0.075, 0, 0, 1, 0, 0, 0, 0]), contacts)[:3] - [0.075, 0, 0]
    np.testing.assert_allclose(half, 0.5 * noise.offset, atol=1e-6)  # halfway through the fade: half the offset
    with pytest.raises(ValueError, match="needs the contact points"):
        noise.perturb(np.zeros(8))
    with pytest.raises(ValueError, match="clear=0"):
        ExecutionNoise(0.02, np.random.default_rng(0), clear=0)
    scene = Scene()
    points = contact_points(scene)
    assert points.shape == (3, 3)
    np.testing.assert_allclose(points[0], scene.block_pos)
    spec = play_specs(0.2, 5, 0.2, (), 32, noise=0.02, noise_clear=0.05)[0]
    assert spec.noise_clear == 0.05
    ep = make_episode(spec)[1]
    assert ep["action"].shape[0] == spec.frames
