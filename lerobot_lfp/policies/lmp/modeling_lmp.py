"""`lmp` as a LeRobot policy.

Play-LMP: a seq2seq CVAE. Plan recognition q(z | window) (a bidirectional GRU over the encoded window), plan
proposal p(z | s_current, s_goal) (an MLP), and a GRU policy pi(a_t | s_t, s_goal, z) with a discretized logistic
mixture head; loss = action NLL + beta * KL(q || p). At run time z is drawn from the proposal and re-planned every
`replan_every` steps.
"""

from __future__ import annotations

import torch

from lerobot_lfp.policies.common.modeling_lfp import LfpPolicy
from lerobot_lfp.policies.lmp.configuration_lmp import LMPConfig


class LMPPolicy(LfpPolicy):
    config_class = LMPConfig
    name = "lmp"
    use_goal = True
    use_plan = True

    def __init__(self, config: LMPConfig, **kwargs) -> None:
        super().__init__(config, **kwargs)
        self.register_buffer("optimizer_steps", torch.zeros((), dtype=torch.long))

    def update(self) -> None:
        """Called by lerobot-train after every optimizer step: the KL warm-up counts steps, not forward passes."""
        self.optimizer_steps += 1

    def kl_weight(self) -> float:
        warmup = self.config.kl_warmup_steps
        ramp = 1.0 if warmup <= 0 else min(1.0, float(self.optimizer_steps) / warmup)
        return self.config.beta * ramp

    def _kl_term(self, kl: torch.Tensor) -> torch.Tensor:
        return (kl - self.config.free_bits).clamp(min=0.0) if self.config.free_bits > 0 else kl
