"""A tiny job runner: subprocesses with dependencies, a fixed number of lanes, logs and completion markers.

A job is done when its marker exists; a rerun skips done jobs, so an interrupted study continues where it
stopped. An `exclusive` job (collection, which uses every core itself) runs alone.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from lerobot_lfp.process_lifetime import preexec_die_with_parent


@dataclass
class Job:
    name: str
    command: Callable[[], list[str]]  # built when the job starts (it may read what earlier jobs wrote)
    deps: list[str] = field(default_factory=list)
    exclusive: bool = False
    before: Callable[[], None] | None = None  # e.g. clear a half-written output directory


class JobFailed(RuntimeError):
    pass


def _tail(path: Path, n: int = 30) -> str:
    lines = path.read_text(errors="replace").replace("\r", "\n").splitlines()
    return "\n".join(lines[-n:])


def with_dependencies(jobs: list[Job], names: list[str]) -> list[Job]:
    """The jobs named and every job they depend on, directly or not, in the list's order."""
    by_name = {j.name: j for j in jobs}
    unknown = [n for n in names if n not in by_name]
    if unknown:
        raise ValueError(f"unknown jobs {unknown}; this study's jobs are {list(by_name)}")
    needed, todo = set(), list(names)
    while todo:
        name = todo.pop()
        if name not in needed:
            needed.add(name)
            todo += by_name[name].deps
    return [j for j in jobs if j.name in needed]


def run_jobs(jobs: list[Job], work: Path, lanes: int, env: dict[str, str], log: Callable[[str], None] = print) -> None:
    """Run every job not yet done, at most `lanes` at a time, in list order as dependencies allow."""
    names = [j.name for j in jobs]
    unknown = sorted({d for j in jobs for d in j.deps if d not in names})
    if unknown:
        raise ValueError(f"jobs depend on unknown jobs {unknown}")
    markers, logs = work / "markers", work / "logs"
    markers.mkdir(parents=True, exist_ok=True)
    logs.mkdir(parents=True, exist_ok=True)
    done = {j.name for j in jobs if (markers / f"{j.name}.done").exists()}
    pending = [j for j in jobs if j.name not in done]
    running: dict[str, tuple[subprocess.Popen, float, object, bool]] = {}
    full_env = {**os.environ, **env}
    try:
        while pending or running:
            for name, (proc, t0, fh, _) in list(running.items()):
                rc = proc.poll()
                if rc is None:
                    continue
                fh.close()
                del running[name]
                if rc != 0:
                    log_file = logs / f"{name}.log"
                    raise JobFailed(f"job {name} failed (exit {rc}); log {log_file}:\n{_tail(log_file)}")
                (markers / f"{name}.done").write_text(f"{time.time() - t0:.1f}\n")
                done.add(name)
                log(f"done  {name} ({time.time() - t0:.0f} s)")
            for job in list(pending):
                busy = len(running)
                if busy >= lanes or any(r[3] for r in running.values()):
                    break
                if not all(d in done for d in job.deps) or (job.exclusive and busy):
                    continue
                if job.before:
                    job.before()
                cmd = job.command()
                fh = open(logs / f"{job.name}.log", "w")  # noqa: SIM115  (closed when the job ends)
                fh.write(" ".join(cmd) + "\n\n")
                fh.flush()
                # Its own process group, so stopping the study stops the job's own children too (collection's
                # worker pool), not only the job; and killed with the study if the study dies without stopping it
                # (SIGKILL, a crash), where nothing in it runs to stop the job.
                proc = subprocess.Popen(
                    cmd,
                    stdout=fh,
                    stderr=subprocess.STDOUT,
                    env=full_env,
                    start_new_session=True,
                    preexec_fn=preexec_die_with_parent,
                )
                running[job.name] = (proc, time.time(), fh, job.exclusive)
                pending.remove(job)
                log(f"start {job.name}")
                if job.exclusive:
                    break
            if pending and not running and not any(all(d in done for d in j.deps) for j in pending):
                raise JobFailed(f"no job can start: {[j.name for j in pending]}")
            time.sleep(0.5)
    finally:
        for proc, _, fh, _ in running.values():
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:  # it ended on its own meanwhile
                pass
            proc.wait()
            fh.close()
