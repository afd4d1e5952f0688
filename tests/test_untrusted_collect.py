"""`lerobot-lfp collect` with careless or hostile input, through the real CLI: nothing a user made is deleted or
rewritten, `--resume` continues only the same collection, errors are one line naming the value and exit 2, and no
worker process outlives a collection killed with SIGKILL."""

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from conftest import run_bounded

REPO = Path(__file__).resolve().parents[1]
TINY = ["--minutes", "0.05", "--episode-minutes", "0.05", "--no-images", "--workers", "1", "--no-progress"]


def _lfp(bin_dir: Path, *args: str) -> list[str]:
    return [str(bin_dir / "lerobot-lfp"), *args]


def _env(subprocess_env: dict) -> dict:
    return {**subprocess_env, "PYTHONPATH": str(REPO), "PYTHONWARNINGS": "ignore"}


def _fails_in_one_line(proc: subprocess.CompletedProcess, *wanted: str) -> str:
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert len(lines) == 1, proc.stderr[-3000:]
    for text in wanted:
        assert text in lines[0], lines[0]
    return lines[0]


def _snapshot(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def play(tmp_path_factory, bin_dir, subprocess_env) -> Path:
    """A finished state-only play collection (seed 0, one 90-frame episode) made through the CLI."""
    root = tmp_path_factory.mktemp("untrusted") / "play"
    proc = run_bounded(_lfp(bin_dir, "collect", "play", "--root", str(root), *TINY), _env(subprocess_env), 300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return root


@pytest.mark.parametrize(
    "minutes, named",
    [
        ("inf", "--minutes must be > 0 and finite, got inf"),
        ("nan", "--minutes must be > 0 and finite"),
        ("0.0001", "--minutes 0.0001 is shorter than one frame"),
        ("-1", "--minutes must be > 0 and finite"),
    ],
)
def test_minutes_that_make_no_episode_or_never_end(minutes, named, tmp_path, bin_dir, subprocess_env):
    root = tmp_path / "m"
    proc = subprocess.run(
        _lfp(bin_dir, "collect", "play", "--minutes", minutes, "--root", str(root), "--no-images"),
        env=_env(subprocess_env),
        capture_output=True,
        text=True,
        timeout=300,
    )
    _fails_in_one_line(proc, named)
    assert not root.exists()


def test_resume_into_a_folder_that_is_not_a_dataset_touches_nothing(tmp_path, bin_dir, subprocess_env):
    root = tmp_path / "mine"
    (root / "images").mkdir(parents=True)
    (root / "images" / "photo_001.png").write_bytes(b"\x89PNG not really")
    (root / "meta").mkdir()
    (root / "meta" / "notes.json").write_text('{"mine": true}')
    (root / "meta" / "stats.json").write_text('{"also": "mine"}')
    before = _snapshot(root)
    proc = subprocess.run(
        _lfp(bin_dir, "collect", "play", "--root", str(root), "--resume", *TINY),
        env=_env(subprocess_env),
        capture_output=True,
        text=True,
        timeout=300,
    )
    line = _fails_in_one_line(proc, str(root), "is not a LeRobot dataset", "images/photo_001.png")
    assert "meta/notes.json" in line
    assert _snapshot(root) == before


@pytest.mark.parametrize(
    "args, named",
    [
        (
            ["collect", "demos", "--tasks", "push_red_button", "--per-task", "1", "--no-images", "--workers", "1"],
            "it holds a `collect play` collection, this is `collect demos`",
        ),
        (["collect", "play", *TINY, "--seed", "1"], "--seed 0 there, 1 here"),
        (
            ["collect", "play", "--minutes", "0.05", "--episode-minutes", "0.02", "--no-images", "--workers", "1"],
            "--episode-minutes 0.05 there, 0.02 here",
        ),
    ],
    ids=["other-kind", "other-seed", "other-episode-length"],
)
def test_resume_refuses_another_collection_and_says_what_differs(play, args, named, bin_dir, subprocess_env):
    before = _snapshot(play)
    proc = subprocess.run(
        _lfp(bin_dir, *args, "--root", str(play), "--resume", "--no-progress"),
        env=_env(subprocess_env),
        capture_output=True,
        text=True,
        timeout=300,
    )
    _fails_in_one_line(proc, f"cannot resume {play}", named)
    assert _snapshot(play) == before  # no episode, no card, no stats rewritten


def test_resume_of_the_same_collection_goes_on(play, tmp_path, bin_dir, subprocess_env):
    root = tmp_path / "longer"
    root.mkdir()
    for path, data in _snapshot(play).items():
        (root / path).parent.mkdir(parents=True, exist_ok=True)
        (root / path).write_bytes(data)
    longer = [a if a != "0.05" else "0.1" for a in TINY[:2]] + TINY[2:]
    proc = run_bounded(
        _lfp(bin_dir, "collect", "play", "--root", str(root), "--resume", *longer), _env(subprocess_env), 300
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert json.loads((root / "meta" / "info.json").read_text())["total_episodes"] == 2
    assert "seed" in (root / "README.md").read_text()


def test_a_dataset_of_another_version_without_its_identity_is_not_resumed(play, tmp_path, bin_dir, subprocess_env):
    root = tmp_path / "old"
    for path, data in _snapshot(play).items():
        if path != "meta/lfp_collection.json":
            (root / path).parent.mkdir(parents=True, exist_ok=True)
            (root / path).write_bytes(data)
    proc = subprocess.run(
        _lfp(bin_dir, "collect", "play", "--root", str(root), "--resume", *TINY),
        env=_env(subprocess_env),
        capture_output=True,
        text=True,
        timeout=300,
    )
    _fails_in_one_line(proc, "holds 1 episodes but no meta/lfp_collection.json")


def test_a_second_writer_on_one_root_gets_one_line(tmp_path, bin_dir, subprocess_env):
    root = tmp_path / "busy"
    first = subprocess.Popen(
        _lfp(
            bin_dir,
            "collect",
            "play",
            "--root",
            str(root),
            "--minutes",
            "5",
            "--no-images",
            "--workers",
            "1",
            "--no-progress",
        ),
        env=_env(subprocess_env),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.time() + 120
        while not (root / "meta" / "lfp_collection.json").exists():
            assert first.poll() is None and time.time() < deadline, "the first collection never started writing"
            time.sleep(0.1)
        second = subprocess.run(
            _lfp(
                bin_dir,
                "collect",
                "play",
                "--root",
                str(root),
                "--resume",
                "--minutes",
                "5",
                "--no-images",
                "--workers",
                "1",
                "--no-progress",
            ),
            env=_env(subprocess_env),
            capture_output=True,
            text=True,
            timeout=300,
        )
        _fails_in_one_line(second, f"Another process is writing to the dataset at {root}")
        assert first.poll() is None  # the first writer goes on
    finally:
        os.killpg(first.pid, signal.SIGKILL)
        first.wait()


def _children(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except (FileNotFoundError, ProcessLookupError, IndexError):
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                out.append(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


def test_workers_end_when_the_collection_is_killed(tmp_path, bin_dir, subprocess_env):
    parent = subprocess.Popen(
        _lfp(
            bin_dir,
            "collect",
            "play",
            "--root",
            str(tmp_path / "killed"),
            "--minutes",
            "30",
            "--no-images",
            "--workers",
            "2",
            "--no-progress",
        ),
        env=_env(subprocess_env),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    workers: list[int] = []
    try:
        deadline = time.time() + 120
        while len(workers) < 2:
            assert parent.poll() is None and time.time() < deadline, f"the pool never started ({workers})"
            time.sleep(0.2)
            workers = _children(parent.pid)
        time.sleep(1.0)  # the workers are past their start (and simulating)
        parent.send_signal(signal.SIGKILL)
        parent.wait()
        deadline = time.time() + 30
        while any(_alive(w) for w in workers) and time.time() < deadline:
            time.sleep(0.2)
        assert not [w for w in workers if _alive(w)], "workers outlived the killed collection"
    finally:
        for w in workers:
            if _alive(w):
                os.kill(w, signal.SIGKILL)
        if parent.poll() is None:
            parent.kill()
            parent.wait()
