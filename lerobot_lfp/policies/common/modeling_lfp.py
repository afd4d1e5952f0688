"""The network and LeRobot policy shared by lmp, gcbc, bc and mtbc: they differ only in what the RNN policy
is conditioned on (goal, latent plan, task id), so one module builds all four from switches.

Training batches are windows of `window_frames` = kappa_high + 1 frames (`observation.state` (B, K, D),
cameras (B, K, 3, H, W), `action` (B, K, A), `action_is_pad` (B, K)). A window that ends in padding was cut
by a sampler (`InMemoryWindows`): its kappa is its unpadded length. A window without padding (LeRobot's own
loader) gets kappa ~ U{kappa_low..kappa_high} drawn here. Frame kappa - 1 is the hindsight goal and steps
past kappa are masked out of the loss. At run time the goal arrives stacked as a second frame onto the state
and each camera (see `processor_lfp.StackGoalProcessorStep`). What the head predicts (absolute or relative
actions, the gripper as a binary logit or not) is `action_codec`'s business. With `chunk_size` H > 1 every step
predicts its next H actions (ACT's action chunks, each seen from that step's pose), and at run time the policy
executes `n_action_steps` of a chunk before taking the next one.
"""

from __future__ import annotations

import logging
import warnings

import numpy as np
import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION, OBS_IMAGES, OBS_STATE
from torch import Tensor, nn

from lerobot_lfp.data.scene_changes import mix_short_windows, object_thresholds, scene_change_horizons
from lerobot_lfp.policies.common.action_codec import ActionCodec
from lerobot_lfp.policies.common.configuration_lfp import LfpConfig
from lerobot_lfp.policies.common.dataset_fit import fit_to_dataset
from lerobot_lfp.policies.common.encoders import MLP, PerceptionEncoder
from lerobot_lfp.policies.common.gaussian_mixture import (
    GaussianMixtureHead,
    choose_component_mean,
    gaussian_mixture_log_prob,
)
from lerobot_lfp.policies.common.logistic_mixture import (
    LogisticMixtureHead,
    discretized_logistic_mixture_log_prob,
    mode,
    sample,
)
from lerobot_lfp.policies.common.processor_lfp import EE_POSE
from lerobot_lfp.policies.common.state_names import (
    LIGHT_PREFIXES,
    default_goal_ignore,
    pixel_proprio_index,
    policy_state_names,
    state_name_index,
)
from lerobot_lfp.policies.common.task_index import task_indices
from lerobot_lfp.vision.embedding_cache import embedding_key
from lerobot_lfp.vision.encoder import make_vision_encoder


def window_lengths(valid: Tensor, kappa_low: int, kappa_high: int, generator: torch.Generator | None = None,
                   caps: Tensor | None = None) -> Tensor:
    """Each window's kappa: its unpadded length if it ends in padding, else a draw from U{kappa_low..kappa_high}
    (..min(kappa_high, caps) with per-window `caps` (B,), e.g. scene-change horizons).

    A padded window was cut by a sampler that drew its kappa already: drawing again would make the effective
    kappa the smaller of two draws, skewed short.
    """
    b, k = valid.shape
    high = torch.full((b,), min(kappa_high, k), dtype=torch.long)
    if caps is not None:
        high = torch.minimum(high, caps.cpu().long()).clamp(min=kappa_low)
    u = torch.rand(b, generator=generator, dtype=torch.float64)
    drawn = kappa_low + (u * (high - kappa_low + 1)).long().clamp(max=high - kappa_low)
    available = valid.long().sum(dim=1).clamp(min=1)
    return torch.where(available < k, available, drawn.to(valid.device))


def step_mask(kappa: Tensor, length: int) -> Tensor:
    """(B, K) bool: True for the first kappa steps of each window."""
    return torch.arange(length, device=kappa.device)[None, :] < kappa[:, None]


def gather_frame(x: Tensor, index: Tensor) -> Tensor:
    """x (B, K, ...) -> (B, ...) at per-row time `index` (B,)."""
    return gather_steps(x, index[:, None]).squeeze(1)


def gather_steps(x: Tensor, steps: Tensor) -> Tensor:
    """x (B, K, ...) -> (B, T, ...) at per-row times `steps` (B, T)."""
    idx = steps.view(*steps.shape, *([1] * (x.dim() - 2))).expand(-1, -1, *x.shape[2:])
    return x.gather(1, idx)


def gather_images(images: dict[str, Tensor], index: Tensor) -> dict[str, Tensor]:
    return {key: gather_frame(v, index) for key, v in images.items()}


def loss_steps(mask: Tensor, n: int, position: str = "uniform") -> Tensor:
    """(B, n) trained steps of each window. "uniform": drawn with replacement from the steps where `mask` (B, K)
    is True; "start": the window's first step, so goal offsets are uniform up to the horizon (the config checks
    the position and that "start" comes with n = 1)."""
    if position == "start":
        return torch.zeros(mask.shape[0], 1, dtype=torch.long, device=mask.device)
    weights = mask.float()
    empty = weights.sum(1) == 0
    weights[empty, 0] = 1.0  # a window with no eligible step (cannot happen for kappa >= kappa_low) keeps step 0
    return torch.multinomial(weights, n, replacement=True)


def normalised_move_thresholds(dataset_meta) -> tuple[np.ndarray, np.ndarray]:
    """The scene-change columns of observation.state and their thresholds in normalised (mean-std) units."""
    names = dataset_meta.features.get(OBS_STATE, {}).get("names") or []
    columns, thresholds = object_thresholds(names)
    std = np.asarray(dataset_meta.stats[OBS_STATE]["std"], dtype=np.float64).reshape(-1)[columns]
    return columns, thresholds / np.maximum(std, 1e-8)


def check_episode_lengths(dataset_meta, config: LfpConfig) -> None:
    """Windows never cross episodes: refuse data whose episodes are all too short for one."""
    lengths = [int(n) for n in dataset_meta.episodes["length"]]
    if not lengths or max(lengths) < config.kappa_low:
        raise ValueError(f"every episode is shorter than kappa_low={config.kappa_low} frames (longest: "
                         f"{max(lengths, default=0)}); lower --policy.kappa_low or record longer episodes")
    short = sum(n < config.window_frames for n in lengths)
    if short:
        logging.getLogger(__name__).warning(
            "%d of %d episodes are shorter than a window (%d frames) and are skipped by LeRobot's sampler",
            short, len(lengths), config.window_frames)


def diagonal_gaussian_kl(mu_q: Tensor, log_std_q: Tensor, mu_p: Tensor, log_std_p: Tensor) -> Tensor:
    """KL(q || p) for diagonal Gaussians, summed over the last dim."""
    var_q, var_p = (2 * log_std_q).exp(), (2 * log_std_p).exp()
    return (log_std_p - log_std_q + (var_q + (mu_q - mu_p) ** 2) / (2 * var_p) - 0.5).sum(-1)


class GaussianFromFeatures(nn.Module):
    """Features -> (mean, log_std) of a diagonal Gaussian over the latent plan."""

    def __init__(self, input_dim: int, latent_dim: int, min_log_std: float = -5.0, max_log_std: float = 2.0,
                 initial_log_std: float = -4.0):
        super().__init__()
        self.out = nn.Linear(input_dim, 2 * latent_dim)
        # Start with narrow plans: unit-variance noise on z would swamp the policy's input early in training.
        with torch.no_grad():
            self.out.bias[latent_dim:] = initial_log_std
        self.min_log_std, self.max_log_std = min_log_std, max_log_std

    def forward(self, x: Tensor) -> tuple[Tensor, Tensor]:
        mu, log_std = self.out(x).chunk(2, dim=-1)
        return mu, log_std.clamp(self.min_log_std, self.max_log_std)


LIGHT_CHANGE_THRESHOLD = 1.0  # normalised units: a light's toggle is 1/std >= 2, no toggle exactly 0
STANDARD_CODEC_SCALE = 4.0  # relative_targets="standard": raw offsets, clamped only past 4 m / 4 rad


@torch.no_grad()
def fit_rms_once(scale: Tensor, values: Tensor, floor: float) -> None:
    """Set a zero `scale` buffer (D,) once, from the first training batch: the RMS of `values` (N, D) per
    dimension, floored. Later calls (and a loaded, fitted scale) leave it alone."""
    if bool(scale.any()) or not len(values):
        return
    scale.copy_(values.pow(2).mean(0).sqrt().clamp(min=floor))


def fitted(scale: Tensor, name: str, option: str) -> Tensor:
    """A scale set by `fit_rms_once`; ones, with a warning, for a policy used before any training step (an untrained
    policy's actions mean nothing either way, and LeRobot's tools may run one, e.g. to check an env)."""
    if not bool(scale.any()):
        warnings.warn(f"this policy's {name} was never fitted ({option}): it has not been trained; using 1",
                      stacklevel=2)
        return torch.ones_like(scale)
    return scale


def make_codec(config: LfpConfig) -> ActionCodec:
    if config.relative_targets == "standard":
        return ActionCodec(config.action_space, config.gripper_head == "binary", STANDARD_CODEC_SCALE,
                           STANDARD_CODEC_SCALE, config.action_dim)
    return ActionCodec(config.action_space, config.gripper_head == "binary", config.relative_position_scale,
                       config.relative_rotation_scale, config.action_dim)


class StepwiseMLP(nn.Module):
    """The memoryless policy network: the same MLP at every step, called like a GRU (outputs, state=None)."""

    def __init__(self, input_dim: int, hidden_dims: tuple[int, ...]) -> None:
        super().__init__()
        if not hidden_dims:
            raise ValueError("policy_mlp_dims must name at least one hidden layer, got ()")
        self.mlp = nn.Sequential(MLP(input_dim, hidden_dims[:-1], hidden_dims[-1]), nn.ReLU())

    def forward(self, x: Tensor, state: None = None) -> tuple[Tensor, None]:
        return self.mlp(x), None


class SequencePolicyNet(nn.Module):
    """Perception encoders + (plan recognition, plan proposal) + RNN policy + action head."""

    def __init__(self, config: LfpConfig, use_goal: bool, use_plan: bool, num_tasks: int = 0):
        super().__init__()
        self.config, self.use_goal, self.use_plan, self.num_tasks = config, use_goal, use_plan, num_tasks
        self.encoder = PerceptionEncoder(
            state_dim=config.state_dim, image_keys=[] if config.uses_vision else config.camera_keys,
            image_size=config.image_size,
            state_hidden=tuple(config.state_hidden_dims), state_out=config.state_embedding_dim,
            image_out=config.image_embedding_dim,
        )
        e = self.encoder.output_dim
        cond = e if use_goal else 0
        self.use_difference = use_goal and config.goal_state_difference
        cond += config.state_dim if self.use_difference else 0
        self.use_velocity = config.velocity_frames > 0
        if config.velocity_dims > config.state_dim:
            raise ValueError(f"velocity_dims={config.velocity_dims} exceeds observation.state's "
                             f"{config.state_dim} dims")
        self.velocity_width = (config.velocity_dims or config.state_dim) if self.use_velocity else 0
        cond += self.velocity_width
        if use_plan:
            z = config.latent_dim
            self.recognition = nn.GRU(e, config.recognition_hidden_dim, batch_first=True, bidirectional=True)
            self.recognition_head = GaussianFromFeatures(2 * config.recognition_hidden_dim, z)
            self.proposal = nn.Sequential(MLP(2 * e, config.proposal_hidden_dims, config.proposal_hidden_dims[-1]),
                                          nn.ReLU())
            self.proposal_head = GaussianFromFeatures(config.proposal_hidden_dims[-1], z)
            cond += z
        if num_tasks:
            self.task_embedding = nn.Embedding(num_tasks, config.task_embedding_dim)
            cond += config.task_embedding_dim
        if config.policy_network == "mlp":
            self.rnn = StepwiseMLP(e + cond, config.policy_mlp_dims)
            width = config.policy_mlp_dims[-1]
        else:
            self.rnn = nn.GRU(e + cond, config.rnn_hidden_dim, num_layers=config.rnn_layers, batch_first=True)
            width = config.rnn_hidden_dim
        self.codec = make_codec(config)
        c = self.codec.continuous_dim * config.chunk_size  # a chunk's entries side by side
        if config.action_head == "logistic_mixture":
            self.head = LogisticMixtureHead(width, c, config.num_mixtures, config.num_bins,
                                            log_scale_min=config.mixture_log_scale_min,
                                            init_log_scale=config.mixture_init_log_scale,
                                            init_mean_spread=config.mixture_init_mean_spread)
        elif config.action_head == "gmm":
            self.head = GaussianMixtureHead(width, c, config.gmm_components, config.gmm_min_std)
        else:
            self.head = nn.Linear(width, c)
        self.gripper_head = nn.Linear(width, config.chunk_size) if self.codec.binary_gripper else None

    # ----- pieces ----------------------------------------------------------------------------------
    def encode(self, state: Tensor, images: dict[str, Tensor]) -> Tensor:
        return self.encoder(state, images)

    def recognize(self, features: Tensor, kappa: Tensor) -> tuple[Tensor, Tensor]:
        packed = nn.utils.rnn.pack_padded_sequence(features, kappa.cpu(), batch_first=True, enforce_sorted=False)
        _, h = self.recognition(packed)  # h: (2, B, H), forward and backward final states
        return self.recognition_head(torch.cat([h[0], h[1]], dim=-1))

    def propose(self, current: Tensor, goal: Tensor) -> tuple[Tensor, Tensor]:
        return self.proposal_head(self.proposal(torch.cat([current, goal], dim=-1)))

    def policy_step_inputs(self, features: Tensor, goal: Tensor | None, z: Tensor | None,
                           task: Tensor | None, difference: Tensor | None = None,
                           velocity: Tensor | None = None) -> Tensor:
        """Concatenate per-step features (B, T, E) with the conditioning, broadcast over T, and the per-step
        goal - state difference and motion (B, T, D) when the net uses them."""
        parts = [features] + ([difference] if self.use_difference else []) + ([velocity] if self.use_velocity else [])
        t = features.shape[1]
        for c in (goal if self.use_goal else None, z if self.use_plan else None,
                  self.task_embedding(task) if self.num_tasks else None):
            if c is not None:
                parts.append(c[:, None, :].expand(-1, t, -1))
        return torch.cat(parts, dim=-1)


class LfpPolicy(PreTrainedPolicy):
    """LeRobot policy around `SequencePolicyNet`; subclasses set the switches."""

    config_class = LfpConfig
    name = "lfp"
    use_goal = False
    use_plan = False
    use_task = False

    @property
    def samples_at_run_time(self) -> bool:
        """Whether acting draws from torch's generator (another random stream would change the rollouts)."""
        return self.config.head_samples

    def __init__(self, config: LfpConfig, dataset_meta=None, **kwargs) -> None:
        super().__init__(config)
        fit_to_dataset(config, dataset_meta)  # the playground-only defaults a dataset cannot take, each named
        config.validate_features()
        if dataset_meta is not None:
            check_episode_lengths(dataset_meta, config)
        self.config = config
        num_tasks = len(config.task_names) if self.use_task else 0
        self.net = SequencePolicyNet(config, self.use_goal, self.use_plan, num_tasks)
        self.vision = None
        if config.vision_encoder_path is not None and not config.uses_vision:  # never a state policy by mistake
            raise FileNotFoundError(f"vision_encoder_path {config.vision_encoder_path} is not an encoder folder "
                                    "(make it with python -m lerobot_lfp.vision.train_encoder)")
        if config.uses_vision:  # frozen: its weights ride in the checkpoint, never in the optimizer
            self.vision = make_vision_encoder(config)
        self.register_buffer("_proprio_index", pixel_proprio_index(config, dataset_meta) if config.uses_vision
                             else None, persistent=False)
        self._scene_columns = self._scene_thresholds = None
        if config.window_sampling == "scene_change" and dataset_meta is not None:
            self._scene_columns, self._scene_thresholds = normalised_move_thresholds(dataset_meta)
        if config.velocity_frames > 0:  # the typical k-frame change of each part, set by the first training batch
            self.register_buffer("velocity_scale", torch.zeros(self.net.velocity_width))
        if self.net.use_difference and config.standardise_goal_difference:  # set by the first training batch
            self.register_buffer("difference_scale", torch.zeros(config.state_dim))
        keep = None  # goal_keep, (D,): 1 where the goal passes its value, 0 where goal_ignore hides it
        if config.goal_ignore is None:  # the play recipe's default, made explicit so config.json names it
            config.goal_ignore = default_goal_ignore(config, dataset_meta)
        if config.goal_ignore:
            if not (self.use_goal or self.use_plan):
                raise ValueError(f"goal_ignore={config.goal_ignore} hides parts of the goal, which {self.name} has not")
            hidden = state_name_index(policy_state_names(config, dataset_meta), config.goal_ignore, "goal_ignore")
            keep = torch.ones(config.state_dim)
            keep[hidden] = 0.0
        self.register_buffer("goal_keep", keep, persistent=False)
        self._init_scene_goals(config, dataset_meta)
        self.standard_targets = config.relative_targets == "standard"
        if self.standard_targets:  # each dimension's RMS next-action offset, set by the first training batch
            self.register_buffer("target_scale", torch.zeros(self.net.codec.continuous_dim))
        self.reset()

    def _init_scene_goals(self, config: LfpConfig, dataset_meta) -> None:
        """Masks over the state the policy sees for the scene-goal fields (`docs/scene-goals.md`): `goal_hand`, the
        parts `goal_hand_swap_share` replaces, and `light_change`, the lights whose goal - state `goal_lights="change"`
        gives as their change (-1, 0, +1); None where off."""
        scene_fields = config.goal_lights != "default" or config.goal_delay_frames or config.goal_hand_swap_share
        if scene_fields and not (self.use_goal or self.use_plan):
            raise ValueError(f"goal_lights={config.goal_lights!r}, goal_delay_frames={config.goal_delay_frames} and "
                             f"goal_hand_swap_share={config.goal_hand_swap_share} shape the goal, which {self.name} "
                             "has not: leave them at their defaults")
        hand = lights = None
        if config.goal_hand_swap_share > 0 or config.goal_lights == "change":
            names = policy_state_names(config, dataset_meta)
            if config.goal_hand_swap_share > 0:
                hand = torch.zeros(config.state_dim, dtype=torch.bool)
                hand[state_name_index(names, list(config.goal_hand_names), "goal_hand_names")] = True
            if config.goal_lights == "change":
                lights = torch.zeros(config.state_dim, dtype=torch.bool)
                lights[state_name_index(names, list(LIGHT_PREFIXES), "goal_lights='change' (the lights)")] = True
        self.register_buffer("goal_hand", hand, persistent=False)
        self.register_buffer("light_change", lights, persistent=False)

    # ----- LeRobot API -----------------------------------------------------------------------------
    def get_optim_params(self) -> dict:
        return [p for p in self.parameters() if p.requires_grad]  # not a pixel policy's frozen encoder

    def reset(self) -> None:
        self._hidden: Tensor | None = None
        self._context: Tensor | None = None
        self._steps = 0
        self._chunk: Tensor | None = None  # (B, n_action_steps, A): each row's current chunk
        self._chunk_pos: Tensor | None = None  # (B,): the next action of each row's chunk
        self._goal_key: Tensor | None = None  # (B, ...): the goal (and task) each row's chunk was made for
        self._goal_changed: Tensor | None = None  # (B,) bool, this step
        self._history: list[Tensor] = []  # the last velocity_frames + 1 states of each row (velocity_frames > 0)

    def forward(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict]:
        state = batch[OBS_STATE]
        if state.dim() != 3:
            raise ValueError(f"{OBS_STATE} has shape {tuple(state.shape)}; training expects windows (B, K, D)")
        if self.training and self.config.state_noise_std > 0:
            state = state + self.config.state_noise_std * torch.randn_like(state)
        out = self.window_outputs(batch, state)
        loss = out["action_loss"]
        info = {"action_nll": float(loss.mean().detach()), "kappa_mean": float(out["kappa"].float().mean())}
        if out["gripper_accuracy"] is not None:
            info["gripper_accuracy"] = float(out["gripper_accuracy"].mean())
        if out["kl"] is not None:
            loss = loss + self.kl_weight() * self._kl_term(out["kl"])
            info["kl"] = float(out["kl"].mean().detach())
        if reduction == "none":
            return loss, info
        loss = loss.mean()
        info["loss"] = float(loss.detach())
        return loss, info

    def window_outputs(self, batch: dict[str, Tensor], state: Tensor | None = None, plan: str = "recognition"
                       ) -> dict[str, Tensor | None]:
        """Per-window action loss (B,), kappa, KL and gripper accuracy of a batch of windows.

        `plan`: the latent plan the policy is decoded under, "recognition" (training's, the posterior mean when
        not training) or "proposal" (the prior's mean, what the policy gets at run time): calvin_agent's two
        validation losses.
        """
        if plan not in ("recognition", "proposal"):
            raise ValueError(f"plan {plan!r} is not 'recognition' or 'proposal'")
        cfg = self.config
        state, images = self._perceive(batch[OBS_STATE] if state is None else state, batch)
        actions = batch[ACTION]
        b, k = actions.shape[:2]
        valid = ~batch.get(f"{ACTION}_is_pad", torch.zeros(b, k, dtype=torch.bool, device=actions.device))
        kappa = window_lengths(valid, cfg.kappa_low, cfg.kappa_high, caps=self._scene_change_caps(batch, valid))
        mask = step_mask(kappa - cfg.min_goal_offset, k) & valid  # steps at least min_goal_offset before the goal
        if cfg.velocity_frames:  # a trained step's motion needs the frame velocity_frames before it in the window
            mask = mask & (torch.arange(k, device=mask.device) >= cfg.velocity_frames)
            if self.training:
                f = cfg.velocity_frames  # the RMS f-frame change over the batch's unpadded frames
                change = (state[:, f:] - state[:, :-f])[valid[:, f:] & valid[:, :-f]]
                fit_rms_once(self.velocity_scale, change[:, : self.net.velocity_width], floor=1e-3)
        drawn = cfg.loss_steps and cfg.policy_network == "mlp"
        steps = loss_steps(mask, cfg.loss_steps, cfg.loss_step_position) if drawn else None  # (B, n), or every step
        stride = getattr(cfg, "recognition_stride", 1)
        goal_at = self._goal_index(valid, kappa)
        goal_frame, swapped = self._swap_goal_hand(gather_frame(state, goal_at), state)
        goal_state = self._seen_goal(goal_frame)
        if steps is None:
            step_state = state
            features = self.net.encode(state, images)
            goal = (gather_frame(features, goal_at) if self.goal_keep is None and not swapped
                    else self.net.encode(goal_state, gather_images(images, goal_at)))
            recognized = features[:, ::stride]
        else:  # encode only what is used: the drawn steps, the goal, and for the plan every stride-th frame
            step_state = gather_steps(state, steps)
            features = self.net.encode(step_state, {key: gather_steps(v, steps) for key, v in images.items()})
            goal = (self.net.encode(goal_state, gather_images(images, goal_at))
                    if self.use_goal or self.use_plan else None)
            recognized = (self.net.encode(state[:, ::stride], {key: v[:, ::stride] for key, v in images.items()})
                          if self.use_plan else None)
        z, kl = None, None
        if self.use_plan:
            mu_q, log_std_q = self.net.recognize(recognized, (kappa + stride - 1) // stride)
            mu_p, log_std_p = self.net.propose(recognized[:, 0], goal)
            kl = diagonal_gaussian_kl(mu_q, log_std_q, mu_p, log_std_p)
            if plan == "proposal":
                z = mu_p
            else:  # reparameterised sample while training; the posterior mean when evaluating a loss
                z = mu_q + log_std_q.exp() * torch.randn_like(mu_q) if self.training else mu_q
        goal = goal if self.use_goal else None
        task = self._task_ids(batch, b, actions.device) if self.use_task else None
        if steps is not None:  # the policy network ran only at the drawn steps (memoryless, so exact)
            mask = torch.ones_like(steps, dtype=torch.bool)
        difference = None
        if self.net.use_difference:
            difference = self._seen_goal(goal_frame[:, None] - step_state)
            if cfg.standardise_goal_difference:
                if self.training:  # over the trained steps with goals a short stretch of play ahead
                    at = torch.arange(k, device=state.device).expand(b, -1) if steps is None else steps
                    near = mask & ((kappa[:, None] - 1 - at) < cfg.short_kappa_high)
                    fit_rms_once(self.difference_scale, difference[near if near.any() else mask],
                                 floor=cfg.difference_scale_floor)
                difference = self._difference(difference)
        velocity = None
        if self.net.use_velocity:
            at = torch.arange(k, device=state.device).expand(b, -1) if steps is None else steps
            earlier = gather_steps(state, (at - cfg.velocity_frames).clamp(min=0))
            velocity = self._velocity(gather_steps(state, at) - earlier)  # masked out of the loss where clamped
        hidden, _ = self.net.rnn(self.net.policy_step_inputs(features, goal, z, task, difference, velocity))
        continuous, gripper, in_chunk = self._chunk_targets(actions, batch.get(EE_POSE), valid, kappa, steps)
        if self.standard_targets:
            if self.training:  # every trained step's next action
                fit_rms_once(self.target_scale, continuous[..., 0, :][in_chunk[..., 0]], floor=1e-6)
            continuous = continuous / self._target_scale()
        nll = self.config.continuous_loss_weight * self._action_nll(hidden, continuous, in_chunk)  # (B, T, H)
        accuracy = None
        if gripper is not None:
            logit = self.net.gripper_head(hidden)  # (B, T, H)
            nll = nll + nn.functional.binary_cross_entropy_with_logits(logit, gripper, reduction="none")
            hits = ((logit[..., 0] > 0).float() == gripper[..., 0]).float()  # the next action's
            accuracy = (hits * mask).sum(1) / mask.sum(1).clamp(min=1)
        weight = (mask[..., None] & in_chunk).float()  # each action of each chunk counts once
        per_window = (nll * weight).sum((1, 2)) / weight.sum((1, 2)).clamp(min=1)
        return {"action_loss": per_window, "kappa": kappa, "kl": kl, "gripper_accuracy": accuracy}

    def _scene_change_caps(self, batch: dict[str, Tensor], valid: Tensor) -> Tensor | None:
        """Scene-change horizons of full windows (LeRobot's own loader) when kappa is drawn here; else None."""
        if self.config.window_sampling != "scene_change" or not valid.all():
            return None  # uniform draws, or windows a sampler already cut (InMemoryWindows bounds them itself)
        if self._scene_columns is None:
            raise ValueError("window_sampling='scene_change' with full windows needs the dataset's state names and "
                             "stats: build the policy with dataset_meta (lerobot-train does)")
        state = batch[OBS_STATE].detach().cpu().numpy()  # normalised: the thresholds are divided by the std
        b, k = state.shape[:2]
        starts = np.arange(b) * k
        caps = scene_change_horizons(state.reshape(b * k, -1), starts, starts + k, self._scene_columns,
                                     self._scene_thresholds, self.config.kappa_low, self.config.kappa_high)[starts]
        # short uniform windows mixed in, drawn afresh per batch here
        return torch.from_numpy(mix_short_windows(caps, self.config.short_window_share, self.config.short_kappa_high,
                                                  seed=None))

    def _chunk_targets(self, actions: Tensor, ee_pose: Tensor | None, valid: Tensor, kappa: Tensor,
                       steps: Tensor | None = None) -> tuple[Tensor, Tensor | None, Tensor]:
        """Targets of the chunk of every step (or of `steps` (B, T)): (B, T, H, c), gripper (B, T, H) or None, and
        (B, T, H) True where the action j steps ahead lies inside the window's kappa steps and is not padding."""
        b, k = actions.shape[:2]
        h = self.config.chunk_size
        if steps is None:
            steps = torch.arange(k, device=actions.device).expand(b, -1)
        ahead = steps[..., None] + torch.arange(h, device=actions.device)  # (B, T, H)
        index = ahead.clamp(max=k - 1)
        rows = torch.arange(b, device=actions.device)[:, None, None]
        in_chunk = (ahead < k) & valid[rows, index] & (ahead < kappa[:, None, None])
        pose = None if ee_pose is None else gather_steps(ee_pose, steps)[:, :, None, :].expand(-1, -1, h, -1)
        reach = 1.0 if self.standard_targets else torch.arange(1, h + 1, device=actions.device,
                                                                 dtype=actions.dtype)[:, None]
        continuous, gripper = self.net.codec.encode(actions[rows, index], pose, reach)
        return continuous, gripper, in_chunk

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor]) -> Tensor:
        """One action for the current step; the RNN state carries over until `reset()`.

        The RNN steps on every observation. A row takes a new chunk (its first `n_action_steps` actions) when its
        current one is used up (1 / 1: a fresh action every step), or at once when its goal or task changed: a
        chain of goals (`--env.task=chain`) hands the next goal mid-episode, and the old chunk was made for the old
        one. Rows that move in step (every episode of one evaluation batch) take their chunks together.
        """
        self.eval()
        hidden, ee_pose = self._step(batch)
        n = self.config.n_action_steps
        b = hidden.shape[0]
        if self._chunk is None or self._chunk.shape[0] != b:
            self._chunk, self._chunk_pos = None, torch.full((b,), n, dtype=torch.long, device=hidden.device)
        renew = self._chunk_pos >= n
        if self._goal_changed is not None:
            renew = renew | self._goal_changed
        if bool(renew.any()):
            fresh = self._decode(hidden, ee_pose)[:, :n]
            self._chunk = fresh if self._chunk is None else torch.where(renew[:, None, None], fresh, self._chunk)
            self._chunk_pos = torch.where(renew, torch.zeros_like(self._chunk_pos), self._chunk_pos)
        action = self._chunk[torch.arange(b, device=hidden.device), self._chunk_pos]
        self._chunk_pos = self._chunk_pos + 1
        return action

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor]) -> Tensor:
        """The chunk (B, chunk_size, A) from this observation; steps the policy network like select_action."""
        return self._decode(*self._step(batch))

    def _step(self, batch: dict[str, Tensor]) -> tuple[Tensor, Tensor | None]:
        """Encode one observation and step the policy network: (hidden (B, 1, H), current pose (B, 1, 7) or None)."""
        if self._steps == 0:
            self._check_no_unseen_cameras(batch)
        state, images = self._perceive(batch[OBS_STATE], batch)
        current, goal_state = self._split_goal(state)
        cur_images = {k: v[:, 0] if v.dim() == 5 else v for k, v in images.items()}
        features = self.net.encode(current[:, None], {k: v[:, None] for k, v in cur_images.items()})
        goal = z = None
        if self.use_goal or self.use_plan:
            if goal_state is None:
                raise ValueError(f"{self.name} needs a goal: stack it onto {OBS_STATE} as (B, 2, D) "
                                 "(the playground env and the lfp_stack_goal processor step do this)")
            goal_images = {k: v[:, 1] for k, v in images.items() if v.dim() == 5}
            if len(goal_images) != len(images):
                raise ValueError(f"{self.name} was trained with cameras {sorted(images)} but the goal images "
                                 "are missing; run the env with the same cameras")
            goal = self.net.encode(self._seen_goal(goal_state)[:, None],
                                   {k: v[:, None] for k, v in goal_images.items()})[:, 0]
        task = self._task_ids(batch, state.shape[0], state.device) if self.use_task else None
        self._goal_changed = self._note_goal(goal_state if self.use_goal or self.use_plan else None, task)
        if self.use_plan:
            z = self._run_time_plan(features[:, 0], goal)
        difference = (self._difference(self._seen_goal(goal_state - current))[:, None] if self.net.use_difference
                      else None)
        velocity = None
        if self.net.use_velocity:  # the motion over the last velocity_frames steps (since the episode's start at first)
            k = self.config.velocity_frames
            if self._history and self._history[0].shape != current.shape:
                self._history = []
            self._history = (self._history + [current])[-(k + 1):]
            velocity = self._velocity(current - self._history[0])[:, None]
        hidden = self._rnn_step(self.net.policy_step_inputs(features, goal, z, task, difference, velocity))
        self._steps += 1
        ee_pose = batch.get(EE_POSE)
        if ee_pose is not None and ee_pose.dim() == 3:  # (B, 2, 7) with the goal stacked on
            ee_pose = ee_pose[:, 0]
        return hidden, None if ee_pose is None else ee_pose[:, None]

    def _note_goal(self, goal_state: Tensor | None, task: Tensor | None) -> Tensor | None:
        """(B,) bool: the rows whose goal state or task differs from the previous step's (none at the first)."""
        parts = [goal_state] if goal_state is not None else []
        if task is not None:
            parts.append(task[:, None].to(torch.float32))
        if not parts:
            return None
        key = torch.cat(parts, dim=-1)
        previous, self._goal_key = self._goal_key, key
        if previous is None or previous.shape != key.shape:
            return torch.zeros(key.shape[0], dtype=torch.bool, device=key.device)
        return (key - previous).abs().amax(dim=-1) > 1e-6

    def _rnn_step(self, inputs: Tensor) -> Tensor:
        """One run-time RNN step: carry the state, or re-run over the last `rnn_context` steps from zero."""
        context = self.config.rnn_context
        if context <= 0:
            hidden, self._hidden = self.net.rnn(inputs, self._hidden)
            return hidden
        self._context = inputs if self._context is None else torch.cat([self._context, inputs], dim=1)[:, -context:]
        hidden, _ = self.net.rnn(self._context)
        return hidden[:, -1:]

    def generate_model_card(self, dataset_repo_id: str, model_type: str, license: str | None,
                            tags: list[str] | None):
        """LeRobot's template says "Model type not recognized" for plugin types: name ours."""
        from lerobot_lfp.hub.model_card import card_head

        return card_head(dataset_repo_id, model_type, license, tags)

    @torch.no_grad()
    def validation_metrics(self, batch: dict[str, Tensor]) -> dict[str, float]:
        """On held-out windows: the action loss (under the recognition's plan and, for lmp, the proposal's), the KL
        and the gripper's accuracy, as calvin_agent reports them (`lerobot-lfp train`'s validation)."""
        was_training = self.training
        self.eval()
        try:
            out = self.window_outputs(batch, plan="recognition")
            metrics = {"val_action_loss": float(out["action_loss"].mean())}
            if out["kl"] is not None:
                metrics["val_kl"] = float(out["kl"].mean())
                metrics["val_action_loss_proposal"] = float(self.window_outputs(batch, plan="proposal")
                                                            ["action_loss"].mean())
            if out["gripper_accuracy"] is not None:
                metrics["val_gripper_accuracy"] = float(out["gripper_accuracy"].mean())
        finally:
            self.train(was_training)
        return metrics

    # ----- helpers ---------------------------------------------------------------------------------
    def _velocity(self, change: Tensor) -> Tensor:
        scale = fitted(self.velocity_scale, "velocity_scale", "velocity_frames > 0")
        return change[..., : self.net.velocity_width] / scale

    def _seen_goal(self, goal: Tensor) -> Tensor:
        """The goal (or goal - state) as the policy sees it: the `goal_ignore` parts zeroed."""
        return goal if self.goal_keep is None else goal * self.goal_keep

    def _difference(self, difference: Tensor) -> Tensor:
        scaled = difference
        if self.config.standardise_goal_difference:
            scaled = difference / fitted(self.difference_scale, "difference_scale", "standardise_goal_difference")
        if self.light_change is None:
            return scaled
        # goal_lights="change": a light is 0 or 1, so its normalised change is 0 or +-1/std (std <= 0.5): its sign
        change = torch.sign(difference) * (difference.abs() > LIGHT_CHANGE_THRESHOLD)
        return torch.where(self.light_change, change, scaled)

    def _goal_index(self, valid: Tensor, kappa: Tensor) -> Tensor:
        """(B,) each window's goal frame: its last real frame kappa - 1, or with `goal_delay_frames` the window's
        last step where that is padding (the sampler writes a delayed goal there; otherwise it repeats kappa - 1)."""
        if not self.config.goal_delay_frames:
            return kappa - 1
        last = valid.shape[1] - 1
        return torch.where(valid[:, -1], kappa - 1, torch.full_like(kappa, last))

    def _swap_goal_hand(self, goal: Tensor, state: Tensor) -> tuple[Tensor, bool]:
        """While training, `goal_hand_swap_share` of the goals (B, D) take their hand parts from another window's
        first frame in the batch (the next row's), so the goal's hand pose tells nothing of the task. (goal, whether
        any row changed)."""
        share = self.config.goal_hand_swap_share
        if not self.training or share <= 0 or self.goal_hand is None:
            return goal, False
        rows = torch.rand(goal.shape[0], device=goal.device) < share
        donor = state[:, 0].roll(1, dims=0)
        return torch.where(rows[:, None] & self.goal_hand, donor, goal), bool(rows.any())

    def _target_scale(self) -> Tensor:
        return fitted(self.target_scale, "target_scale", "relative_targets='standard'")

    def _run_time_plan(self, current: Tensor, goal: Tensor) -> Tensor:
        """The latent plan for this step (the types with a plan override this)."""
        raise NotImplementedError(f"{self.name} has no latent plan")

    def kl_weight(self) -> float:
        return 0.0

    def _kl_term(self, kl: Tensor) -> Tensor:
        return kl

    def _check_no_unseen_cameras(self, batch: dict[str, Tensor]) -> None:
        """A policy trained on a state-only dataset, run on an env with cameras, is a mistake worth naming.

        (`image_keys=[]` chosen on purpose is not: that policy ignores the cameras it was given.)
        """
        if self.config.image_keys is None and not self.config.camera_keys:
            given = sorted(k for k in batch if k.startswith(f"{OBS_IMAGES}."))
            if given:
                raise ValueError(f"this {self.name} policy was trained on state only but the env gives cameras "
                                 f"{given}; evaluate it on a state-only env (--env.cameras=[])")

    def _perceive(self, state: Tensor, batch: dict[str, Tensor]) -> tuple[Tensor, dict[str, Tensor]]:
        """The state (..., D) and the images the network encodes. A state policy: observation.state and its cameras.
        A pixel policy: the proprioception of observation.state followed by the frozen encoder's embedding of each
        camera (a sampler's cached `observation.embeddings.<cam>` when the batch has them), and no images; the
        objects' entries of observation.state are never read."""
        if self.vision is None:
            return state, self._images(batch)
        parts = [state.index_select(-1, self._proprio_index)]
        for camera in self.config.vision_cameras:
            embedded = batch.get(embedding_key(camera))
            if embedded is None:
                if camera not in batch:
                    raise ValueError(f"this pixel {self.name} policy reads camera {camera!r}, which is not in the "
                                     f"batch (keys: {sorted(batch)}); run the env with that camera")
                images = batch[camera]
                if tuple(images.shape[:-3]) != tuple(state.shape[:-1]):
                    raise ValueError(f"camera {camera!r} gives images of shape {tuple(images.shape)} for "
                                     f"{OBS_STATE} of shape {tuple(state.shape)}: every state needs its image (a "
                                     "goal-conditioned policy: the goal's images stacked like its state, "
                                     "(B, 2, 3, H, W))")
                with torch.no_grad():
                    embedded = self.vision.embed(camera, images)
            parts.append(embedded.to(state.dtype))
        return torch.cat(parts, dim=-1), {}

    def _images(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        missing = [k for k in self.config.camera_keys if k not in batch]
        if missing:
            raise ValueError(f"the policy expects cameras {missing} that are not in the batch (keys: {sorted(batch)})")
        return {k: batch[k] for k in self.config.camera_keys}

    def _split_goal(self, state: Tensor) -> tuple[Tensor, Tensor | None]:
        if state.dim() == 3 and state.shape[1] == 2:
            return state[:, 0], state[:, 1]
        if state.dim() == 2:
            return state, None
        raise ValueError(f"{OBS_STATE} has shape {tuple(state.shape)}; expected (B, D) or (B, 2, D) with the goal")

    def _task_ids(self, batch: dict, b: int, device: torch.device) -> Tensor:
        return task_indices(batch, self.config.task_names, b, device, f"{self.name} is conditioned on the task",
                            "unknown task(s) {unknown}; this policy knows {names}")

    def _action_nll(self, hidden: Tensor, targets: Tensor, in_chunk: Tensor) -> Tensor:
        """(B, K, H) loss of the continuous head against the codec's chunk targets (B, K, H, c).

        The Gaussian mixture scores a chunk as one vector (its entries outside the window, `in_chunk` False, left
        out); its negative log density per scored entry is spread evenly over them.
        """
        shape = targets.shape
        if self.config.action_head == "gmm":
            entries = in_chunk[..., None].expand(shape)
            log_prob = gaussian_mixture_log_prob(self.net.head(hidden), targets.flatten(-2), entries.flatten(-2))
            per_entry = -log_prob / in_chunk.sum(-1).clamp(min=1)
            return per_entry[..., None].expand(shape[:-1])
        if self.config.action_head == "logistic_mixture":
            params = self.net.head(hidden)
            log_prob = discretized_logistic_mixture_log_prob(params, targets.flatten(-2), self.config.num_bins)
            return -log_prob.view(shape).sum(-1)
        return ((self.net.head(hidden).view(shape) - targets) ** 2).sum(-1)

    def _decode(self, hidden: Tensor, ee_pose: Tensor | None) -> Tensor:
        """hidden (B, 1, hidden) and the current pose (B, 1, 7) -> the chunk's actions (B, chunk_size, A)."""
        b, h = hidden.shape[0], self.config.chunk_size
        if self.config.action_head == "gmm":
            continuous = choose_component_mean(self.net.head(hidden), self.config.action_sampling,
                                               self.config.sampling_temperature)
        elif self.config.action_head != "logistic_mixture":
            continuous = self.net.head(hidden)
        else:
            params = self.net.head(hidden)
            continuous = (sample(params, temperature=self.config.sampling_temperature)
                          if self.config.action_sampling == "sample" else mode(params))
        continuous = continuous.reshape(b, h, -1)
        logit = self.net.gripper_head(hidden).reshape(b, h, 1) if self.net.gripper_head is not None else None
        if self.standard_targets:
            return self.net.codec.decode(continuous * self._target_scale(), logit, ee_pose)
        reach = torch.arange(1, h + 1, device=hidden.device, dtype=hidden.dtype)[:, None]
        return self.net.codec.decode(continuous, logit, ee_pose, reach)
