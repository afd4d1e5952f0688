"""The pixel variant's latent model (`policies/mpc/latent.py`) on a toy scene it must learn: a bright square that
the action moves across a dark image."""

import pytest
import torch

from lerobot_lfp.policies.mpc.dynamics import EnsembleDynamics
from lerobot_lfp.policies.mpc.latent import ImageDecoder, LatentWorld

SIZE = 32


def _square_at(xy: torch.Tensor) -> torch.Tensor:
    """(N, 2) centres in [-1, 1] -> (N, 3, SIZE, SIZE) images of a 6-pixel square there."""
    grid = torch.linspace(-1, 1, SIZE)
    inside_x = (grid[None, :] - xy[:, :1]).abs() < 6 / SIZE
    inside_y = (grid[None, :] - xy[:, 1:]).abs() < 6 / SIZE
    return (inside_y[:, :, None] & inside_x[:, None, :]).float()[:, None].expand(-1, 3, -1, -1).contiguous()


def _windows(n: int, horizon: int, gen: torch.Generator):
    """Windows of a square pushed by 2-D actions: images (n, T, 3, S, S), proprio state (n, T, 1), actions."""
    actions = (torch.rand(n, horizon, 2, generator=gen) - 0.5) * 0.3
    start = (torch.rand(n, 1, 2, generator=gen) - 0.5) * 1.2
    xy = torch.cat([start, start + actions.cumsum(1)], dim=1).clamp(-0.9, 0.9)
    images = _square_at(xy.reshape(-1, 2)).view(n, horizon + 1, 3, SIZE, SIZE)
    state = torch.zeros(n, horizon + 1, 1)
    return {"observation.images.static": images}, state, actions


def test_latent_world_learns_to_predict_a_pushed_square():
    torch.manual_seed(0)
    gen = torch.Generator().manual_seed(0)
    world = LatentWorld(["observation.images.static"], SIZE, latent_dim=16, decoder_size=16)
    dynamics = EnsembleDynamics(2, 16 + 1, 2, (64,))
    dynamics.fit_change_scale(torch.zeros(1, 2, 17), unit_dims=16)  # proprio: the floor; the latent's: 1
    assert torch.equal(dynamics.change_scale[:16], torch.ones(16)) and dynamics.change_scale[16] == 1e-3
    weight = torch.ones(17)
    images, state, actions = _windows(32, 3, gen)
    first = {k: v.mean().item() for k, v in world.losses(dynamics, images, state, actions, weight).items()}
    optimizer = torch.optim.Adam([*world.parameters(), *dynamics.parameters()], lr=1e-3)
    for _ in range(400):
        images, state, actions = _windows(32, 3, gen)
        out = world.losses(dynamics, images, state, actions, weight)
        loss = sum(out[k].mean() for k in ("reconstruction", "prediction", "predicted_reconstruction"))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    images, state, actions = _windows(256, 3, gen)
    with torch.no_grad():
        last = world.losses(dynamics, images, state, actions, weight)
    assert last["reconstruction"].mean() < first["reconstruction"] / 4
    # "Nothing moves", in the same (trained) latent, is the reference the rolled-out prediction must beat.
    assert last["prediction"].mean() < 0.85 * last["no_change"].mean(), (last["prediction"].mean(),
                                                                        last["no_change"].mean())
    assert last["prediction"].shape == (256, 3) and last["predicted_reconstruction"].shape == (256, 3)


def test_latent_world_refuses_bad_sizes():
    with pytest.raises(ValueError, match="decoder_size must be a power of two >= 8, got 12"):
        ImageDecoder(8, 1, 12)
    with pytest.raises(ValueError, match="needs at least one camera"):
        LatentWorld([], SIZE, 8, 16)
    with pytest.raises(ValueError, match="latent_dim must be >= 1, got 0"):
        LatentWorld(["observation.images.static"], SIZE, 0, 16)
