"""Rerun recordings of rollouts and dataset episodes, read back with rerun's own reader
(`rerun.dataframe.load_recording`): entities, frame counts, lmp re-plans, success and oracle events."""

import socket
import subprocess
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import torch

import lerobot_lfp

lerobot_lfp.register()

from conftest import CAMERA_PLAY_SPECS, save_untrained_policy  # noqa: E402
from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: E402

from lerobot_lfp.cli import main as cli_main  # noqa: E402
from lerobot_lfp.data.collect import play_specs  # noqa: E402
from lerobot_lfp.envs.scene import Scene  # noqa: E402
from lerobot_lfp.viz.state_scene import set_scene_from_state  # noqa: E402

TINY = dict(state_hidden_dims=[32], state_embedding_dim=16, rnn_hidden_dim=32, rnn_layers=1, num_mixtures=3,
            device="cpu", replan_every=16)
REPO = Path(__file__).resolve().parents[1]
PLAY_SPECS = play_specs(**CAMERA_PLAY_SPECS)


@pytest.fixture(scope="module")
def play_root(camera_play):
    """The shared quarter minute of play with the static camera (conftest's camera_play, made from PLAY_SPECS)."""
    return camera_play


@pytest.fixture(scope="module")
def checkpoints(play_root, tmp_path_factory):
    """Untrained lmp checkpoints (random weights + processors), state-only and with the static camera."""
    base = tmp_path_factory.mktemp("ckpt")
    torch.manual_seed(0)
    return {name: save_untrained_policy("lmp", play_root, "t/play", base / name, **TINY, image_keys=keys)
            for name, keys in (("state", []), ("pixels", None))}


def _rows(recording, index: str, entity: str) -> int:
    return recording.view(index=index, contents=entity).select().read_all().num_rows


def _texts(recording, index: str, entity: str) -> list[tuple[int, str]]:
    table = recording.view(index=index, contents=entity).select().read_all().to_pydict()
    return [(int(t), txt[0]) for t, txt in zip(table[index], table[f"{entity}:TextLog:text"], strict=True)]


def _image_shape(recording, index: str, entity: str) -> tuple:
    table = recording.view(index=index, contents=entity).select().read_all().to_pydict()
    fmt = table[f"{entity}:Image:format"][0][0]
    return fmt["height"], fmt["width"]


def _load(path):
    import rerun.dataframe as rdf

    return rdf.load_recording(str(path))


def _entities(recording) -> set[str]:
    return {c.entity_path for c in recording.schema().component_columns()}


@pytest.mark.parametrize("kind,camera_size", [("state", 64), ("pixels", 32)])
def test_viz_rollout_records_cameras_scene_actions_and_plans(kind, camera_size, checkpoints, tmp_path, capsys):
    out = tmp_path / "rollout.rrd"
    rc = cli_main(["viz", "rollout", f"--policy.path={checkpoints[kind]}", "--task", "open_drawer", "--seed", "1",
                   "--max-steps", "40", "--render-size", "64", "--save", str(out)])
    assert rc == 0, capsys.readouterr().err
    assert "open_drawer seed 1: failure after 40 steps, 3 re-plans" in capsys.readouterr().out
    rec = _load(out)
    entities = _entities(rec)
    for e in ("/camera/static", "/goal/static", "/action", "/plan/z", "/plan/proposal_mean", "/plan/proposal_std",
              "/world/bodies/block/box", "/world/bodies/drawer", "/world/bodies/link7/capsule", "/world/ee_trail",
              "/scene/drawer", "/scene/light_red", "/world/goal"):
        assert e in entities, e
    assert _rows(rec, "step", "/camera/static") == 41  # the reset observation + one per step
    assert _rows(rec, "step", "/action") == 40
    assert _rows(rec, "step", "/world/bodies/drawer") == 41
    assert _rows(rec, "step", "/plan/z") == 3  # replan_every=16: steps 0, 16, 32
    assert _image_shape(rec, "step", "/camera/static") == (camera_size, camera_size)  # the policy's camera or the
    assert _image_shape(rec, "step", "/goal/static") == (camera_size, camera_size)  # human view of a state policy


@pytest.mark.parametrize("args,message", [
    (["--task", "play"], "task 'play' has no goal to reach; pick one of the 18 tasks or 'all'"),
    (["--task", "juggle"],
     "unknown task 'juggle'; expected one of ['all', 'play', 'chain', 'compound'] or of: grasp_lift"),
    (["--task", "open_drawer", "--max-steps", "0"], "--max-steps must be >= 1, got 0"),
    (["--task", "open_drawer", "--policy.path=/no/policy"], "policy checkpoint '/no/policy' does not exist"),
])
def test_viz_rollout_refuses_bad_input_by_name(args, message, checkpoints, tmp_path, capsys):
    out = tmp_path / "rollout.rrd"
    rc = cli_main(["viz", "rollout", f"--policy.path={checkpoints['state']}", *args, "--save", str(out)])
    assert rc == 2
    assert message in capsys.readouterr().err


def test_recorder_marks_success_and_oracle_events_of_an_expert_rollout(tmp_path):
    """The recorder API as an evaluation loop uses it, on the scripted expert (which succeeds)."""
    import rerun as rr

    from lerobot_lfp.envs.playground_env import PlaygroundEnv
    from lerobot_lfp.viz.rollout_recorder import RolloutRecorder

    env = PlaygroundEnv(task="push_green_button", cameras=("gripper",), image_size=32)
    rec = rr.RecordingStream("test")
    rec.save(str(tmp_path / "expert.rrd"))
    recorder = RolloutRecorder(rec)  # no scene given: rebuilt from each observation's state
    obs, _ = env.reset(seed=2)
    recorder.start_episode(obs, task=env.current_task)
    step = 0
    for action in env.test_case.expert_actions:
        obs, _, terminated, _, info = env.step(action)
        step += 1
        recorder.log_step(action, obs, info)
        if terminated:
            break
    recorder.end_episode(info["is_success"])
    rec.flush()
    rec.disconnect()
    loaded = _load(tmp_path / "expert.rrd")
    assert info["is_success"]
    assert _texts(loaded, "step", "/events/success") == [(step, "success: push_green_button")]
    assert (step, "oracle: push_green_button") in _texts(loaded, "step", "/events/oracle")
    assert _rows(loaded, "step", "/camera/gripper") == step + 1
    assert _rows(loaded, "step", "/goal/gripper") == 1


def test_state_rebuilds_the_scene(play_root):
    ds = LeRobotDataset("t/play", root=play_root, video_backend="pyav")
    scene = Scene()
    for i in (0, 100, 400):
        state = ds[i]["observation.state"].numpy()
        set_scene_from_state(scene, state)
        rebuilt = scene.observation_state()
        np.testing.assert_allclose(rebuilt[7:], state[7:], atol=1e-6)  # joints, block, door, drawer, buttons, lights
        # The recorded tool pose comes from MuJoCo's kinematics at the start of the last physics substep (mj_step
        # computes positions before integrating), so it trails the recorded joints by one 1/360 s substep.
        np.testing.assert_allclose(rebuilt[:7], state[:7], atol=1e-3)
    with pytest.raises(ValueError, match=r"observation.state has shape \(29,\), expected \(30,\)"):
        set_scene_from_state(scene, state[:29])


def _true_events(spec, window: int) -> list[tuple[int, str]]:
    """The oracles run on the simulation itself (not on states read back), as the episode is generated."""
    from lerobot_lfp.envs.controller import EndEffectorController
    from lerobot_lfp.envs.initial_state import apply_scene, sample_scene
    from lerobot_lfp.envs.play_agent import PlayAgent
    from lerobot_lfp.envs.tasks import snapshot
    from lerobot_lfp.viz.oracle_events import OracleEventTracker

    scene = Scene()
    controller = EndEffectorController(scene)
    rng = np.random.default_rng(spec.seed)
    apply_scene(scene, controller, sample_scene(rng), rng)
    controller.reset()
    actions = PlayAgent(scene, controller, rng).actions()
    tracker, events = OracleEventTracker(window), []
    for t in range(spec.frames):
        events += [(t, name) for name in tracker.update(snapshot(scene))]
        controller.step(next(actions))
    return events


def test_viz_dataset_marks_the_oracles_events_of_a_play_stream(play_root, tmp_path, capsys):
    out = tmp_path / "play.rrd"
    assert cli_main(["viz", "dataset", "--root", str(play_root), "--episode", "0", "--save", str(out)]) == 0
    printed = capsys.readouterr().out
    rec = _load(out)
    n = PLAY_SPECS[0].frames
    assert _rows(rec, "frame", "/camera/static") == n
    assert _rows(rec, "frame", "/action") == n
    assert _rows(rec, "frame", "/world/bodies/block") == n
    events = [(t, txt.removeprefix("oracle: ")) for t, txt in _texts(rec, "frame", "/events/oracle")]
    assert events == _true_events(PLAY_SPECS[0], window=90)
    assert events, "this play episode should hold oracle events"
    assert f"{n} frames, {len(events)} oracle events" in printed

    assert cli_main(["viz", "dataset", "--root", str(play_root), "--episode", "5", "--save", str(out)]) == 2
    assert "--episode 5 is out of range: the dataset at" in capsys.readouterr().err
    assert cli_main(["viz", "dataset", "--root", str(tmp_path), "--save", str(out)]) == 2
    assert "is not a LeRobotDataset (no meta/info.json)" in capsys.readouterr().err
    assert cli_main(["viz", "dataset", "--root", str(play_root)]) == 2
    assert "nothing to record to: pass --save FILE.rrd, --spawn or --serve" in capsys.readouterr().err


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_viz_serve_hosts_a_web_viewer(play_root, tmp_path, bin_dir, subprocess_env):
    grpc, web = _free_port(), _free_port()
    out = tmp_path / "served.rrd"
    proc = subprocess.run([str(bin_dir / "python"), "-m", "lerobot_lfp.cli", "viz", "dataset", "--root",
                           str(play_root), "--serve", "--grpc-port", str(grpc), "--web-port", str(web), "--save",
                           str(out)], env={**subprocess_env, "PYTHONPATH": str(REPO)}, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    pid = int(proc.stdout.split("server pid ")[1].split(";")[0])
    try:
        deadline = time.time() + 20
        while True:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=2) as r:
                    assert r.status == 200
                    break
            except OSError:
                assert time.time() < deadline, "the web viewer never answered"
                time.sleep(0.2)
        assert _rows(_load(out), "frame", "/camera/static") == PLAY_SPECS[0].frames
    finally:
        import os
        import signal

        os.killpg(pid, signal.SIGTERM)  # the server's own process group (the rerun script and its binary)
