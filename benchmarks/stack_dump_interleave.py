"""Why tests/conftest.py's run_bounded aborts a timed-out command's processes one by one (twenty-fourth session).

Starts an image collection (two spawned workers), lets it run 25 s, then makes every process of its group print its
stacks, either all at once (SIGABRT to the group, as run_bounded did) or one after the other (as it does now), and
counts the "Fatal Python error: Aborted" headers against the processes. faulthandler writes in small pieces, so
stacks printed together can break each other's headers. Usage: .venv/bin/python benchmarks/stack_dump_interleave.py 3
"""

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))
import conftest  # noqa: E402

CMD = [str(REPO / ".venv/bin/lerobot-lfp"), "collect", "play", "--minutes", "6", "--episode-minutes", "0.5",
       "--image-size", "32", "--workers", "2", "--no-progress", "--root"]


def main(tries: int) -> None:
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl", "PYTHONFAULTHANDLER": "1"}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(tries):
            for way in ("together", "one_by_one"):
                proc = subprocess.Popen([*CMD, f"{tmp}/{way}{k}"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        text=True, env=env, start_new_session=True)
                time.sleep(25)
                processes = len(conftest._group(proc.pid))
                if way == "together":
                    os.killpg(proc.pid, signal.SIGABRT)
                else:
                    conftest._abort_one_by_one(proc.pid)
                _, err = proc.communicate(timeout=60)
                print(f"{way}: {processes} processes, {err.count('Fatal Python error: Aborted')} headers, "
                      f"{err.count('Current thread')} 'Current thread' lines", flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
