"""Shared network pieces: the discretized logistic mixture head against an independent float64 computation,
its sampler against the exact bin probabilities, and the observation encoders' shapes and keypoints."""

from __future__ import annotations

import math
import re

import pytest
import torch

from lerobot_lfp.policies.common.encoders import MLP, ImageEncoder, PerceptionEncoder, SpatialSoftmax
from lerobot_lfp.policies.common.logistic_mixture import (
    GaussianHead,
    LogisticMixtureHead,
    MixtureParams,
    bin_centers,
    discretized_logistic_mixture_log_prob,
    mode,
    quantize,
    sample,
)


def _sigmoid(z: float) -> float:
    return 1.0 / (1.0 + math.exp(-z)) if z >= 0 else math.exp(z) / (1.0 + math.exp(z))


def _reference_bin_prob(logits: list[float], means: list[float], scales: list[float], i: int, n: int) -> float:
    """Mass of bin i of n under a 1-D logistic mixture, from the logistic CDF in plain float64 math."""
    c = -1.0 + 2.0 * i / (n - 1)
    hb = 1.0 / (n - 1)
    m = max(logits)
    w = [math.exp(lg - m) for lg in logits]
    total = sum(w)
    p = 0.0
    for wk, mu, s in zip(w, means, scales, strict=True):
        lo, hi = (c - hb - mu) / s, (c + hb - mu) / s
        if c > mu:  # right of the mean: difference of survival functions 1 - CDF stays accurate in the tail
            mass = (1.0 if i == 0 else _sigmoid(-lo)) - (0.0 if i == n - 1 else _sigmoid(-hi))
        else:
            mass = (1.0 if i == n - 1 else _sigmoid(hi)) - (0.0 if i == 0 else _sigmoid(lo))
        p += wk / total * mass
    return p


def _random_params(shape: tuple[int, ...], k: int, seed: int, dtype=torch.float64) -> MixtureParams:
    g = torch.Generator().manual_seed(seed)
    return MixtureParams(
        logit_probs=torch.randn(*shape, k, generator=g, dtype=dtype),
        means=torch.rand(*shape, k, generator=g, dtype=dtype) * 1.8 - 0.9,
        log_scales=torch.rand(*shape, k, generator=g, dtype=dtype) * 2.5 - 3.0,  # scales in ~[0.05, 0.6]
    )


@pytest.mark.parametrize("num_bins", [16, 256])
def test_log_prob_matches_reference_cdf(num_bins: int) -> None:
    action_dim, k = 3, 4
    params = _random_params((action_dim,), k, seed=num_bins)
    bins = [0, 1, num_bins // 3, num_bins // 2, num_bins - 2, num_bins - 1]  # both edges and interior
    for i in bins:
        x = torch.full((action_dim,), -1.0 + 2.0 * i / (num_bins - 1), dtype=torch.float64)
        got = discretized_logistic_mixture_log_prob(params, x, num_bins=num_bins).exp()
        for d in range(action_dim):
            want = _reference_bin_prob(
                params.logit_probs[d].tolist(),
                params.means[d].tolist(),
                params.log_scales[d].exp().tolist(),
                i,
                num_bins,
            )
            # abs: components whose bin mass is < 1e-5 use PixelCNN++'s mid-point density, an approximation.
            assert got[d].item() == pytest.approx(want, rel=1e-6, abs=1e-6), (i, d)


@pytest.mark.parametrize("num_bins", [16, 256])
def test_bin_probabilities_sum_to_one(num_bins: int) -> None:
    action_dim, k = 5, 3
    params = _random_params((action_dim,), k, seed=7 + num_bins)
    grid = bin_centers(num_bins, dtype=torch.float64)[:, None].expand(num_bins, action_dim)
    expanded = MixtureParams(*(t.expand(num_bins, action_dim, k) for t in params))
    probs = discretized_logistic_mixture_log_prob(expanded, grid, num_bins=num_bins).exp()
    torch.testing.assert_close(probs.sum(0), torch.ones(action_dim, dtype=torch.float64), atol=1e-6, rtol=0)


def test_log_prob_edges_clamp_and_tails_are_stable() -> None:
    params = MixtureParams(
        logit_probs=torch.zeros(1, 1), means=torch.zeros(1, 1), log_scales=torch.full((1, 1), math.log(0.05))
    )
    # Values beyond [-1, 1] count as the edge bins.
    for beyond, edge in ((1.7, 1.0), (-3.0, -1.0)):
        torch.testing.assert_close(
            discretized_logistic_mixture_log_prob(params, torch.tensor([beyond])),
            discretized_logistic_mixture_log_prob(params, torch.tensor([edge])),
        )
    # Far in the tail, float32 sigmoids both round to 1; the mid-point fallback must still be accurate.
    x = 0.8
    lp = discretized_logistic_mixture_log_prob(params, torch.tensor([x])).item()
    hb = 1.0 / 255
    exact = math.log(_sigmoid(-(x - hb) / 0.05) - _sigmoid(-(x + hb) / 0.05))
    assert math.isfinite(lp)
    assert lp == pytest.approx(exact, rel=1e-3)


def test_sampling_matches_bin_probabilities() -> None:
    n = 32
    params = MixtureParams(
        logit_probs=torch.tensor([[0.4, -0.3]]),
        means=torch.tensor([[-0.5, 0.6]]),
        log_scales=torch.tensor([[math.log(0.1), math.log(0.2)]]),
    )
    num_samples = 20_000
    many = MixtureParams(*(t.expand(num_samples, 1, 2) for t in params))
    draws = sample(many, generator=torch.Generator().manual_seed(0))
    assert draws.shape == (num_samples, 1)
    assert draws.min() >= -1.0 and draws.max() <= 1.0
    idx = torch.round((draws[:, 0] + 1.0) * (n - 1) / 2.0).long()
    hist = torch.bincount(idx, minlength=n).double() / num_samples
    exact = torch.tensor(
        [_reference_bin_prob([0.4, -0.3], [-0.5, 0.6], [0.1, 0.2], i, n) for i in range(n)], dtype=torch.float64
    )
    assert exact.sum().item() == pytest.approx(1.0, abs=1e-9)
    tv = 0.5 * (hist - exact).abs().sum().item()
    assert tv < 0.03, tv
    # Same seed, same draws.
    again = sample(many, generator=torch.Generator().manual_seed(0))
    torch.testing.assert_close(draws, again)


def test_mode_is_mean_of_most_likely_component_and_temperature_checked() -> None:
    params = _random_params((4, 3), 5, seed=3, dtype=torch.float32)
    best = params.logit_probs.argmax(-1, keepdim=True)
    torch.testing.assert_close(mode(params), params.means.gather(-1, best).squeeze(-1))
    assert sample(params, temperature=0.5).shape == (4, 3)
    with pytest.raises(ValueError, match="temperature"):
        sample(params, temperature=0.0)


def test_head_shapes_gradients_and_bad_shape() -> None:
    torch.manual_seed(0)
    head = LogisticMixtureHead(input_dim=16, action_dim=4, num_mixtures=5)
    features = torch.randn(2, 3, 16, requires_grad=True)
    params = head(features)
    for t in params:
        assert t.shape == (2, 3, 4, 5)
    assert params.means.abs().max() <= 1.0
    assert params.log_scales.min() >= head.log_scale_min
    actions = torch.rand(2, 3, 4) * 2 - 1
    actions[0, 0] = torch.tensor([-1.0, 1.0, 0.0, 0.999])  # edge bins get gradients too
    log_prob = head.log_prob(params, actions)
    assert log_prob.shape == (2, 3, 4) and torch.isfinite(log_prob).all()
    (-log_prob.mean()).backward()
    grads = [p.grad for p in head.parameters()] + [features.grad]
    assert all(g is not None and torch.isfinite(g).all() and g.abs().sum() > 0 for g in grads)

    with pytest.raises(ValueError, match=re.escape("(2, 3, 5)") + ".*" + re.escape("(2, 3, 4)")):
        head.log_prob(params, torch.zeros(2, 3, 5))


def test_quantize_snaps_to_grid() -> None:
    grid = bin_centers(16)
    torch.testing.assert_close(quantize(grid + 0.01, 16), grid.clamp(max=1.0))
    assert quantize(torch.tensor([5.0, -5.0]), 16).tolist() == [1.0, -1.0]


def test_gaussian_head() -> None:
    head = GaussianHead(8, 3)
    params = head(torch.randn(5, 8))
    assert params.mean.shape == params.log_std.shape == (5, 3)
    actions = torch.randn(5, 3)
    want = torch.distributions.Normal(params.mean, params.log_std.exp()).log_prob(actions)
    torch.testing.assert_close(head.log_prob(params, actions), want)
    with pytest.raises(ValueError, match=re.escape("(5, 2)")):
        head.log_prob(params, torch.zeros(5, 2))


def test_mlp() -> None:
    mlp = MLP(6, (32, 32), 4, activation=torch.nn.Tanh, layer_norm=True)
    assert mlp(torch.randn(2, 7, 6)).shape == (2, 7, 4)
    assert sum(isinstance(m, torch.nn.LayerNorm) for m in mlp) == 2
    assert len(MLP(6, (), 4)) == 1


def test_spatial_softmax_range_and_hot_pixel() -> None:
    ss = SpatialSoftmax(3)
    out = ss(torch.randn(2, 3, 9, 13) * 5)
    assert out.shape == (2, 6) and out.abs().max() <= 1.0
    h, w = 9, 13
    feats = torch.zeros(1, 3, h, w)
    hot = [(0, 0), (4, 10), (8, 12)]  # (row, col) per channel
    for c, (r, col) in enumerate(hot):
        feats[0, c, r, col] = 50.0
    kp = ss(feats).view(3, 2)
    for c, (r, col) in enumerate(hot):
        assert kp[c, 0].item() == pytest.approx(-1 + 2 * col / (w - 1), abs=1e-4)  # x along the width
        assert kp[c, 1].item() == pytest.approx(-1 + 2 * r / (h - 1), abs=1e-4)  # y along the height
    assert SpatialSoftmax(8, num_keypoints=4)(torch.randn(2, 8, 5, 5)).shape == (2, 8)


def test_image_encoder_sizes() -> None:
    enc = ImageEncoder(image_size=64, channels=(8, 16, 32), out_dim=24)
    assert enc(torch.rand(2, 3, 64, 64)).shape == (2, 24)
    assert enc(torch.rand(2, 3, 16, 20)).shape == (2, 24)
    with pytest.raises(ValueError, match="16x16"):
        enc(torch.rand(2, 3, 8, 64))
    with pytest.raises(ValueError, match=re.escape("(2, 1, 64, 64)")):
        enc(torch.rand(2, 1, 64, 64))


def test_perception_encoder_shapes() -> None:
    keys = ["observation.images.front", "observation.images.wrist"]
    enc = PerceptionEncoder(state_dim=10, image_keys=keys, image_size=64, state_hidden=(32,), state_out=16, image_out=8)
    assert enc.output_dim == 16 + 2 * 8
    b, t = 2, 3
    images = {k: torch.rand(b, t, 3, 64, 64) for k in keys}
    out = enc(torch.randn(b, t, 10), images)
    assert out.shape == (b, t, enc.output_dim)
    # Flattening (B, T) must not mix samples: entry (1, 2) equals encoding that sample alone.
    state = torch.randn(b, t, 10)
    alone = enc(state[1, 2][None], {k: v[1, 2][None] for k, v in images.items()})
    assert alone.shape == (1, enc.output_dim)
    torch.testing.assert_close(enc(state, images)[1, 2], alone[0])
    with pytest.raises(ValueError, match="wrist"):
        enc(torch.randn(b, t, 10), {keys[0]: images[keys[0]]})

    state_only = PerceptionEncoder(state_dim=10, image_keys=[], image_size=64)
    assert state_only.output_dim == 64
    assert state_only(torch.randn(4, 10)).shape == (4, 64)
    assert state_only(torch.randn(4, 5, 10), {}).shape == (4, 5, 64)

    # state_out=0: the state itself (the reference MLP's inputs), cameras still encoded after it
    raw = PerceptionEncoder(state_dim=10, image_keys=keys[:1], image_size=64, state_out=0, image_out=8)
    assert raw.output_dim == 10 + 8
    state = torch.randn(b, t, 10)
    out = raw(state, {keys[0]: images[keys[0]]})
    assert out.shape == (b, t, 18)
    torch.testing.assert_close(out[..., :10], state)
    with pytest.raises(ValueError, match="state_out must be >= 0"):
        PerceptionEncoder(state_dim=10, image_keys=[], image_size=64, state_out=-1)


# ----- the chunk-wide Gaussian mixture (action_head="gmm") -----------------------------------------------------
def test_gaussian_mixture_log_prob_matches_torch_distributions_and_masks() -> None:
    from lerobot_lfp.policies.common.gaussian_mixture import GaussianMixtureParams, gaussian_mixture_log_prob

    g = torch.Generator().manual_seed(0)
    logits, means = torch.randn(4, 3, generator=g), torch.randn(4, 3, 6, generator=g)
    log_stds = 0.3 * torch.randn(4, 3, 6, generator=g)
    x = torch.randn(4, 6, generator=g)
    ref = torch.distributions.MixtureSameFamily(
        torch.distributions.Categorical(logits=logits),
        torch.distributions.Independent(torch.distributions.Normal(means, log_stds.exp()), 1))
    params = GaussianMixtureParams(logits, means, log_stds)
    torch.testing.assert_close(gaussian_mixture_log_prob(params, x), ref.log_prob(x))
    mask = torch.tensor([True] * 4 + [False] * 2).expand(4, 6)
    moved = x.clone()
    moved[:, 4:] += 100.0  # masked entries: any value gives the same density
    torch.testing.assert_close(gaussian_mixture_log_prob(params, moved, mask),
                               gaussian_mixture_log_prob(params, x, mask))
    marginal = torch.distributions.MixtureSameFamily(
        torch.distributions.Categorical(logits=logits),
        torch.distributions.Independent(torch.distributions.Normal(means[..., :4], log_stds[..., :4].exp()), 1))
    torch.testing.assert_close(gaussian_mixture_log_prob(params, x, mask), marginal.log_prob(x[:, :4]))
    with pytest.raises(ValueError, match="targets have shape"):
        gaussian_mixture_log_prob(params, torch.zeros(4, 5))


def test_gaussian_mixture_choice_and_errors() -> None:
    from lerobot_lfp.policies.common.gaussian_mixture import (
        GaussianMixtureHead,
        GaussianMixtureParams,
        choose_component_mean,
    )

    means = torch.arange(12.0).view(1, 3, 4)
    params = GaussianMixtureParams(torch.tensor([[0.0, 5.0, 1.0]]), means, torch.zeros(1, 3, 4))
    torch.testing.assert_close(choose_component_mean(params, "mode"), means[:, 1])
    one_hot = GaussianMixtureParams(torch.tensor([[-1e9, -1e9, 0.0]]), means, torch.zeros(1, 3, 4))
    torch.testing.assert_close(choose_component_mean(one_hot, "sample"), means[:, 2])
    with pytest.raises(ValueError, match="'mean' is not 'mode' or 'sample'"):
        choose_component_mean(params, "mean")
    with pytest.raises(ValueError, match="temperature must be > 0"):
        choose_component_mean(params, "sample", temperature=0.0)
    head = GaussianMixtureHead(8, 4, 3, min_std=0.05)
    out = head(torch.randn(2, 5, 8))
    assert out.logits.shape == (2, 5, 3) and out.means.shape == out.log_stds.shape == (2, 5, 3, 4)
    assert bool((out.log_stds.exp() >= 0.05).all())
    with pytest.raises(ValueError, match="min_std must be > 0, got 0"):
        GaussianMixtureHead(8, 4, 3, min_std=0)


def test_gaussian_mixture_keeps_two_modes_that_mse_averages() -> None:
    """One input, targets +1 or -1 at random: the mixture's likeliest mean lands on a mode, MSE's output on 0."""
    from lerobot_lfp.policies.common.gaussian_mixture import (
        GaussianMixtureHead,
        choose_component_mean,
        gaussian_mixture_log_prob,
    )

    torch.manual_seed(0)
    head = GaussianMixtureHead(4, 2, 2, min_std=0.01)
    mse = torch.nn.Linear(4, 2)
    opt = torch.optim.Adam([*head.parameters(), *mse.parameters()], lr=0.05)
    x = torch.ones(256, 4)
    for _ in range(300):
        y = torch.where(torch.rand(256, 1) < 0.5, -1.0, 1.0).expand(256, 2)
        loss = -gaussian_mixture_log_prob(head(x), y).mean() + ((mse(x) - y) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        chosen = choose_component_mean(head(x[:1]), "mode")
        assert float((chosen.abs() - 1).abs().max()) < 0.05, chosen
        assert float(mse(x[:1]).abs().max()) < 0.2
