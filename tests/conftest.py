"""Shared test set-up: offline Hub, headless GL, one thread per process, the repo's own venv binaries, the test
tiers (markers `e2e` and `slow`, see docs/development.md), the suite's deadline, and the datasets the tests share."""

import atexit
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

# One thread per process, this one and every subprocess it starts (they inherit the environment): the suite runs
# two pytest workers (and the study two lanes) on 2 cores, where a process with a thread per core oversubscribes them.
THREAD_CAPS = {name: "1" for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                      "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS")}
os.environ.update(THREAD_CAPS)
os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
# Derived caches (decoded camera frames) go to a folder of this run, never to the user's cache home.
os.environ["LEROBOT_LFP_CACHE"] = tempfile.mkdtemp(prefix="lerobot_lfp_cache_")
atexit.register(shutil.rmtree, os.environ["LEROBOT_LFP_CACHE"], True)

import pytest  # noqa: E402
import torch  # noqa: E402

# The policies under test are tiny: one thread beats two fighting over a shared 2-core machine.
torch.set_num_threads(1)

BIN = Path(sys.executable).parent


def _cache_draccus_docstrings() -> None:
    """Parse each dataclass field's help text once per process: draccus builds the help of every field of every
    registered config class on each `draccus.parse` (LeRobot's TrainPipelineConfig: ~1,400 `inspect.getsource`
    calls, 18-35 s a parse on 2 loaded cores), for help that the tests never print. The text is a pure function
    of the class and the field, so caching it changes nothing but the time (tests/test_configs.py parses 13
    configs)."""
    import functools

    from draccus.wrappers import docstring

    if not hasattr(docstring.get_attribute_docstring, "cache_info"):
        docstring.get_attribute_docstring = functools.cache(docstring.get_attribute_docstring)


_cache_draccus_docstrings()


# ----- tiers and the deadline ----------------------------------------------------------------------------------
# `make test-fast` is `-m "not e2e and not slow"`. A test that asks for `bin_dir` runs the console scripts
# (lerobot-lfp, lerobot-train, lerobot-eval), so it is marked e2e here without a decorator; a test that starts them
# another way carries @pytest.mark.e2e itself.
E2E_FIXTURES = {"bin_dir"}


def pytest_addoption(parser) -> None:
    parser.addoption("--deadline", type=float, default=float(os.environ.get("LFP_TEST_DEADLINE", 0) or 0),
                     metavar="SECONDS", help="fail every test that starts later than SECONDS after the run began, "
                     "with a message that says so (0: none; default $LFP_TEST_DEADLINE)")


def pytest_configure(config) -> None:
    # The run's start, shared with pytest-xdist's workers through the environment they inherit.
    os.environ.setdefault("LFP_TEST_RUN_START", repr(time.time()))


@pytest.hookimpl(hookwrapper=True)
def pytest_collection_modifyitems(config, items):
    """Around pytest's own selection (`-m`, `-k`): the e2e markers go on before it, so `-m "not e2e"` sees them;
    the smoke study's subset is dropped after it, by what `-m` left selected."""
    for item in items:
        if E2E_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.e2e)
    yield
    # The whole smoke study holds every job of its version-sensitive subset: where both are selected, only the
    # whole runs (the subset is for the other LeRobot's suite, `-m "not study_whole"`).
    if any(item.get_closest_marker("study_whole") for item in items):
        subset = [item for item in items if item.get_closest_marker("study_subset")]
        if subset:
            config.hook.pytest_deselected(items=subset)
            items[:] = [item for item in items if not item.get_closest_marker("study_subset")]


def pytest_runtest_setup(item) -> None:
    deadline = item.config.getoption("--deadline")
    if deadline:
        elapsed = time.time() - float(os.environ["LFP_TEST_RUN_START"])
        if elapsed > deadline:
            pytest.fail(f"not run: the suite is past its deadline of {deadline:.0f} s ({elapsed:.0f} s since it "
                        f"began); see the slowest tests (--durations) and docs/development.md for the tiers' "
                        f"budgets", pytrace=False)


@pytest.fixture(scope="session")
def bin_dir() -> Path:
    """Directory of the console scripts (lerobot-lfp, lerobot-eval) of the running interpreter."""
    return BIN


@pytest.fixture(scope="session")
def subprocess_env() -> dict:
    env = dict(os.environ)
    env["HF_HUB_OFFLINE"] = "1"
    env["MUJOCO_GL"] = "egl"
    env.update(THREAD_CAPS)
    env["PATH"] = f"{BIN}{os.pathsep}{env.get('PATH', '')}"
    return env


def _stat(pid: int) -> tuple[str, int] | None:
    """(state, process group) of `pid` from /proc, or None once it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return None
    return fields[0], int(fields[2])


def _group(pgid: int) -> list[int]:
    """The live processes of process group `pgid`, its leader first."""
    members = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            stat = _stat(int(entry.name))
            if stat is not None and stat[1] == pgid and stat[0] != "Z":
                members.append(int(entry.name))
    return sorted(members, key=lambda pid: (pid != pgid, pid))


def _abort_one_by_one(pgid: int, wait: float = 10.0) -> None:
    """SIGABRT to each process of the group in turn, waiting for each to die before the next: faulthandler writes a
    stack in many small writes, so processes aborted together interleave their stacks in the shared stderr pipe
    (CI once counted two "Fatal Python error: Aborted" where three processes had printed)."""
    for pid in _group(pgid):
        try:
            os.kill(pid, signal.SIGABRT)
        except ProcessLookupError:
            continue
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline and (_stat(pid) or ("Z", 0))[0] != "Z":
            time.sleep(0.05)


def run_bounded(cmd: list[str], env: dict, timeout: float) -> subprocess.CompletedProcess:
    """`subprocess.run(cmd, capture_output=True, text=True)` whose timeout holds for everything the command starts.

    The command runs in its own process group. Past `timeout` every Python process in it (collection's pool workers
    too) prints its threads' stacks (faulthandler, on SIGABRT; one process after the other, the command first) and
    the group is killed; the test fails with those stacks. Plain `subprocess.run` kills the child alone, so a hung
    grandchild or a stuck child gave no trace at all: CI once sat in an image collection until its 90 minutes ran
    out."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**env, **THREAD_CAPS, "PYTHONFAULTHANDLER": "1"}, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        # the pipes are read while the processes print their stacks: a full pipe would block a dying process
        output: list[str] = []
        reader = threading.Thread(target=lambda: output.extend(proc.communicate()), daemon=True)
        reader.start()
        _abort_one_by_one(proc.pid)
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        reader.join(timeout=30)
        err = output[1] if output else "(the command's stderr could not be read within 30 s of killing it)"
        pytest.fail(f"{' '.join(cmd)} ran past {timeout} s; its processes' stacks and stderr:\n{err[-40000:]}")
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def built_once(tmp_path_factory, name: str, build: Callable[[Path], None]) -> Path:
    """`name`'s folder, built by `build(folder)` once per test run: under pytest-xdist the first worker to ask
    builds it (the others wait on a file lock) and all of them read the same files. Tests treat it as read-only
    (one that writes into a dataset copies it first)."""
    from filelock import FileLock

    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent  # the workers' basetemps are siblings under the run's
    folder = base / "shared" / name
    folder.parent.mkdir(parents=True, exist_ok=True)
    with FileLock(str(folder) + ".lock"):
        if not (folder.parent / f"{name}.built").exists():
            shutil.rmtree(folder, ignore_errors=True)
            build(folder)
            (folder.parent / f"{name}.built").touch()
    return folder


# ----- the datasets the tests share (session-scoped, built once per run, in process) ------------------------------
# In process rather than through `lerobot-lfp collect` (tests/test_collect.py runs the command): a test that uses
# one stays in the fast tier. Each is a real LeRobotDataset written by lerobot_lfp.data.collect.
def _play(root: Path, repo_id: str, **spec) -> None:
    from lerobot_lfp.data.collect import collect, play_specs

    collect(play_specs(**spec), root, repo_id, workers=1, progress=False)


# `--minutes 1 --episode-minutes 0.3 --seed 1 --no-images`: episodes of 540, 540, 540 and 180 frames
PLAY_ROOT_SPECS = dict(minutes=1, seed=1, episode_minutes=0.3, cameras=(), image_size=32)
# Both cameras at 32 px, two episodes of 180 frames.
IMAGE_ROOT_SPECS = dict(minutes=0.2, seed=2, episode_minutes=0.1, cameras=("static", "gripper"), image_size=32)
# The static camera at 32 px, one episode of 450 frames.
CAMERA_PLAY_SPECS = dict(minutes=0.25, seed=1, episode_minutes=0.25, cameras=("static",), image_size=32)


@pytest.fixture(scope="session")
def play_root(tmp_path_factory) -> Path:
    """One minute of play in four unequal episodes (540, 540, 540, 180 frames), state only, repo id test/play."""
    return built_once(tmp_path_factory, "play", lambda root: _play(root, "test/play", **PLAY_ROOT_SPECS))


@pytest.fixture(scope="session")
def image_root(tmp_path_factory) -> Path:
    """0.2 minutes of play with both cameras at 32 px in two episodes of 180 frames, repo id test/img."""
    return built_once(tmp_path_factory, "play_img", lambda root: _play(root, "test/img", **IMAGE_ROOT_SPECS))


@pytest.fixture(scope="session")
def camera_play(tmp_path_factory) -> Path:
    """A quarter minute of play in one episode of 450 frames with the static camera at 32 px, repo id t/play."""
    return built_once(tmp_path_factory, "camera_play", lambda root: _play(root, "t/play", **CAMERA_PLAY_SPECS))


@pytest.fixture(scope="session")
def small_play(tmp_path_factory) -> Path:
    """Half a minute of state-only play in two episodes of 450 frames, repo id t/play."""
    return built_once(tmp_path_factory, "small_play", lambda root: _play(
        root, "t/play", minutes=0.5, seed=1, episode_minutes=0.25, cameras=(), image_size=32))


@pytest.fixture(scope="session")
def small_demos(tmp_path_factory) -> Path:
    """Two state-only expert demos each of push_red_button and open_drawer, repo id t/demos."""
    from lerobot_lfp.data.collect import collect, demo_specs

    return built_once(tmp_path_factory, "small_demos", lambda root: collect(
        demo_specs(["push_red_button", "open_drawer"], 2, seed=0, cameras=(), image_size=32), root, "t/demos",
        workers=1, progress=False))


def eval_videos(out: Path) -> list[int]:
    """The frame count of each video lerobot-eval wrote under `out` (its `videos/`), in path order. LeRobot's
    rollout keeps an episode's frames up to its first done step, so a video holds one frame per step the policy
    acted: `episode_length` frames for an episode that ran to the env's time limit, fewer for one that ended
    early."""
    import av

    counts = []
    for path in sorted((out / "videos").rglob("*.mp4")):
        with av.open(str(path)) as container:
            counts.append(sum(1 for _ in container.decode(video=0)))
    return counts


def save_untrained_policy(kind: str, dataset_root: Path, repo_id: str, out: Path, **fields) -> Path:
    """A `pretrained_model` folder with random weights and the dataset's processors: what tests evaluate, record or
    replay without training first. `fields`: the policy config's."""
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.policies.factory import make_policy, make_pre_post_processors

    ds = LeRobotDataset(repo_id, root=dataset_root)
    cfg = PreTrainedConfig.get_choice_class(kind)(**fields)
    policy = make_policy(cfg, ds_meta=ds.meta)
    pre, post = make_pre_post_processors(policy.config, dataset_stats=ds.meta.stats)
    for thing in (policy, pre, post):
        thing.save_pretrained(out)
    return out
