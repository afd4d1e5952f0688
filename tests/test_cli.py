"""`lerobot-lfp` commands run in process (`lerobot_lfp.cli.main`, what the console script calls): `render`, the demo's
own step, and the errors `reproduce` gives for bad input. (`collect`, `train`, `eval` and `viz` have their own
modules; `goal-classifiers` and `mpc-prior` are in tests/test_mpc.py, next to the mpc they need.)"""

import signal

import imageio.v2 as imageio
import numpy as np
import pytest

from lerobot_lfp.cli import main as cli_main


def test_render_writes_the_desk_and_the_experts_rollouts(tmp_path, capsys):
    """`make demo`'s last step: a still of both cameras side by side, then one video of the scripted expert doing
    each task from its test case, each held for 15 frames at its end."""
    from lerobot_lfp.envs.playground_env import PlaygroundEnv

    tasks = ["push_red_button", "open_drawer"]
    out = tmp_path / "demo"
    assert cli_main(["render", "--out", str(out), "--tasks", ",".join(tasks), "--size", "32", "--seed", "3"]) == 0
    assert capsys.readouterr().out.split() == ["wrote", str(out / "desk.png"), "wrote",
                                              str(out / "expert_rollouts.mp4")]
    desk = imageio.imread(out / "desk.png")
    assert desk.shape == (32, 64, 3) and desk.std() > 0  # static | gripper, each 32 x 32
    env = PlaygroundEnv(task="play", cameras=())
    lengths = []
    for i, task in enumerate(tasks):  # render's own cases: seed + i, in the order given
        env.reset(seed=3 + i, options={"task": task})
        lengths.append(len(env.test_case.expert_actions))
    env.close()
    frames = imageio.mimread(out / "expert_rollouts.mp4", memtest=False)
    assert len(frames) == sum(n + 15 for n in lengths)
    assert frames[0].shape == (32, 64, 3)
    first_end = lengths[0] + 15
    # the held frames repeat the end of the first task; the second task starts from its own case (another scene)
    held = np.stack(frames[lengths[0]:first_end]).astype(int)
    assert np.abs(held - held[0]).max() <= 8  # the same frame (up to the codec)
    assert np.abs(frames[first_end].astype(int) - held[-1]).mean() > 1


def test_render_refuses_an_unknown_task_by_name(tmp_path, capsys):
    assert cli_main(["render", "--out", str(tmp_path / "demo"), "--tasks", "push_red_button,juggle"]) == 2
    err = capsys.readouterr().err
    assert "unknown task 'juggle'" in err and "push_red_button" in err
    assert not (tmp_path / "demo").exists()


@pytest.fixture
def sigterm_kept():
    """`reproduce` installs its own SIGTERM handler: put pytest's back afterwards."""
    before = signal.getsignal(signal.SIGTERM)
    yield
    signal.signal(signal.SIGTERM, before)


def test_reproduce_refuses_bad_input_by_name(tmp_path, capsys, sigterm_kept):
    work, out = tmp_path / "work", tmp_path / "results"
    assert cli_main(["reproduce", "--preset", "huge", "--work", str(work), "--out", str(out)]) == 2
    assert "unknown preset 'huge'; expected one of ['pixels-gpu', 'smoke', 'state']" in capsys.readouterr().err
    assert cli_main(["reproduce", "--preset", "smoke", "--work", str(work), "--out", str(out),
                     "--only", "train_lmp", "train_everything"]) == 2
    err = capsys.readouterr().err
    assert "unknown jobs ['train_everything']" in err and "train_lmp" in err
    assert not list(work.rglob("*.done")) and not out.exists()  # nothing ran
    with pytest.raises(SystemExit, match="give one of them"):
        cli_main(["reproduce", "--preset", "smoke", "--work", str(work), "--only", "train_lmp", "--report-only"])
