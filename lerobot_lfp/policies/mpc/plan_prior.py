"""LMP's plan proposal as the planner's first proposal distribution: `lerobot-lfp mpc-prior`.

Each planning step draws `prior_samples` latent plans z ~ p(z | s, g) from a trained, memoryless (`policy_network=mlp`)
lmp policy, decodes each into the lmp's action chunk from the current pose, and turns the chunk into the planner's
per-step actions; the planner's first round scores those candidates through the model (beside its warm start)
instead of Gaussian draws, and later rounds refine around the cheapest as usual. So the planner chooses among
behaviours the play policy proposes (hooking a handle, a grasp's timing) by what the model predicts they do.

The prior normalises states with its own dataset statistics; `lerobot-lfp mpc-prior` stores the affine map from the
mpc's normalised state to the prior's (`prior_state_scale`, `prior_state_shift`) in a copy of the mpc policy:

    lerobot-lfp mpc-prior --policy-path outputs/mpc_state/hand30 \\
        --prior-path outputs/long/lmp/checkpoints/015000/pretrained_model --output-dir outputs/mpc_state/lmp_prior
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def check_prior_config(prior_cfg, state_dim: int, path: str) -> None:
    """The prior must be an lmp whose chunk comes from one memoryless forward pass, on the same state."""
    if prior_cfg.type != "lmp":
        raise ValueError(f"the planner's prior must be an lmp policy (its plan proposal); {path} is a "
                         f"{prior_cfg.type!r} policy")
    if prior_cfg.policy_network != "mlp":
        raise ValueError(f"the prior lmp at {path} has policy_network={prior_cfg.policy_network!r}; the planner "
                         "decodes its chunks in one pass, which needs the memoryless 'mlp' network")
    if prior_cfg.velocity_frames:
        raise ValueError(f"the prior lmp at {path} has velocity_frames={prior_cfg.velocity_frames}; the planner "
                         "decodes its chunks from one state, without the motion that led there "
                         "(LMPPolicy.sample_chunks)")
    if prior_cfg.camera_keys:
        raise ValueError(f"the prior lmp at {path} uses cameras {prior_cfg.camera_keys}; mpc plans on state only")
    if prior_cfg.state_dim != state_dim:
        raise ValueError(f"the prior lmp at {path} has a {prior_cfg.state_dim}-D state; this mpc's is {state_dim}-D")


def load_prior(path: str, state_dim: int, device: str = "cpu"):
    """The lmp policy at `path` (a pretrained_model folder), checked for use as the planner's prior."""
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.policies.factory import get_policy_class

    if not Path(path).is_dir():
        raise FileNotFoundError(f"prior_policy_path {path!r} is not a folder; it names the local pretrained_model "
                                "folder of a trained lmp policy")
    cfg = PreTrainedConfig.from_pretrained(path)
    check_prior_config(cfg, state_dim, path)
    cfg.device = str(device)
    policy = get_policy_class("lmp").from_pretrained(path, config=cfg)
    policy.eval()
    return policy


def state_map(mpc_stats: tuple[np.ndarray, np.ndarray], prior_stats: tuple[np.ndarray, np.ndarray]
              ) -> tuple[list[float], list[float]]:
    """(scale, shift) with prior_normalised = mpc_normalised * scale + shift, both MEAN_STD normalisations."""
    (m_mpc, s_mpc), (m_prior, s_prior) = mpc_stats, prior_stats
    if m_mpc.shape != m_prior.shape:
        raise ValueError(f"the mpc's state has {m_mpc.shape[0]} dims and the prior's {m_prior.shape[0]}")
    s_prior = np.maximum(s_prior, 1e-8)
    return (np.maximum(s_mpc, 1e-8) / s_prior).tolist(), ((m_mpc - m_prior) / s_prior).tolist()


def attach(policy_path: str, prior_path: str, output_dir: str, samples: int | None = None) -> Path:
    """Write a copy of the mpc policy at `policy_path` that plans with the lmp at `prior_path` as its prior."""
    from lerobot_lfp.evaluation.runner import load_policy
    from lerobot_lfp.policies.mpc.fit_goal_classifiers import normalizer_stats, save_with_processors

    loaded = load_policy(policy_path, device="cpu")
    cfg = loaded.policy.config
    if cfg.type != "mpc":
        raise ValueError(f"a plan prior is for mpc policies; {policy_path} is a {cfg.type!r} policy")
    if cfg.pixels:
        raise ValueError(f"a plan prior plans on states; {policy_path} is a pixel mpc (image_keys={cfg.image_keys})")
    prior = load_policy(prior_path, device="cpu")
    check_prior_config(prior.policy.config, cfg.state_dim, prior_path)
    scale, shift = state_map(normalizer_stats(loaded.preprocessor), normalizer_stats(prior.preprocessor))
    cfg.prior_policy_path = str(Path(prior.path).resolve())
    cfg.prior_state_scale, cfg.prior_state_shift = scale, shift
    if samples is not None:
        cfg.prior_samples = samples
    cfg.__post_init__()  # the settings' checks
    loaded.policy.attach_prior(prior.policy)
    out = Path(output_dir)
    save_with_processors(loaded, out)
    return out


def add_parser(sub) -> None:
    p = sub.add_parser("mpc-prior", help="plan with an lmp's plan proposal as the mpc planner's first proposal")
    p.add_argument("--policy-path", required=True, help="a trained mpc checkpoint's pretrained_model folder")
    p.add_argument("--prior-path", required=True, help="a trained lmp (policy_network=mlp) pretrained_model folder")
    p.add_argument("--output-dir", required=True, help="where the mpc policy with the prior is written")
    p.add_argument("--samples", type=int, default=None, help="plans drawn from the proposal a planning step")


def run(args: argparse.Namespace) -> int:
    out = attach(args.policy_path, args.prior_path, args.output_dir, args.samples)
    print(f"wrote {out}: mpc planning from {args.prior_path}'s plan proposal")
    return 0
