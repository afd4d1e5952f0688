"""The forward model of the desk: an ensemble of MLPs predicting the change of the normalised state.

Members are stacked into batched weights (one matmul per layer for all of them), so planning with the whole
ensemble costs about what one wide network does. Each member sees the same windows from its own random start;
their spread on a plan is what the ensemble knows it does not know.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn


class EnsembleLinear(nn.Module):
    """E independent linear layers applied at once: (E, N, in) -> (E, N, out); `members` (a slice) applies only
    those members' layers."""

    def __init__(self, members: int, in_dim: int, out_dim: int) -> None:
        super().__init__()
        bound = 1 / math.sqrt(in_dim)  # nn.Linear's default initialisation, per member
        self.weight = nn.Parameter(torch.empty(members, in_dim, out_dim).uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.empty(members, 1, out_dim).uniform_(-bound, bound))

    def forward(self, x: Tensor, members: slice = slice(None)) -> Tensor:
        return torch.baddbmm(self.bias[members], x, self.weight[members])


class EnsembleDynamics(nn.Module):
    """f_e(s, a) -> s' - s for e = 1..E, on normalised states and encoded actions."""

    def __init__(self, members: int, state_dim: int, action_dim: int, hidden_dims: tuple[int, ...]) -> None:
        super().__init__()
        if not hidden_dims:
            raise ValueError("model_hidden_dims must name at least one hidden layer, got ()")
        dims = [state_dim + action_dim, *hidden_dims]
        self.hidden = nn.ModuleList(EnsembleLinear(members, a, b) for a, b in zip(dims[:-1], dims[1:], strict=True))
        self.out = EnsembleLinear(members, dims[-1], state_dim)
        with torch.no_grad():  # start near "nothing changes": most of the desk stands still most of the time
            self.out.weight.mul_(0.1)
            self.out.bias.zero_()
        self.members = members
        # 1 for the parts the model predicts, 0 for those it carries over unchanged (set by the policy).
        self.register_buffer("predicted", torch.ones(state_dim), persistent=False)
        # The typical one-step change of each part (set from the first training batch, `fit_change_scale`): the
        # networks predict changes in these units, so a hand moving 1 cm and a door moving 1 mm are both O(1).
        self.register_buffer("change_scale", torch.zeros(state_dim))

    def forward(self, state: Tensor, action: Tensor) -> Tensor:
        """state (E, N, D), action (E, N, A) -> predicted next state (E, N, D)."""
        x = torch.cat([state, action], dim=-1)
        for layer in self.hidden:
            x = nn.functional.silu(layer(x))
        return state + self.out(x) * self.change_scale * self.predicted

    @torch.no_grad()
    def fit_change_scale(self, states: Tensor, unit_dims: int = 0) -> None:
        """Set `change_scale` from windows of states (..., T, D), once: the RMS one-step change, floored at 1e-3.
        The first `unit_dims` get 1 instead (the pixel variant's layer-normed latent, whose scale is fixed by
        construction and whose windows' changes are those of an encoder still learning)."""
        if bool(self.change_scale.any()):
            return
        change = (states[..., 1:, :] - states[..., :-1, :]).reshape(-1, states.shape[-1])
        scale = change.pow(2).mean(0).sqrt().clamp(min=1e-3)
        scale[:unit_dims] = 1.0
        self.change_scale.copy_(scale)

    def rollout(self, state: Tensor, actions: Tensor) -> Tensor:
        """Every member's prediction along a sequence: state (N, D) or (E, N, D), actions (N, H, A) or
        (E, N, H, A) -> states (E, N, H, D) after each action."""
        e = self.members
        s = state.expand(e, *state.shape[-2:]) if state.dim() == 2 else state
        a = actions.expand(e, *actions.shape[-3:]) if actions.dim() == 3 else actions
        out = []
        for h in range(a.shape[2]):
            s = self(s, a[:, :, h])
            out.append(s)
        return torch.stack(out, dim=2)
