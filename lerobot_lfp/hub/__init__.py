"""Datasets and policies on the Hugging Face Hub: `lerobot-lfp hub push DIR --repo-id USER/NAME` and
`lerobot-lfp hub pull USER/NAME --root DIR`. Importing this package is cheap (huggingface_hub loads on use)."""

from __future__ import annotations

from lerobot_lfp.hub.errors import HubError
from lerobot_lfp.hub.transfer import pull, push

__all__ = ["HubError", "pull", "push"]
