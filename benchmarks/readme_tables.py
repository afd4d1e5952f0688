"""Put measured tables into README.md between `<!-- name:start -->` and `<!-- name:end -->` markers, so the
README shows exactly what the last benchmark run wrote (no hand-copied numbers)."""

from __future__ import annotations

import re
from pathlib import Path


def update_block(readme: Path, name: str, body: str) -> None:
    text = readme.read_text()
    pattern = re.compile(rf"(<!-- {name}:start -->\n).*?(<!-- {name}:end -->)", re.S)
    if not pattern.search(text):
        raise ValueError(f"{readme} has no '<!-- {name}:start -->' ... '<!-- {name}:end -->' block")
    readme.write_text(pattern.sub(lambda m: m.group(1) + body.strip() + "\n" + m.group(2), text))
