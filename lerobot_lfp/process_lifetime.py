"""Child processes that end when their parent dies, however it dies (SIGKILL included).

A collection's pool workers and a study's jobs are separate processes; when the parent is killed outright nothing in
Python runs to stop them, and they live on as orphans (parent pid 1).

- A study's job (another program) asks the kernel to kill it when the study dies: `prctl(PR_SET_PDEATHSIG)` in the
  child before `exec` (Linux; the request survives `exec`). `preexec_die_with_parent`.
- A pool worker runs a daemon thread that watches its parent pid and ends the worker a grace period after the
  parent is gone (`die_with_parent`). The grace is there for a supervisor that stops a hung collection one process
  at a time, the collection first, to have each worker print its stack (tests/conftest.py `run_bounded`); an
  immediate kernel signal would end the workers before their turn.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

PR_SET_PDEATHSIG = 1  # linux/prctl.h
WORKER_GRACE_S = 10.0  # how long a pool worker outlives its parent at most (plus one poll)
_POLL_S = 0.5


def _ask_kernel(sig: int = signal.SIGKILL) -> bool:
    """`prctl(PR_SET_PDEATHSIG, sig)`; False where the call is not available (not Linux)."""
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def die_with_parent(parent: int, grace_s: float = WORKER_GRACE_S) -> None:
    """End this process `grace_s` after `parent` (the pid that started it, passed in by the parent) is gone. Call
    it first thing in a worker (a pool's `initializer`)."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(_POLL_S)
        time.sleep(grace_s)
        os._exit(1)

    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


def preexec_die_with_parent() -> None:
    """`subprocess.Popen(preexec_fn=...)`: the child (and the program it `exec`s) is killed when this process dies.
    Linux only; elsewhere it does nothing."""
    parent = os.getppid()
    _ask_kernel()
    if os.getppid() != parent:  # the parent died before the request was made: nobody would signal the child
        os._exit(1)
