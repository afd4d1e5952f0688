"""A study killed outright (SIGKILL: nothing in it runs to stop its jobs) leaves no job and no job's worker behind:
each job asks the kernel to kill it when the study dies, and a collection job's pool workers ask the same of it."""

import os
import signal
import subprocess
import time
from pathlib import Path


def _processes_of(work: Path, exclude: set[int]) -> list[str]:
    """Live processes whose command line names the study's work folder (its jobs and their workers)."""
    found = []
    for p in Path("/proc").iterdir():
        if not p.name.isdigit() or int(p.name) in exclude:
            continue
        try:
            line = (p / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            alive = (p / "stat").read_text().rsplit(") ", 1)[-1][0] != "Z"
        except (OSError, IndexError):
            continue
        if str(work) in line and alive:
            found.append(f"{p.name}: {line}")
    return found


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(") ", 1)[-1][0] != "Z"
    except (OSError, IndexError):
        return False


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return "(gone)"


def _descendants(pid: int) -> set[int]:
    """The processes under `pid` (children, their children...), read from /proc."""
    parents = {}
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                parents[int(p.name)] = int((p / "stat").read_text().rsplit(") ", 1)[-1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
    found, todo = set(), [pid]
    while todo:
        here = todo.pop()
        kids = [c for c, parent in parents.items() if parent == here and c not in found]
        found.update(kids)
        todo += kids
    return found


def test_a_killed_study_leaves_no_job_or_worker(tmp_path, bin_dir, subprocess_env):
    work = tmp_path / "work"
    cmd = [
        str(bin_dir / "lerobot-lfp"),
        "reproduce",
        "--preset",
        "smoke",
        "--out",
        str(tmp_path / "results"),
        "--work",
        str(work),
    ]
    study = subprocess.Popen(cmd, env=subprocess_env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    under: set[int] = set()
    try:
        assert study.stdout.readline().startswith("[reproduce] start collect_play")
        deadline = time.time() + 120  # the collection job and its two pool workers
        while len(under) < 3 and time.time() < deadline:
            time.sleep(0.2)
            under = _descendants(study.pid)
        assert len(under) >= 3, f"the job's pool never came up: {_processes_of(work, {study.pid})}"
        study.send_signal(signal.SIGKILL)
        study.wait()
        deadline = time.time() + 30
        while [p for p in under if _alive(p)] and time.time() < deadline:
            time.sleep(0.2)
        survivors = [p for p in under if _alive(p)]
        assert survivors == [], [_cmdline(p) for p in survivors]
        assert _processes_of(work, {os.getpid()}) == []
    finally:
        for pid in under:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        if study.poll() is None:
            study.kill()
            study.wait()
