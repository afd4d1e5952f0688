"""Child processes that end when their parent dies, however it dies (SIGKILL included).

A collection's pool workers and a study's jobs are separate processes; when the parent is killed outright nothing in
Python runs to stop them, and they live on as orphans (parent pid 1). On Linux the kernel sends a signal to a child
whose parent dies once the child asks for it (`prctl(PR_SET_PDEATHSIG)`), and that request survives `exec`, so it
covers a job that is another program. Elsewhere a daemon thread in the child watches its parent pid instead (workers
only: a job that is another program cannot run it).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

PR_SET_PDEATHSIG = 1  # linux/prctl.h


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


def _watch_parent(parent: int, every_s: float = 1.0) -> None:
    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(every_s)
        os._exit(1)

    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


def die_with_parent(parent: int) -> None:
    """Make this process end when `parent` (the pid that started it, passed in by the parent) dies. Call it first
    thing in a worker (a pool's `initializer`); if the parent is already gone this process exits at once."""
    if not _ask_kernel():
        _watch_parent(parent)
    if os.getppid() != parent:  # the parent died before the request was made: nobody would signal us
        os._exit(1)


def preexec_die_with_parent() -> None:
    """`subprocess.Popen(preexec_fn=...)`: the child (and the program it `exec`s) is killed when this process dies.
    Linux only; elsewhere it does nothing."""
    parent = os.getppid()
    _ask_kernel()
    if os.getppid() != parent:
        os._exit(1)
