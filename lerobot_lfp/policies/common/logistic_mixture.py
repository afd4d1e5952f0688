"""Action heads: the discretized logistic mixture of PixelCNN++ used by Play-LMP, and a small Gaussian head.

Play-LMP (Lynch et al. 2019) models each action dimension independently as a mixture of K logistics,
discretized into `num_bins` bins over [-1, 1] (Salimans et al. 2017, PixelCNN++). A mixture captures the
multimodality of play data that a unimodal Gaussian / MSE head averages away. Actions must be normalized to
[-1, 1] before they reach this module; values outside are clamped, so they land in the edge bins, which
integrate the tails to -inf / +inf.

The likelihood of a continuous action x is the mass of the bin-wide window [x - half_bin, x + half_bin]
(half_bin = 1 / (num_bins - 1)); on the grid of bin centers `bin_centers(num_bins)` these masses sum to 1.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import Tensor, nn

# PixelCNN++ falls back to the mid-point density when CDF(x+hb) - CDF(x-hb) is this small, where the
# difference of two sigmoids loses its precision.
_MIN_CDF_DELTA = 1e-5
# Uniform draws are kept this far from 0 and 1 so that log(u) and log(1 - u) stay finite.
_UNIFORM_EPS = 1e-5


class MixtureParams(NamedTuple):
    """Parameters of a per-dimension logistic mixture, each of shape (..., action_dim, num_mixtures)."""

    logit_probs: Tensor
    means: Tensor
    log_scales: Tensor


def _check_params(params: MixtureParams) -> None:
    shapes = {name: tuple(t.shape) for name, t in zip(MixtureParams._fields, params, strict=True)}
    if len(set(shapes.values())) != 1:
        raise ValueError(f"mixture parameters must share one shape (..., action_dim, num_mixtures), got {shapes}")
    if params.means.dim() < 2:
        raise ValueError(
            f"mixture parameters must have shape (..., action_dim, num_mixtures), got {tuple(params.means.shape)}"
        )


def _check_num_bins(num_bins: int) -> None:
    if num_bins < 2:
        raise ValueError(f"num_bins must be >= 2, got {num_bins}")


def bin_centers(
    num_bins: int = 256, device: torch.device | str | None = None, dtype: torch.dtype | None = None
) -> Tensor:
    """The `num_bins` evenly spaced bin centers over [-1, 1], the grid the discretized likelihood lives on."""
    _check_num_bins(num_bins)
    return torch.linspace(-1.0, 1.0, num_bins, device=device, dtype=dtype)


def quantize(actions: Tensor, num_bins: int = 256) -> Tensor:
    """Snap actions (clamped to [-1, 1]) to the nearest bin center."""
    _check_num_bins(num_bins)
    idx = torch.round((actions.clamp(-1.0, 1.0) + 1.0) * (num_bins - 1) / 2.0)
    return idx * (2.0 / (num_bins - 1)) - 1.0


def discretized_logistic_mixture_log_prob(params: MixtureParams, actions: Tensor, num_bins: int = 256) -> Tensor:
    """Log-likelihood per action dimension, shape (..., action_dim), of PixelCNN++'s discretized mixture.

    The lowest bin takes all mass below it, the highest all mass above it, and interior bins use
    CDF(x + hb) - CDF(x - hb), with the softplus forms for the edges and the mid-point density when the
    difference is too small to compute in floating point.
    """
    _check_params(params)
    _check_num_bins(num_bins)
    expected = tuple(params.means.shape[:-1])
    if tuple(actions.shape) != expected:
        raise ValueError(
            f"actions shape {tuple(actions.shape)} does not match the mixture's (..., action_dim) shape {expected}"
        )
    if not actions.is_floating_point():
        raise ValueError(f"actions must be a floating-point tensor, got dtype {actions.dtype}")

    half_bin = 1.0 / (num_bins - 1)
    x = actions.clamp(-1.0, 1.0).unsqueeze(-1)
    centered = x - params.means
    inv_scale = torch.exp(-params.log_scales)
    plus_in = inv_scale * (centered + half_bin)
    min_in = inv_scale * (centered - half_bin)
    mid_in = inv_scale * centered

    log_cdf_plus = plus_in - F.softplus(plus_in)  # log sigmoid(plus_in): mass of the lowest bin
    log_one_minus_cdf_min = -F.softplus(min_in)  # log(1 - sigmoid(min_in)): mass of the highest bin
    cdf_delta = torch.sigmoid(plus_in) - torch.sigmoid(min_in)
    # log pdf at the bin center times the bin width 2 * half_bin.
    log_pdf_mid = mid_in - params.log_scales - 2.0 * F.softplus(mid_in) + math.log(2.0 * half_bin)
    log_interior = torch.where(cdf_delta > _MIN_CDF_DELTA, torch.log(cdf_delta.clamp(min=1e-12)), log_pdf_mid)
    log_probs = torch.where(
        x < -1.0 + half_bin,
        log_cdf_plus,
        torch.where(x > 1.0 - half_bin, log_one_minus_cdf_min, log_interior),
    )
    return torch.logsumexp(log_probs + F.log_softmax(params.logit_probs, dim=-1), dim=-1)


def sample(params: MixtureParams, generator: torch.Generator | None = None, temperature: float = 1.0) -> Tensor:
    """Draw actions, shape (..., action_dim), in [-1, 1].

    A component is picked per dimension by Gumbel-max on the logits, then a logistic is sampled by its
    inverse CDF. `temperature` divides the logits and multiplies the scales: 1 samples the model's
    distribution, values towards 0 approach `mode`.
    """
    _check_params(params)
    if not temperature > 0:
        raise ValueError(f"temperature must be > 0 (use mode() for deterministic actions), got {temperature}")
    logits = params.logit_probs

    def uniform() -> Tensor:
        u = torch.rand(logits.shape, generator=generator, device=logits.device, dtype=logits.dtype)
        return u.clamp(_UNIFORM_EPS, 1.0 - _UNIFORM_EPS)

    gumbel = -torch.log(-torch.log(uniform()))
    component = torch.argmax(logits / temperature + gumbel, dim=-1, keepdim=True)
    mean = params.means.gather(-1, component).squeeze(-1)
    log_scale = params.log_scales.gather(-1, component).squeeze(-1)
    u = uniform()[..., 0]
    x = mean + torch.exp(log_scale) * temperature * (torch.log(u) - torch.log1p(-u))
    return x.clamp(-1.0, 1.0)


def mode(params: MixtureParams) -> Tensor:
    """Deterministic actions, shape (..., action_dim): the mean of each dimension's most likely component."""
    _check_params(params)
    component = torch.argmax(params.logit_probs, dim=-1, keepdim=True)
    return params.means.gather(-1, component).squeeze(-1).clamp(-1.0, 1.0)


class LogisticMixtureHead(nn.Module):
    """Linear map from features to a discretized logistic mixture over each action dimension."""

    def __init__(
        self,
        input_dim: int,
        action_dim: int,
        num_mixtures: int = 10,
        num_bins: int = 256,
        log_scale_min: float = -7.0,
        init_log_scale: float = 0.0,
        init_mean_spread: float = 0.8,
    ) -> None:
        super().__init__()
        for name, value in (("input_dim", input_dim), ("action_dim", action_dim), ("num_mixtures", num_mixtures)):
            if value < 1:
                raise ValueError(f"{name} must be >= 1, got {value}")
        _check_num_bins(num_bins)
        self.action_dim = action_dim
        self.num_mixtures = num_mixtures
        self.num_bins = num_bins
        self.log_scale_min = log_scale_min
        if not 0.0 <= init_mean_spread < 1.0:
            raise ValueError(f"init_mean_spread must be in [0, 1), got {init_mean_spread}")
        self.proj = nn.Linear(input_dim, 3 * action_dim * num_mixtures)
        # Spread the initial component means over (-spread, spread) so the components start apart instead of
        # collapsing, each with scale exp(init_log_scale) (PixelCNN++'s 0: each component spans the range).
        with torch.no_grad():
            bias = self.proj.bias.view(action_dim, 3, num_mixtures)
            if num_mixtures > 1:
                bias[:, 1] = torch.atanh(torch.linspace(-init_mean_spread, init_mean_spread, num_mixtures))
            bias[:, 2] = init_log_scale

    def forward(self, features: Tensor) -> MixtureParams:
        """features (..., input_dim) -> MixtureParams with tensors of shape (..., action_dim, num_mixtures)."""
        out = self.proj(features).unflatten(-1, (self.action_dim, 3, self.num_mixtures))
        logit_probs, raw_means, raw_log_scales = out.unbind(dim=-2)
        return MixtureParams(
            logit_probs=logit_probs,
            means=torch.tanh(raw_means),
            log_scales=raw_log_scales.clamp(min=self.log_scale_min),
        )

    def log_prob(self, params: MixtureParams, actions: Tensor) -> Tensor:
        """Per-dimension log-likelihood (..., action_dim) with this head's number of bins."""
        return discretized_logistic_mixture_log_prob(params, actions, num_bins=self.num_bins)


class GaussianParams(NamedTuple):
    """A diagonal Gaussian over actions: `mean` and `log_std`, each of shape (..., action_dim)."""

    mean: Tensor
    log_std: Tensor


def gaussian_log_prob(params: GaussianParams, actions: Tensor) -> Tensor:
    """Per-dimension log density (..., action_dim) of actions under a diagonal Gaussian."""
    if tuple(actions.shape) != tuple(params.mean.shape):
        raise ValueError(
            f"actions shape {tuple(actions.shape)} does not match the Gaussian's shape {tuple(params.mean.shape)}"
        )
    z = (actions - params.mean) * torch.exp(-params.log_std)
    return -0.5 * z.pow(2) - params.log_std - 0.5 * math.log(2.0 * math.pi)


class GaussianHead(nn.Module):
    """Linear map to a diagonal Gaussian; policies trained with MSE use only its `mean`."""

    def __init__(self, input_dim: int, action_dim: int, log_std_min: float = -7.0, log_std_max: float = 2.0) -> None:
        super().__init__()
        for name, value in (("input_dim", input_dim), ("action_dim", action_dim)):
            if value < 1:
                raise ValueError(f"{name} must be >= 1, got {value}")
        if not log_std_min < log_std_max:
            raise ValueError(f"log_std_min must be < log_std_max, got {log_std_min} and {log_std_max}")
        self.action_dim = action_dim
        self.log_std_min = log_std_min
        self.log_std_max = log_std_max
        self.proj = nn.Linear(input_dim, 2 * action_dim)

    def forward(self, features: Tensor) -> GaussianParams:
        """features (..., input_dim) -> GaussianParams with mean and clamped log_std of shape (..., action_dim)."""
        mean, log_std = self.proj(features).chunk(2, dim=-1)
        return GaussianParams(mean=mean, log_std=log_std.clamp(self.log_std_min, self.log_std_max))

    @staticmethod
    def log_prob(params: GaussianParams, actions: Tensor) -> Tensor:
        """Per-dimension log density (..., action_dim)."""
        return gaussian_log_prob(params, actions)
