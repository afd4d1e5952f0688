"""Configuration of `--policy.type=lmp`.

Play-LMP: a seq2seq CVAE. Plan recognition q(z | window) (a bidirectional GRU over the encoded window), plan
proposal p(z | s_current, s_goal) (an MLP), and the play recipe's policy pi(a_t | s_t, s_goal, z) (an MLP predicting
chunks of relative actions with an MSE head and a binary gripper; configs/lmp_paper.json keeps the paper's GRU with
a discretized logistic mixture); loss = action loss + beta * KL(q || p). At run time z is drawn from the proposal
and re-planned every `replan_every` steps (docs/policies.md).
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs.policies import PreTrainedConfig

from lerobot_lfp.policies.common.configuration_lfp import PlayRecipeConfig

PLAN_SAMPLING = ("sample", "mean")


@PreTrainedConfig.register_subclass("lmp")
@dataclass
class LMPConfig(PlayRecipeConfig):
    # The latent plan (the paper uses 256 dims and 2048-unit RNNs; these defaults train on 2 CPU cores).
    latent_dim: int = 32
    recognition_hidden_dim: int = 128
    proposal_hidden_dims: tuple[int, ...] = (256, 256)
    # Plan recognition reads every this-many-th frame of the window (1: all, the paper's), which keeps the play
    # recipe's windows of up to 200 frames cheap.
    recognition_stride: int = 4
    # KL weight, < 1 as in the paper (its 0.01: configs/lmp_paper.json). 0.5 wins on the study's play (beta.jsonl:
    # 56.2 / 56.2% against 0.05's 45.8 / 45.1% at 3,000 steps, training seeds 0 / 1; 66.0 against 52.8% at 6,000).
    beta: float = 0.5
    kl_warmup_steps: int = 0  # beta ramps linearly from 0 over this many optimizer steps
    free_bits: float = 0.0  # nats per window of KL that are not penalised
    # Run-time re-planning period: the paper's 32 (its kappa); 16 = one plan per chunk, what a plan trained at its
    # window's first step (loss_step_position="start") describes. Counted from each env's last plan: a chain's goal
    # change re-plans at once and restarts the chunk, and the two stay in step from there.
    replan_every: int = 16
    # Run time: "sample" draws each plan from the proposal (the paper's), "mean" takes the proposal's mean.
    plan_sampling: str = "sample"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.plan_sampling not in PLAN_SAMPLING:
            raise ValueError(f"plan_sampling {self.plan_sampling!r} is not one of {PLAN_SAMPLING}")
        if self.beta < 0 or self.latent_dim < 1 or self.replan_every < 1 or self.recognition_stride < 1:
            raise ValueError(f"need beta >= 0, latent_dim >= 1, replan_every >= 1, recognition_stride >= 1; got "
                             f"{self.beta}, {self.latent_dim}, {self.replan_every}, {self.recognition_stride}")
