"""A batch's task names as indices into a policy's own list (mtbc's task embedding, mpc's goal classifiers)."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor


def task_indices(batch: dict, names: Sequence[str], b: int, device: torch.device, needs: str, unknown: str) -> Tensor:
    """(b,) index of each row's `batch["task"]` (one string: every row) in `names`.

    Errors name the policy's need (`needs`, "... but the batch has no 'task'") and, for names it does not know,
    `unknown` formatted with the sorted unknown names and `names`.
    """
    tasks = batch.get("task")
    if tasks is None:
        raise ValueError(f"{needs}, but the batch has no 'task'")
    tasks = [tasks] * b if isinstance(tasks, str) else list(tasks)
    names = list(names)
    missing = sorted({t for t in tasks if t not in names})
    if missing:
        raise ValueError(unknown.format(unknown=missing, names=names))
    return torch.tensor([names.index(t) for t in tasks], device=device)
