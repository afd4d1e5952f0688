"""Goals from a few examples of success: one small classifier per task, p(success | start state, state).

Why: a user may not have a goal state to hand, only a few observations of the task done ("given 5 examples of
success"). Each task's classifier learns from its N examples (positives: the state where the task was done, with
the state the episode started from) against negatives drawn from play (a frame and a later frame of the same
session), the other tasks' examples and each example's own start (nothing done yet). The planner then maximises the
predicted success of its predicted states (`classifier_cost`).

The classifier sees (state, state - start), on normalised states restricted to the parts the goal cost weighs (the
arm's joints, the fingers and the springing buttons carry nothing about a task being done): what a task did is a
change from its start (a light toggled, a drawer moved), not a state on its own. All tasks' networks are one set of
batched weights (`EnsembleLinear`), so scoring every planned state of every task is one matmul per layer.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor, nn

from lerobot_lfp.policies.mpc.dynamics import EnsembleLinear


class GoalClassifiers(nn.Module):
    """T tasks' classifiers on the features of (start, state): (..., D) and (..., D) -> logits (T, ...)."""

    def __init__(self, num_tasks: int, state_dim: int, hidden_dim: int) -> None:
        super().__init__()
        if num_tasks < 1 or hidden_dim < 1:
            raise ValueError(f"need num_tasks >= 1 and hidden_dim >= 1, got {num_tasks}, {hidden_dim}")
        self.num_tasks = num_tasks
        self.register_buffer("used", torch.ones(state_dim))  # 1 for the state parts the classifiers see
        self.hidden = EnsembleLinear(num_tasks, 2 * state_dim, hidden_dim)
        self.out = EnsembleLinear(num_tasks, hidden_dim, 1)

    def features(self, start: Tensor, state: Tensor) -> Tensor:
        return torch.cat([state * self.used, (state - start) * self.used], dim=-1)

    def forward(self, start: Tensor, state: Tensor, tasks: slice = slice(None)) -> Tensor:
        """start, state (T, N, D), one row per task of `tasks` (default all) -> logits (T, N)."""
        x = nn.functional.silu(self.hidden(self.features(start, state), tasks))
        return self.out(x, tasks)[..., 0]

    def task_logits(self, task: Tensor, start: Tensor, states: Tensor) -> Tensor:
        """Each row's own task: task (B,) indices, start (B, D), states (B, ..., D) -> logits (B, ...)."""
        b, d = start.shape
        rest = states.shape[1:-1]
        flat = states.reshape(b, -1, d)
        logits = torch.empty(flat.shape[:2], dtype=states.dtype, device=states.device)
        for t in torch.unique(task).tolist():  # the tasks present (a few per batch of envs)
            rows = task == t
            s = flat[rows].reshape(1, -1, d)
            s0 = start[rows][:, None].expand(-1, flat.shape[1], -1).reshape(1, -1, d)
            logits[rows] = self(s0, s, slice(t, t + 1)).view(int(rows.sum()), -1)
        return logits.view(b, *rest)


CLASSIFIER_COSTS = ("log_prob", "logit")
LOGIT_CAP = 5.0  # "logit": confidence past this (p > 0.993) earns nothing more


def classifier_cost(logits: Tensor, terminal_weight: float, how: str = "log_prob") -> Tensor:
    """logits (E, B, N, H) of the predicted states -> (B, N): per step -log p(success) ("log_prob"), or the
    negated logit capped at LOGIT_CAP ("logit", which keeps a slope far from success, where -log p is flat), summed
    over the steps (the last one `terminal_weight` times) and averaged over the ensemble's members."""
    if how not in CLASSIFIER_COSTS:
        raise ValueError(f"classifier cost {how!r} is not one of {CLASSIFIER_COSTS}")
    per_step = nn.functional.softplus(-logits) if how == "log_prob" else -logits.clamp(max=LOGIT_CAP)
    steps = torch.ones(per_step.shape[-1], dtype=per_step.dtype, device=per_step.device)
    steps[-1] = terminal_weight
    return (per_step * steps).sum(-1).mean(0)


def fit_goal_classifiers(classifiers: GoalClassifiers, example_starts: Tensor, examples: Tensor,
                         play_starts: Tensor, play_states: Tensor, steps: int = 2000, batch: int = 256,
                         noise_std: float = 0.05, lr: float = 3e-3, weight_decay: float = 1e-3,
                         seed: int = 0) -> dict[str, float]:
    """Fit every task's classifier; returns the last loss and each task's training accuracy on its examples.

    example_starts, examples (T, N, D): each task's N examples (the start and the state when it was done),
    normalised. play_starts, play_states (M, D): negative pairs from play. Positives are drawn as often as
    negatives and jittered by `noise_std` (normalised units), so N = 5 examples become a small cloud, not 5 points.
    """
    t, n, d = examples.shape
    if example_starts.shape != examples.shape or play_starts.shape != play_states.shape:
        raise ValueError(f"examples {tuple(examples.shape)} / starts {tuple(example_starts.shape)} and play states "
                         f"{tuple(play_states.shape)} / starts {tuple(play_starts.shape)} must match in shape")
    if t != classifiers.num_tasks or n < 1 or len(play_states) < 1:
        raise ValueError(f"need examples for {classifiers.num_tasks} tasks and at least one example and one play "
                         f"pair; got {t} tasks x {n} examples, {len(play_states)} play pairs")
    g = torch.Generator().manual_seed(seed)
    opt = torch.optim.AdamW(classifiers.parameters(), lr=lr, weight_decay=weight_decay)
    ones, zeros = torch.ones(t, batch // 2), torch.zeros(t, batch - batch // 2)
    loss = torch.zeros(())
    for _ in range(steps):
        i = torch.randint(n, (t, batch // 2), generator=g)
        pos = examples.gather(1, i[..., None].expand(-1, -1, d))
        pos_start = example_starts.gather(1, i[..., None].expand(-1, -1, d))
        pos = pos + noise_std * torch.randn(pos.shape, generator=g)
        neg_start, neg = _negatives(example_starts, examples, play_starts, play_states, batch - batch // 2, g)
        logits = classifiers(torch.cat([pos_start, neg_start], 1), torch.cat([pos, neg], 1))
        loss = nn.functional.binary_cross_entropy_with_logits(logits, torch.cat([ones, zeros], 1))
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        hits = (classifiers(example_starts, examples) > 0).float().mean(1)
        still = (classifiers(example_starts, example_starts) <= 0).float().mean(1)
    return {"loss": float(loss.detach()), **{f"examples_recognised_{k}": float(v) for k, v in enumerate(hits)},
            "starts_rejected": float(still.mean())}


def _negatives(example_starts: Tensor, examples: Tensor, play_starts: Tensor, play_states: Tensor, m: int,
               g: torch.Generator) -> tuple[Tensor, Tensor]:
    """(T, m, D) negative (start, state) pairs per task: 3/4 play pairs, 1/8 the other tasks' examples, 1/8 each
    example's own start (nothing done yet)."""
    t, n, d = examples.shape
    k_other = m // 8 if t > 1 else 0
    k_still = m // 8
    k_play = m - k_other - k_still
    j = torch.randint(len(play_states), (t, k_play), generator=g)
    starts, states = [play_starts[j]], [play_states[j]]
    if k_other:
        shift = torch.randint(1, t, (t, k_other), generator=g)
        other = (torch.arange(t)[:, None] + shift) % t
        which = torch.randint(n, (t, k_other), generator=g)
        starts.append(example_starts[other, which])
        states.append(examples[other, which])
    own = torch.randint(n, (t, k_still), generator=g)
    rows = torch.arange(t)[:, None].expand(-1, k_still)
    starts.append(example_starts[rows, own])
    states.append(example_starts[rows, own])
    return torch.cat(starts, 1), torch.cat(states, 1)


def play_pairs(states: np.ndarray, episode_from: np.ndarray, episode_to: np.ndarray, count: int, max_gap: int,
               seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """`count` (earlier, later) frame pairs of play, each inside one session and at most `max_gap` frames apart."""
    rng = np.random.default_rng(seed)
    lengths = np.asarray(episode_to) - np.asarray(episode_from)
    if not len(lengths) or lengths.min() < 2:
        raise ValueError(f"play pairs need sessions of at least 2 frames; got lengths {lengths.tolist()}")
    ep = rng.choice(len(lengths), count, p=lengths / lengths.sum())
    a = rng.integers(0, lengths[ep] - 1)
    gap = rng.integers(1, max_gap + 1, count)
    b = np.minimum(a + gap, lengths[ep] - 1)
    base = np.asarray(episode_from)[ep]
    return states[base + a], states[base + b]
