"""The one error type of the Hub commands (a ValueError, so the CLI reports it as a clear message)."""

from __future__ import annotations


class HubError(ValueError):
    """A Hub push or pull that cannot go on, with what to do about it."""
