"""The project's own error for input or a state on disk that the user has to change: the CLI prints it as one line
naming the value and what was expected, and exits 2 (a traceback is for bugs, not for bad input)."""

from __future__ import annotations


class UserError(Exception):
    """Bad input, or files on disk that this command must not touch as they are; the message says what to do."""
