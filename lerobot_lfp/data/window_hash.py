"""Counter-based hashing (SplitMix64) for deterministic windows: item i of epoch e is the same window in every
process and DataLoader worker, with no shared random state."""

from __future__ import annotations

import numpy as np

_U64 = np.uint64
_GOLDEN = _U64(0x9E3779B97F4A7C15)
_M1 = _U64(0xBF58476D1CE4E5B9)
_M2 = _U64(0x94D049BB133111EB)


def splitmix64(x: np.ndarray) -> np.ndarray:
    """SplitMix64 finaliser on a uint64 array (wrapping arithmetic)."""
    with np.errstate(over="ignore"):
        z = x + _GOLDEN
        z = (z ^ (z >> _U64(30))) * _M1
        z = (z ^ (z >> _U64(27))) * _M2
        return z ^ (z >> _U64(31))


MASK = 2**64 - 1


def splitmix64_int(x: int) -> int:
    """SplitMix64 finaliser on a Python int: the same numbers as ``splitmix64`` on uint64 arrays."""
    z = (x + 0x9E3779B97F4A7C15) & MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
    return z ^ (z >> 31)


def uniform01(h: np.ndarray) -> np.ndarray:
    """uint64 hash -> float64 uniform in [0, 1) (53 random bits)."""
    return (h >> _U64(11)).astype(np.float64) * (1.0 / 9007199254740992.0)
