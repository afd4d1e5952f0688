"""The study's figures (matplotlib, headless)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def per_task_bars(path: Path, per_task: dict[str, dict[str, float]], tasks: list[str]) -> None:
    """Grouped bars: success per task for each policy (the paper's Fig. 6a)."""
    plt = _plt()
    names = list(per_task)
    fig, ax = plt.subplots(figsize=(14, 4.5))
    width = 0.8 / max(1, len(names))
    x = np.arange(len(tasks))
    for i, n in enumerate(names):
        ax.bar(x + i * width, [100 * per_task[n].get(t, np.nan) for t in tasks], width, label=n)
    ax.set_xticks(x + width * (len(names) - 1) / 2, tasks, rotation=45, ha="right", fontsize=8)
    ax.set_ylabel("success (%)")
    ax.set_ylim(0, 100)
    ax.legend(ncols=len(names))
    ax.set_title("Success per task on the seeded test cases")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def lines(path: Path, series: dict[str, tuple[list[float], list[float]]], xlabel: str, ylabel: str, title: str,
          reference: dict[str, float] | None = None) -> None:
    """One line per name (x, y); optional horizontal reference lines."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    for n, (x, y) in series.items():
        ax.plot(x, y, marker="o", label=n)
    for n, y in (reference or {}).items():
        ax.axhline(y, linestyle="--", linewidth=1, color="grey")
        ax.text(ax.get_xlim()[0], y, f" {n}", va="bottom", fontsize=8, color="grey")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def latent_scatter(path: Path, xy: list[list[float]], labels: list[str]) -> None:
    """t-SNE of plan latents: play windows in grey, demos coloured by task (the paper's Fig. 4)."""
    plt = _plt()
    xy_a = np.asarray(xy)
    lab = np.asarray(labels)
    fig, ax = plt.subplots(figsize=(8, 6))
    play = lab == "play"
    ax.scatter(xy_a[play, 0], xy_a[play, 1], s=6, c="lightgrey", label="play windows")
    tasks = sorted(set(lab[~play]))
    cmap = plt.get_cmap("tab20")
    for i, t in enumerate(tasks):
        m = lab == t
        ax.scatter(xy_a[m, 0], xy_a[m, 1], s=18, color=cmap(i % 20), label=t)
    ax.legend(fontsize=6, ncols=2, loc="best")
    ax.set_title("t-SNE of plan-recognition latents")
    ax.set_xticks([])
    ax.set_yticks([])
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
