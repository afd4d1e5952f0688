"""`lerobot-lfp --version` names the installed version, the one pyproject.toml and CITATION.cff declare."""

import re
import subprocess
import tomllib
from pathlib import Path

import lerobot_lfp

ROOT = Path(__file__).resolve().parents[1]


def test_version_flag_prints_the_package_version(bin_dir, subprocess_env):
    out = subprocess.run([str(bin_dir / "lerobot-lfp"), "--version"], env=subprocess_env, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == f"lerobot-lfp {lerobot_lfp.__version__}"


def test_declared_versions_agree():
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    cited = re.search(r"^version: (\S+)$", (ROOT / "CITATION.cff").read_text(), re.M).group(1)
    # the newest released version: the first heading after any "Unreleased" one
    changelog = re.search(r"^## (?!Unreleased)(\S+)", (ROOT / "CHANGELOG.md").read_text(), re.M).group(1)
    assert declared == cited == changelog == lerobot_lfp.__version__
