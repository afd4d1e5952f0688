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

    @property
    def samples_at_run_time(self) -> bool:
        return self.config.plan_sampling == "sample" or super().samples_at_run_time

    def reset(self) -> None:
        super().reset()
        self._plan: torch.Tensor | None = None
        self._plan_age: torch.Tensor | None = None  # (B,): steps since each row's plan was drawn
        # The latest re-plan ({"step", "z", "mean", "std"}), kept for the rerun recorder (`lerobot_lfp.viz`).
        self.last_plan: dict[str, torch.Tensor | int] | None = None

    def _run_time_plan(self, current: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """z drawn from the proposal (or its mean, `plan_sampling="mean"`), re-drawn `replan_every` steps after a
        row's last draw, and at once for a row whose goal changed (a chain's next goal).

        Each row keeps its own clock: a goal change restarts that row's chunk as well as its plan, so counting from
        the last draw keeps the two in step (a plan drawn at the state its chunk starts from, as in training)
        instead of re-drawing on the episode's clock, mid-chunk."""
        b = current.shape[0]
        fresh = self._plan is None or self._plan.shape[0] != b
        if fresh:
            self._plan_age = torch.zeros(b, dtype=torch.long, device=current.device)
            due = torch.ones(b, dtype=torch.bool, device=current.device)
        else:
            due = self._plan_age >= self.config.replan_every
            if self._goal_changed is not None:
                due = due | self._goal_changed
        if bool(due.any()):
            mu, log_std = self.net.propose(current, goal)
            z = mu if self.config.plan_sampling == "mean" else mu + log_std.exp() * torch.randn_like(mu)
            self._plan = z if fresh else torch.where(due[:, None], z, self._plan)
            self._plan_age = torch.where(due, torch.zeros_like(self._plan_age), self._plan_age)
            self.last_plan = {"step": self._steps, "z": self._plan, "mean": mu, "std": log_std.exp()}
        self._plan_age = self._plan_age + 1
        return self._plan

    @torch.no_grad()
    def sample_chunks(self, current: torch.Tensor, goal: torch.Tensor, ee_pose: torch.Tensor, samples: int,
                      generator: torch.Generator | None = None) -> torch.Tensor:
        """(B, D) normalised state and goal, (B, 7) raw pose -> (B, samples, chunk_size, A) absolute commands: one
        chunk per plan z ~ p(z | s, g), for a planner choosing among them (`lerobot-lfp mpc-prior`). Needs the
        memoryless network (`policy_network=mlp`) and no motion input: a chunk comes from this state alone."""
        if self.config.policy_network != "mlp" or self.net.use_velocity or self.config.camera_keys:
            raise ValueError("sample_chunks decodes chunks from one state: it needs policy_network='mlp', no "
                             f"velocity_frames and no cameras; this lmp has policy_network="
                             f"{self.config.policy_network!r}, velocity_frames={self.config.velocity_frames}, "
                             f"cameras {self.config.camera_keys}")
        b = current.shape[0]
        s, g = current.repeat_interleave(samples, 0), goal.repeat_interleave(samples, 0)
        features = self.net.encode(s[:, None], {})
        goal_features = self.net.encode(g[:, None], {})[:, 0]
        mu, log_std = self.net.propose(features[:, 0], goal_features)
        z = mu + log_std.exp() * torch.randn(mu.shape, generator=generator, dtype=mu.dtype, device=mu.device)
        difference = self._difference(g - s)[:, None] if self.net.use_difference else None
        hidden, _ = self.net.rnn(self.net.policy_step_inputs(features, goal_features, z, None, difference))
        chunk = self._decode(hidden, ee_pose.repeat_interleave(samples, 0)[:, None])
        return chunk.view(b, samples, *chunk.shape[1:])

    def update(self) -> None:
        """Called by lerobot-train after every optimizer step: the KL warm-up counts steps, not forward passes."""
        self.optimizer_steps += 1

    def kl_weight(self) -> float:
        warmup = self.config.kl_warmup_steps
        ramp = 1.0 if warmup <= 0 else min(1.0, float(self.optimizer_steps) / warmup)
        return self.config.beta * ramp

    def _kl_term(self, kl: torch.Tensor) -> torch.Tensor:
        return (kl - self.config.free_bits).clamp(min=0.0) if self.config.free_bits > 0 else kl
