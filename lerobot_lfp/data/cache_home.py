"""Where lerobot_lfp keeps what it derives from a dataset (decoded camera frames): never inside a dataset root.

A dataset root is the dataset: `lerobot-lfp hub push` uploads it, and one pulled from the Hub sits in a shared
cache folder nothing else should write into. So `InMemoryWindows`' image memory maps live under
`$LEROBOT_LFP_CACHE` (default `$XDG_CACHE_HOME/lerobot_lfp`, else `~/.cache/lerobot_lfp`), one folder per dataset
root: `windows/<root name>-<hash of its resolved path>/`, with `source.json` naming the root. `lerobot-lfp cache`
lists them with their sizes and `lerobot-lfp cache --clear` removes them.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

CACHE_ENV = "LEROBOT_LFP_CACHE"
SOURCE_FILE = "source.json"


def cache_home() -> Path:
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV]).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg).expanduser() if xdg else Path.home() / ".cache") / "lerobot_lfp"


def dataset_cache_dir(root: str | Path) -> Path:
    """The cache folder of one dataset root (created, with its `source.json`, on first use)."""
    resolved = Path(root).resolve()
    digest = hashlib.sha256(str(resolved).encode()).hexdigest()[:12]
    folder = cache_home() / "windows" / f"{resolved.name}-{digest}"
    folder.mkdir(parents=True, exist_ok=True)
    source = folder / SOURCE_FILE
    if not source.exists():
        source.write_text(json.dumps({"root": str(resolved)}) + "\n")
    return folder


@dataclass
class CacheEntry:
    folder: Path
    root: str  # the dataset root it was derived from ("?" when its source.json is missing)
    bytes: int


def cache_entries() -> list[CacheEntry]:
    """Every dataset's cache folder, with the root it belongs to and its size on disk."""
    windows = cache_home() / "windows"
    out = []
    for folder in sorted(p for p in windows.glob("*") if p.is_dir()) if windows.is_dir() else []:
        try:
            root = json.loads((folder / SOURCE_FILE).read_text())["root"]
        except (OSError, ValueError, KeyError):
            root = "?"
        size = sum(f.stat().st_size for f in folder.rglob("*") if f.is_file())
        out.append(CacheEntry(folder, root, size))
    return out


def clear_cache(root: str | Path | None = None) -> list[CacheEntry]:
    """Remove the cache of one dataset root, or of all of them; returns what was removed."""
    wanted = None if root is None else str(Path(root).resolve())
    removed = [e for e in cache_entries() if wanted is None or e.root == wanted]
    for entry in removed:
        shutil.rmtree(entry.folder, ignore_errors=True)
    return removed
