"""Planning time of the `mpc` policy per control step, one env, one CPU thread: the default settings and how the
time grows with the number of samples and the horizon. The target: at most 33 ms (real time at 30 Hz).

    .venv/bin/python benchmarks/mpc_speed.py [--checkpoint DIR] [--out results/mpc/speed.md]

Without a checkpoint the networks have their initial weights (the time does not depend on them). Timings on a
shared machine are noisy: read the ratios within one run.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

import lerobot_lfp

lerobot_lfp.register()

from lerobot.configs.types import FeatureType, PolicyFeature  # noqa: E402

from lerobot_lfp.envs.scene import STATE_DIM  # noqa: E402
from lerobot_lfp.policies.mpc.configuration_mpc import MPCConfig  # noqa: E402
from lerobot_lfp.policies.mpc.modeling_mpc import MPCPolicy  # noqa: E402

FEATURES = {"observation.state": PolicyFeature(type=FeatureType.STATE, shape=(STATE_DIM,))}
OUTPUTS = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(8,))}


def make_policy(checkpoint: str | None, **fields) -> MPCPolicy:
    if checkpoint:
        policy = MPCPolicy.from_pretrained(checkpoint)
        for k, v in fields.items():
            setattr(policy.config, k, v)
        return policy
    cfg = MPCConfig(device="cpu", **fields)
    cfg.input_features, cfg.output_features = dict(FEATURES), dict(OUTPUTS)
    policy = MPCPolicy(cfg)
    policy.model.change_scale.fill_(0.01)
    return policy


def pixel_policy(config: Path) -> MPCPolicy:
    """The pixel variant at a config file's policy settings (its cameras at the env's image size), initial weights."""
    import json

    raw = json.loads(config.read_text())
    fields = {k: tuple(v) if k == "model_hidden_dims" else v for k, v in raw["policy"].items() if k != "type"}
    size = raw["env"]["image_size"]
    cfg = MPCConfig(**{**fields, "device": "cpu"})
    cameras = {k: PolicyFeature(type=FeatureType.VISUAL, shape=(3, size, size)) for k in cfg.image_keys}
    cfg.input_features, cfg.output_features = {**FEATURES, **cameras}, dict(OUTPUTS)
    policy = MPCPolicy(cfg)
    policy.model.change_scale.fill_(0.01)
    return policy


def ms_per_plan(policy: MPCPolicy, repeats: int = 30) -> float:
    """The policy's own measurement (`MPCPolicy.planning_ms`, which the study reports too)."""
    torch.manual_seed(0)
    return policy.planning_ms(repeats=repeats)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", default=None)
    ap.add_argument("--out", type=Path, default=Path("results/mpc/speed.md"))
    ap.add_argument("--pixel-config", type=Path, default=Path("configs/mpc_pixels.json"))
    args = ap.parse_args()
    torch.set_num_threads(1)
    default = MPCConfig()
    lines = ["# mpc: planning time per control step (one env, one thread)", "",
             "Measured by `.venv/bin/python benchmarks/mpc_speed.py`. Default settings: "
             f"{default.ensemble_size} members of {list(default.model_hidden_dims)}, {default.num_samples} samples, "
             f"horizon {default.horizon}, {default.num_iterations} CEM rounds.", ""]
    t = ms_per_plan(make_policy(args.checkpoint))
    lines += [f"Defaults: **{t:.1f} ms** per planning step (target: at most 33 ms).", "",
              "| samples \\ horizon | 5 | 10 | 20 |", "|---|---|---|---|"]
    for n in (64, 96, 128, 256, 512):
        row = [f"{ms_per_plan(make_policy(args.checkpoint, num_samples=n, horizon=h, num_elites=max(1, n // 8))):.1f}"
               for h in (5, 10, 20)]
        lines.append(f"| {n} | " + " | ".join(row) + " |")
    members = [f"{m}: {ms_per_plan(make_policy(args.checkpoint, ensemble_size=m)):.1f} ms" for m in (1, 3, 5, 8)]
    lines += ["", "By ensemble size (defaults otherwise): " + ", ".join(members) + ".", ""]
    pixel = pixel_policy(args.pixel_config)
    c = pixel.config
    lines += [f"Pixel variant at `{args.pixel_config}`'s settings ({len(c.image_keys)} cameras of {c.image_size} px "
              f"encoded to a {c.latent_dim}-d latent, {c.ensemble_size} members of {list(c.model_hidden_dims)}, "
              f"{c.num_samples} samples, horizon {c.horizon}; sized for a GPU): "
              f"**{ms_per_plan(pixel, repeats=10):.1f} ms** per planning step on this CPU.", ""]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
