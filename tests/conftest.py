"""Shared test set-up: offline Hub, headless GL, the repo's own venv binaries."""

import os
import sys
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import pytest  # noqa: E402
import torch  # noqa: E402

# The policies under test are tiny: one thread beats two fighting over a shared 2-core machine.
torch.set_num_threads(1)

BIN = Path(sys.executable).parent


@pytest.fixture(scope="session")
def bin_dir() -> Path:
    """Directory of the console scripts (lerobot-lfp, lerobot-eval) of the running interpreter."""
    return BIN


@pytest.fixture(scope="session")
def subprocess_env() -> dict:
    env = dict(os.environ)
    env["HF_HUB_OFFLINE"] = "1"
    env["MUJOCO_GL"] = "egl"
    env["PATH"] = f"{BIN}{os.pathsep}{env.get('PATH', '')}"
    return env
