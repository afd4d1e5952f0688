"""The latent plan space (the paper's Fig. 4): plan-recognition means of play windows and of task demos, in 2-D.

Play windows are drawn as the sampler draws them (kappa ~ U[kappa_low, kappa_high]). A demo is longer than the
windows the recognizer saw in training, so each is resampled to kappa_high evenly spaced frames spanning it.
State-only policies: cameras are not encoded here.
"""

from __future__ import annotations

import numpy as np


def _encode(loaded, states: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """(N, K, D) raw state windows with valid lengths -> (N, latent) recognition means."""
    import torch
    from lerobot.utils.constants import OBS_STATE

    normalized = loaded.preprocessor({OBS_STATE: torch.from_numpy(states).float()})[OBS_STATE]
    net = loaded.policy.net
    with torch.no_grad():
        features = net.encode(normalized, {})
        mu, _ = net.recognize(features, torch.from_numpy(lengths).long())
    return mu.cpu().numpy()


def demo_windows(windows, per_task: int, k: int) -> tuple[np.ndarray, list[str]]:
    """Up to `per_task` demos of each task, each resampled to k frames from its first to its last."""
    out, labels, seen = [], [], {}
    state = windows.state.numpy()
    for e0, e1 in zip(windows.episode_from.tolist(), windows.episode_to.tolist(), strict=True):
        task = windows.tasks[int(windows.frame_task_index[e0])]
        if seen.get(task, 0) >= per_task:
            continue
        seen[task] = seen.get(task, 0) + 1
        idx = np.linspace(e0, e1 - 1, k).round().astype(int)
        out.append(state[idx])
        labels.append(task)
    return np.stack(out), labels


def play_windows(windows, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """n windows as the training sampler draws them (padded to kappa_high), with their lengths."""
    rng = np.random.default_rng(seed)
    items = [windows[int(i)] for i in rng.integers(0, len(windows), size=n)]
    from lerobot.utils.constants import OBS_STATE

    return (np.stack([it[OBS_STATE].numpy() for it in items]),
            np.array([int(it["window_length"]) for it in items]))


def latent_map(loaded, play, demos, n_play: int, demos_per_task: int, seed: int) -> dict:
    """2-D t-SNE of play-window and demo latents, with labels (demo task, or "play")."""
    from sklearn.manifold import TSNE

    k = play.kappa_high
    p_states, p_len = play_windows(play, n_play, seed)
    d_states, d_labels = demo_windows(demos, demos_per_task, k)
    z = np.concatenate([_encode(loaded, p_states, p_len), _encode(loaded, d_states, np.full(len(d_states), k))])
    perplexity = float(min(30, max(2, (len(z) - 1) // 3)))
    xy = TSNE(n_components=2, perplexity=perplexity, init="pca", random_state=seed).fit_transform(z)
    return {"xy": xy.round(4).tolist(), "labels": ["play"] * len(p_states) + d_labels,
            "latent_dim": int(z.shape[1]), "play_windows": len(p_states), "demos": len(d_states)}
