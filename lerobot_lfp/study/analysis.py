"""The study's measurements that need no rollouts: coverage of play / demos / random, and the latent map."""

from __future__ import annotations

import json


def _windows(study, kind: str, kappa_low: int = 16, kappa_high: int = 32):
    from lerobot_lfp.data.windows import InMemoryWindows
    from lerobot_lfp.study.presets import REPO_IDS

    return InMemoryWindows.from_lerobot(REPO_IDS[kind], study.data(kind), image_keys=[], kappa_low=kappa_low,
                                        kappa_high=kappa_high, seed=study.p.seed)


def analyse(study) -> dict:
    """Coverage curves and the t-SNE of plan latents; cached in <work>/analysis.json while it is newer than lmp's
    evaluation (a rerun of lmp's jobs in the same work dir picks a new checkpoint, whose latents it maps again)."""
    path = study.work / "analysis.json"
    if path.exists() and path.stat().st_mtime >= study.eval_out("lmp").stat().st_mtime:
        return json.loads(path.read_text())
    from lerobot_lfp.evaluation.runner import load_policy
    from lerobot_lfp.study.coverage import compare, coverage_curve, demo_reset_seconds
    from lerobot_lfp.study.latents import latent_map

    curves = {}
    for kind in ("play", "demos", "random"):
        w = _windows(study, kind)
        curves[kind] = coverage_curve(w.state.numpy(), w.fps)
        if kind == "demos":
            curves["demos_with_resets"] = coverage_curve(w.state.numpy(), w.fps,
                                                         episode_lengths=w.episode_length.tolist(),
                                                         reset_seconds=demo_reset_seconds())
    lmp = json.loads(study.eval_out("lmp").read_text())[0]
    loaded = load_policy(lmp["checkpoint"])
    cfg = loaded.config
    if cfg.camera_keys:  # latents.py encodes state windows; camera windows would need the decoded videos too
        tsne = {"skipped": f"the latent map encodes state-only windows; this lmp also sees {cfg.camera_keys}"}
    else:
        play = _windows(study, "play", cfg.kappa_low, cfg.kappa_high)
        demos = _windows(study, "demos", cfg.kappa_low, cfg.kappa_high)
        tsne = latent_map(loaded, play, demos, study.p.tsne_windows, study.p.tsne_demos_per_task, study.p.seed)
    tsne["checkpoint"] = lmp["checkpoint"]
    out = {"coverage": {"curves": curves, "comparison": compare(curves)}, "latents": tsne}
    path.write_text(json.dumps(out) + "\n")
    return out
