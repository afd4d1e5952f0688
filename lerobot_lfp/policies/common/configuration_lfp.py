"""Fields and LeRobot hooks shared by the four policy configs (lmp, gcbc, bc, mtbc).

Every policy learns from windows: LeRobot loads `kappa_high` consecutive frames from `observation_delta_indices`
and `action_delta_indices`, `drop_n_last_frames` keeps a window inside its episode, and the policy draws the
window's length kappa ~ U{kappa_low..kappa_high} itself (hindsight relabelling: frame kappa - 1 is the goal).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from lerobot.configs.policies import PreTrainedConfig
from lerobot.configs.types import FeatureType, NormalizationMode
from lerobot.optim.optimizers import AdamConfig
from lerobot.optim.schedulers import CosineDecayWithWarmupSchedulerConfig
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_lfp.data.scene_changes import check_window_sampling

ACTION_HEADS = ("logistic_mixture", "mse", "gmm")
ACTION_SAMPLING = ("sample", "mode")
ACTION_SPACES = ("absolute", "relative")
GRIPPER_HEADS = ("binary", "continuous")
POLICY_NETWORKS = ("rnn", "mlp")
LOSS_STEP_POSITIONS = ("uniform", "start")
ROTATION_FEATURES = ("none", "replace", "append")
GOAL_LIGHTS = ("default", "shown", "change")  # how the desk's lights reach the goal (`goal_lights`)


LR_SCHEDULES = ("constant", "cosine")
_SCHEDULE_STEPS = 10**9  # longer than any run, so LeRobot's auto-scaling stretches the schedule over the actual run


class WindowHooks:
    """LeRobot's config hooks for a policy trained on windows of `window_frames` consecutive frames with Adam at
    its `optimizer_*` fields and the schedule `lr_schedule` / `lr_warmup_fraction`: shared by the lerobot_lfp
    configs (LfpConfig, MPCConfig), which define those fields."""

    @property
    def observation_delta_indices(self) -> list[int]:
        return list(range(self.window_frames))

    @property
    def action_delta_indices(self) -> list[int]:
        return list(range(self.window_frames))

    @property
    def reward_delta_indices(self) -> None:
        return None

    @property
    def drop_n_last_frames(self) -> int:
        """LeRobot 0.4.4 then samples with EpisodeAwareSampler, so no window runs past its episode."""
        return self.window_frames - 1

    def get_optimizer_preset(self) -> AdamConfig:
        return AdamConfig(lr=self.optimizer_lr, weight_decay=self.optimizer_weight_decay,
                          grad_clip_norm=self.optimizer_grad_clip_norm)

    def get_scheduler_preset(self) -> CosineDecayWithWarmupSchedulerConfig | None:
        """`lr_schedule="cosine"`: warm up over the first `lr_warmup_fraction` of the run, then decay to 1% of
        `optimizer_lr` at its last step, however many steps it has (LeRobot's scheduler fits a schedule longer than
        the run into the run; this one is made longer than any run)."""
        if self.lr_schedule == "constant":
            return None
        return CosineDecayWithWarmupSchedulerConfig(
            num_warmup_steps=round(self.lr_warmup_fraction * _SCHEDULE_STEPS), num_decay_steps=_SCHEDULE_STEPS,
            peak_lr=self.optimizer_lr, decay_lr=0.01 * self.optimizer_lr)

    def check_lr_schedule(self) -> None:
        if self.lr_schedule not in LR_SCHEDULES:
            raise ValueError(f"lr_schedule {self.lr_schedule!r} is not one of {LR_SCHEDULES}")
        if not 0 <= self.lr_warmup_fraction < 1:
            raise ValueError(f"lr_warmup_fraction must be in [0, 1), got {self.lr_warmup_fraction}")

    @property
    def state_dim(self) -> int:
        """The state the policy network sees: the dataset's observation.state, then any rotation features."""
        from lerobot_lfp.policies.common.state_names import (
            dataset_state_dim,
            policy_state_names,
            rotation_feature_names,
        )

        if getattr(self, "uses_vision", False):  # proprioception + one embedding per camera
            return len(policy_state_names(self))
        return dataset_state_dim(self) + len(rotation_feature_names(self))

    @property
    def action_dim(self) -> int:
        return self.output_features[ACTION].shape[0]


@dataclass
class LfpConfig(WindowHooks, PreTrainedConfig):
    """Base of the lerobot_lfp policy configs; not registered itself."""

    # Windows.
    kappa_low: int = 16
    kappa_high: int = 32
    # How a window's kappa is drawn: "uniform", U{kappa_low..kappa_high} (the paper's), or "scene_change", bounded
    # by the end of the first scene change that ends at least kappa_low frames after the window's start
    # (`lerobot_lfp.data.scene_changes`; needs the playground's object coordinates in observation.state).
    window_sampling: str = "uniform"
    # With scene-change windows: this share of the windows (by start frame) draw kappa from U{kappa_low..
    # short_kappa_high} instead, short goals beside the long ones (the reference MLP's 50/50 goal mix).
    short_window_share: float = 0.0
    short_kappa_high: int = 33
    # Steps closer than this to the window's goal frame are left out of the loss, so every trained step sees a
    # goal at least this many steps ahead (0: every step up to the goal, the paper's).
    min_goal_offset: int = 0
    # Perception: an MLP for observation.state, a CNN with spatial softmax per camera. `image_keys`: None uses
    # every camera of the dataset, [] none (state only), or the listed ones (each must exist).
    # `state_embedding_dim=0`: no state MLP, the normalised state itself is the state's features.
    image_keys: list[str] | None = None
    # Pixels (docs/pixels.md). With `vision_encoder_path` (a folder written by `python -m
    # lerobot_lfp.vision.train_encoder`), the state the policy network sees is the proprioception (the parts of
    # observation.state named by `proprio_prefixes`: hand pose, gripper width, joint positions) followed by the
    # frozen encoder's standardised embedding of each of its cameras, at every step and for the goal; the block, door,
    # drawer, buttons and lights reach the policy only through the images. The encoder's shape and weights digest are
    # copied into the vision_* fields when the config is made, and its weights are saved inside the policy, so a
    # checkpoint runs without the encoder folder. vision_embedding_dim=0: no encoder (a state policy).
    vision_encoder_path: str | None = None
    vision_cameras: list[str] = field(default_factory=list)
    vision_image_size: int = 0
    vision_channels: list[int] = field(default_factory=list)
    vision_embedding_dim: int = 0
    vision_encoder_digest: str | None = None
    proprio_prefixes: list[str] = field(default_factory=lambda: ["ee_", "gripper", "joint"])
    state_hidden_dims: tuple[int, ...] = (256, 256)
    state_embedding_dim: int = 64
    image_embedding_dim: int = 64
    # Goal-conditioned types: also give the policy network goal - state in normalised observation.state
    # coordinates at every step, what is left to change, which the encodings of the two only imply.
    goal_state_difference: bool = False
    # ... divided by its own per-dimension RMS, fitted on the first training batch's steps whose goal is less than
    # `short_kappa_high` steps ahead and saved (`difference_scale`), instead of left in the state's units: what a
    # short stretch of play changes (a few centimetres of the block, a door's travel) is then an input of unit
    # size (the plain reference MLP standardises its goal - state input over goals 16-32 steps ahead the same way).
    standardise_goal_difference: bool = False
    # ... the smallest of those RMS (normalised units): no goal - state dimension is magnified more than 1 / this.
    difference_scale_floor: float = 0.05
    # Goal-conditioned types: parts of observation.state the goal does not pass to the policy (name prefixes, e.g.
    # ["ee_", "gripper_width", "joint"]: the hand). Their normalised goal values and goal - state differences are
    # zeroed, so the policy reads the task from what the goal changes on the desk, not from where the hand ended.
    goal_ignore: list[str] = field(default_factory=list)
    # Scene goals (`docs/scene-goals.md`), each off by default. `goal_lights`: how the desk's lights reach a
    # goal-conditioned policy: "default" (as `goal_ignore` says; the play recipe's None hides them), "shown" (never
    # hidden by the default list: in the goal and in goal - state as every part) or "change" (shown, and their entries
    # of goal - state are the light's change itself, -1, 0 or +1, instead of standardised: a toggle reads as one unit,
    # the size of a hand's standardised offset, not the ~8 it is standardised). "change" needs goal_state_difference.
    goal_lights: str = "default"
    # Hindsight goals drawn after the window's end, when the hand has moved on: this share of the windows (by draw)
    # take their goal up to `goal_delay_frames` frames (U{1..}) after the window's last frame, no later than the
    # next object motion after it (the scene the goal shows is the window end's) nor the episode's end. The goal is
    # then the window's last padded frame (`InMemoryWindows` writes it there; lerobot-lfp train's sampler only).
    # 0: the window's last frame is the goal (the paper's).
    goal_delay_frames: int = 0
    goal_delay_share: float = 1.0
    # While training, this share of the windows have the hand's entries of their goal (`goal_hand_names`, name
    # prefixes of observation.state; their rotation features too) replaced with another window's start frame in the
    # batch, so the goal's hand pose tells nothing and the policy must read the task from the scene. 0: off.
    goal_hand_swap_share: float = 0.0
    # With scene-change windows: this share of the windows (by start frame) reach to the end of the second scene change
    # after their start instead of the first, so their goal holds two changes, as a compound goal does
    # (`lerobot-lfp train`'s sampler only). 0: off.
    compound_window_share: float = 0.0
    goal_hand_names: list[str] = field(default_factory=lambda: ["ee_", "gripper_width", "joint"])
    # The policy network: "rnn" (the paper's GRU over the window) or "mlp" (each step from its own inputs:
    # observation features, goal, plan; no memory), whose hidden widths are `policy_mlp_dims`.
    policy_network: str = "rnn"
    rnn_hidden_dim: int = 256
    rnn_layers: int = 2
    policy_mlp_dims: tuple[int, ...] = (512, 512)
    # With the MLP network: the loss on this many steps per window, drawn uniformly (with replacement) from the
    # window's trained steps, instead of on every step; what keeps long windows cheap. 0: every step. The RNN
    # always runs, and is trained, on every step of its window.
    loss_steps: int = 0
    # Where in its window the MLP network is trained: "uniform" (any step at least min_goal_offset before the
    # goal, `loss_steps` of them) or "start" (the window's first step only, with loss_steps=1). With kappa drawn
    # uniformly up to each window's horizon, "start" makes the goal's offset from the trained step uniform over
    # kappa_low - 1..horizon - 1, the plain reference MLP's goals; "uniform" favours close goals.
    loss_step_position: str = "uniform"
    # What the network predicts (`action_codec`): "absolute" poses as the env takes them (the paper), or
    # "relative" offsets from the current end-effector pose, scaled by these metres / radians to [-1, 1].
    action_space: str = "relative"
    relative_position_scale: float = 0.05
    relative_rotation_scale: float = 0.35
    # How relative targets are scaled (MSE head): "reach", each chunk entry j over (j + 1) x the scales above and
    # clamped to [-1, 1]; "standard", the offsets as they are over each dimension's RMS next-action offset (fitted
    # from the first training batch, `target_scale`), not clamped, so entries further ahead weigh more (the
    # reference MLP's standardised targets).
    relative_targets: str = "reach"
    # Gripper: a separate open/closed logit with binary cross-entropy ("binary"), or one more continuous
    # dimension of the action head ("continuous", the paper).
    gripper_head: str = "binary"
    # Continuous head: a deterministic MSE head, the paper's PixelCNN++-style discretized logistic mixture, or
    # "gmm", a mixture of `gmm_components` diagonal Gaussians over each whole chunk (robomimic's GMM head; at run
    # time `action_sampling` "mode" takes the likeliest component's mean, "sample" draws a component by weight).
    # The defaults (relative, binary gripper, MSE) won the validation trials of results/recipe/ for lmp and
    # gcbc; bc and mtbc default to absolute actions, which won theirs. configs/*_paper.json keep the paper's.
    action_head: str = "mse"
    num_mixtures: int = 10
    num_bins: int = 256
    action_sampling: str = "sample"
    sampling_temperature: float = 1.0  # "sample": divides the logits (the logistic mixture: multiplies its scales)
    mixture_init_log_scale: float = 0.0  # each component's starting log scale on [-1, 1] (PixelCNN++: 0)
    mixture_init_mean_spread: float = 0.8  # starting component means evenly over (-spread, spread)
    mixture_log_scale_min: float = -7.0  # the scale floor
    gmm_components: int = 5
    gmm_min_std: float = 0.01  # floor of each component's std, in the head's target units (relative: x scale)
    # Weight of the continuous head's loss against the gripper's cross-entropy (1: as they come).
    continuous_loss_weight: float = 1.0
    # Sign every quaternion of a window's later frames (and of the goal at run time) like the frame before
    # (`processor_lfp.ContinuousQuaternionsStep`): the playground's w >= 0 flips a block turned past a half turn.
    # Off here: a type trained on later steps of its windows (bc, mtbc, the paper's GRU) would see signs there that
    # a run-time state, always w >= 0, never has; the play recipe trains each window's first step only.
    continuous_quaternions: bool = False
    # Rotation features (`processor_lfp.RotationFeaturesStep`): append each quaternion's rotation matrix's first two
    # columns (6 numbers, one value per rotation: R(q) = R(-q)) to observation.state after the normalizer.
    # "replace": also zero the normalised quaternions, so no part of the state jumps when a sign flips; "append":
    # keep them; "none": off. "replace" lost to the play recipe's signed quaternions on validation (lmp at
    # 3,000 steps, two seeds: 69.4 against 79.5%, results/recipe/trials/rotation_features.jsonl).
    rotation_features: str = "none"
    # Gaussian noise added to the normalised state while training (calvin_agent uses 0.01).
    state_noise_std: float = 0.0
    # Motion: also give the policy network s(t) - s(t - k) at every step, k = `velocity_frames` (0: off), in units of
    # that part's typical k-frame change (fitted from the first training batch). One state does not tell a behaviour's
    # phase or speed (the hand above a button before or during its descent); its motion does. Trained steps start
    # k frames into their window; at run time the first k steps of an episode see the motion since its start.
    velocity_frames: int = 0
    # The motion of the first `velocity_dims` parts of observation.state only (0: every part). The first 3 are the
    # hand's position wherever relative actions work (`action_codec`); the quaternion's sign flips and the objects'
    # rare jumps are left out that way.
    velocity_dims: int = 0
    # Action chunks (as ACT's): each step predicts its next `chunk_size` actions (relative ones are offsets from
    # that step's pose, entry j scaled by (j + 1) times the relative scales, the controller's reach in j + 1
    # steps); at run time the policy executes `n_action_steps` of each chunk before using a new one (the RNN
    # still sees every observation). 1 / 1: one action a step (the paper).
    chunk_size: int = 1
    n_action_steps: int = 1
    # Run time: 0 carries the RNN state through the episode; k > 0 re-runs the RNN from a zero state over the
    # last k steps at every step, the context length it was trained on.
    rnn_context: int = 0
    # Training.
    optimizer_lr: float = 2e-4
    optimizer_weight_decay: float = 0.0
    optimizer_grad_clip_norm: float = 10.0
    # Learning rate over the run: "constant", or "cosine" (warm-up, then decay to 1% at the last step).
    lr_schedule: str = "constant"
    lr_warmup_fraction: float = 0.02
    push_to_hub: bool = False  # LeRobot's default True would force --policy.repo_id on every run
    # LeRobot 0.6's PreTrainedConfig has this field and writes it into every config.json; declared here (a no-op on
    # 0.6) so that 0.4.4 loads a checkpoint saved by 0.6 (tests/test_cross_version.py).
    pretrained_revision: str | None = None

    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.IDENTITY,  # images stay in [0, 1]
            "STATE": NormalizationMode.MEAN_STD,
            "ACTION": NormalizationMode.MIN_MAX,  # the logistic mixture lives on [-1, 1]
        }
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        self.read_vision_encoder()
        if not 2 <= self.kappa_low <= self.kappa_high:
            raise ValueError(f"need 2 <= kappa_low <= kappa_high, got kappa_low={self.kappa_low}, "
                             f"kappa_high={self.kappa_high}")
        if not 0 <= self.min_goal_offset < self.kappa_low:
            raise ValueError(f"need 0 <= min_goal_offset < kappa_low, got min_goal_offset={self.min_goal_offset}, "
                             f"kappa_low={self.kappa_low}")
        check_window_sampling(self.window_sampling)
        if not 0.0 <= self.short_window_share <= 1.0:
            raise ValueError(f"short_window_share must be in [0, 1], got {self.short_window_share}")
        if self.short_window_share > 0 and self.window_sampling != "scene_change":
            raise ValueError(f"short_window_share={self.short_window_share} mixes short windows into scene-change "
                             f"ones; window_sampling is {self.window_sampling!r}")
        if self.short_window_share > 0 and self.short_kappa_high < self.kappa_low:  # above kappa_high: all short
            raise ValueError(f"need kappa_low <= short_kappa_high, got short_kappa_high={self.short_kappa_high}, "
                             f"kappa_low={self.kappa_low}")
        if self.action_head not in ACTION_HEADS:
            raise ValueError(f"action_head {self.action_head!r} is not one of {ACTION_HEADS}")
        if self.action_sampling not in ACTION_SAMPLING:
            raise ValueError(f"action_sampling {self.action_sampling!r} is not one of {ACTION_SAMPLING}")
        if self.policy_network not in POLICY_NETWORKS:
            raise ValueError(f"policy_network {self.policy_network!r} is not one of {POLICY_NETWORKS}")
        if self.loss_steps < 0:
            raise ValueError(f"loss_steps must be >= 0, got {self.loss_steps}")
        if self.loss_step_position not in LOSS_STEP_POSITIONS:
            raise ValueError(f"loss_step_position {self.loss_step_position!r} is not one of {LOSS_STEP_POSITIONS}")
        if self.loss_step_position == "start" and (self.policy_network != "mlp" or self.loss_steps != 1
                                                   or self.velocity_frames):
            raise ValueError(f"loss_step_position='start' trains one step per window: it needs policy_network='mlp' "
                             f"and loss_steps=1 without velocity_frames, got {self.policy_network!r}, "
                             f"loss_steps={self.loss_steps}, velocity_frames={self.velocity_frames} (or set "
                             f"loss_step_position='uniform')")
        if not self.difference_scale_floor > 0:
            raise ValueError(f"difference_scale_floor must be > 0, got {self.difference_scale_floor}")
        if self.goal_lights not in GOAL_LIGHTS:
            raise ValueError(f"goal_lights {self.goal_lights!r} is not one of {GOAL_LIGHTS}")
        if self.goal_lights == "change" and not self.goal_state_difference:
            raise ValueError("goal_lights='change' gives the lights' change through the goal - state input, which "
                             "goal_state_difference=False does not feed: set goal_state_difference=True")
        if self.goal_lights != "default" and any(p.startswith("light") for p in self.goal_ignore or []):
            raise ValueError(f"goal_lights={self.goal_lights!r} shows the lights, but goal_ignore={self.goal_ignore} "
                             "hides them")
        if self.goal_delay_frames < 0 or not 0.0 <= self.goal_delay_share <= 1.0:
            raise ValueError(f"need goal_delay_frames >= 0 and goal_delay_share in [0, 1], got "
                             f"{self.goal_delay_frames} and {self.goal_delay_share}")
        if not 0.0 <= self.compound_window_share <= 1.0:
            raise ValueError(f"compound_window_share must be in [0, 1], got {self.compound_window_share}")
        if self.compound_window_share > 0 and self.window_sampling != "scene_change":
            raise ValueError(f"compound_window_share={self.compound_window_share} reaches to the second scene change; "
                             f"window_sampling is {self.window_sampling!r}, not 'scene_change'")
        if not 0.0 <= self.goal_hand_swap_share <= 1.0:
            raise ValueError(f"goal_hand_swap_share must be in [0, 1], got {self.goal_hand_swap_share}")
        if self.goal_hand_swap_share > 0 and not self.goal_hand_names:
            raise ValueError(f"goal_hand_swap_share={self.goal_hand_swap_share} replaces the goal's hand entries, "
                             "but goal_hand_names is empty")
        if self.standardise_goal_difference and not self.goal_state_difference:
            raise ValueError("standardise_goal_difference=True scales the goal - state input, which "
                             "goal_state_difference=False does not feed: set both True, or "
                             "standardise_goal_difference=False")
        if self.action_space not in ACTION_SPACES:
            raise ValueError(f"action_space {self.action_space!r} is not one of {ACTION_SPACES}")
        if self.relative_targets not in ("reach", "standard"):
            raise ValueError(f"relative_targets {self.relative_targets!r} is not 'reach' or 'standard'")
        if self.relative_targets == "standard" and (self.action_space != "relative" or self.action_head != "mse"):
            raise ValueError(f"relative_targets='standard' scales relative MSE targets; got action_space="
                             f"{self.action_space!r}, action_head={self.action_head!r}")
        if self.gripper_head not in GRIPPER_HEADS:
            raise ValueError(f"gripper_head {self.gripper_head!r} is not one of {GRIPPER_HEADS}")
        if self.relative_position_scale <= 0 or self.relative_rotation_scale <= 0:
            raise ValueError(f"relative scales must be > 0, got position {self.relative_position_scale}, "
                             f"rotation {self.relative_rotation_scale}")
        if not self.sampling_temperature > 0:
            raise ValueError(f"sampling_temperature must be > 0, got {self.sampling_temperature}")
        if self.sampling_temperature != 1.0 and not self.head_samples:
            # Only a sampled mixture head draws anything: elsewhere the setting would change nothing, silently.
            raise ValueError(f"sampling_temperature={self.sampling_temperature} acts only when a mixture head samples "
                             f"(action_head 'logistic_mixture' or 'gmm' with action_sampling='sample'); got "
                             f"action_head={self.action_head!r}, action_sampling={self.action_sampling!r}")
        if not 0 <= self.velocity_frames < self.kappa_low - self.min_goal_offset:
            raise ValueError(f"need 0 <= velocity_frames < kappa_low - min_goal_offset (a window must keep a trained "
                             f"step with k frames before it), got velocity_frames={self.velocity_frames}, "
                             f"kappa_low={self.kappa_low}, min_goal_offset={self.min_goal_offset}")
        if self.velocity_dims < 0:
            raise ValueError(f"velocity_dims must be >= 0, got {self.velocity_dims}")
        if self.state_noise_std < 0 or self.rnn_context < 0:
            raise ValueError(f"need state_noise_std >= 0 and rnn_context >= 0, got {self.state_noise_std}, "
                             f"{self.rnn_context}")
        if not 1 <= self.n_action_steps <= self.chunk_size:
            raise ValueError(f"need 1 <= n_action_steps <= chunk_size, got n_action_steps={self.n_action_steps}, "
                             f"chunk_size={self.chunk_size}")
        if self.action_space == "relative":
            # The policy turns raw absolute actions into offsets itself (`action_codec`), so the normalizer
            # must leave actions in metres: the codec's fixed scales replace min-max.
            self.normalization_mapping = {**self.normalization_mapping, "ACTION": NormalizationMode.IDENTITY}
        self.check_lr_schedule()
        if self.gmm_components < 1 or not self.gmm_min_std > 0:
            raise ValueError(f"need gmm_components >= 1 and gmm_min_std > 0, got {self.gmm_components}, "
                             f"{self.gmm_min_std}")
        if self.rotation_features not in ROTATION_FEATURES:
            raise ValueError(f"rotation_features {self.rotation_features!r} is not one of {ROTATION_FEATURES}")
        if self.num_bins < 2 or self.num_mixtures < 1:
            raise ValueError(f"need num_bins >= 2 and num_mixtures >= 1, got {self.num_bins}, {self.num_mixtures}")

    @property
    def head_samples(self) -> bool:
        """Whether the action head draws its actions (a mixture head with action_sampling="sample"); MSE does not."""
        return self.action_head != "mse" and self.action_sampling == "sample"

    # ----- LeRobot hooks -----------------------------------------------------------------------
    # Windows are kappa_high + 1 frames: one more than the longest kappa, so a window whose kappa a sampler
    # already drew (`InMemoryWindows`) always ends in padding and says its kappa through `action_is_pad`,
    # while LeRobot's own full windows (no padding) get kappa drawn by the policy.
    @property
    def window_frames(self) -> int:
        return self.kappa_high + 1

    def validate_features(self) -> None:
        """Clear errors for inputs the policy cannot use (LeRobot never calls this; the policy does)."""
        if ACTION not in self.output_features:
            raise ValueError(f"the dataset has no '{ACTION}' feature; got outputs {sorted(self.output_features)}")
        if OBS_STATE not in self.input_features:
            raise ValueError(f"the dataset has no '{OBS_STATE}' feature; got inputs {sorted(self.input_features)}")
        from lerobot_lfp.policies.common.state_names import rotation_quaternions

        rotation_quaternions(self)  # an error naming the state when rotation_features finds no quaternion
        for key in self.camera_keys:
            shape = self.input_features[key].shape
            if len(shape) != 3 or shape[0] != 3:
                raise ValueError(f"camera {key} has shape {shape}; expected (3, H, W)")

    @property
    def camera_keys(self) -> list[str]:
        available = sorted(k for k, ft in self.input_features.items() if ft.type is FeatureType.VISUAL)
        if self.uses_vision and self.input_features:
            missing = [k for k in self.vision_cameras if k not in available]
            if missing:
                raise ValueError(f"the vision encoder reads cameras {missing} that the dataset or env does not give; "
                                 f"it has {available or 'none'}")
            return sorted(self.vision_cameras)
        if self.image_keys is None:
            return available
        missing = [k for k in self.image_keys if k not in available]
        if missing:
            raise ValueError(f"image_keys {missing} are not cameras of the dataset; it has {available or 'none'}")
        return sorted(self.image_keys)

    @property
    def image_size(self) -> int:
        keys = self.camera_keys
        return self.input_features[keys[0]].shape[-1] if keys else 0

    @property
    def uses_vision(self) -> bool:
        """Whether the policy sees its cameras through a frozen encoder and never the objects' state (pixels)."""
        return self.vision_embedding_dim > 0

    def read_vision_encoder(self) -> None:
        """Copy the encoder folder's spec and digest into the vision_* fields, and refuse what a pixel policy may
        not do. Reads only the folder's JSON (no torch)."""
        # A checkpoint's config names its encoder's shape itself: the folder it was trained from may be gone.
        # A folder not made yet (a config file naming where the encoder will be) is checked when the policy is built.
        from_checkpoint = self.uses_vision and not Path(self.vision_encoder_path or "").is_dir()
        if self.vision_encoder_path is not None and not from_checkpoint and Path(self.vision_encoder_path).exists():
            from lerobot_lfp.vision.encoder import read_encoder_meta

            meta = read_encoder_meta(self.vision_encoder_path)
            spec = meta["spec"]
            self.vision_cameras = list(spec["cameras"])
            self.vision_image_size = int(spec["image_size"])
            self.vision_channels = list(spec["channels"])
            self.vision_embedding_dim = int(spec["embedding_dim"])
            self.vision_encoder_digest = meta["digest"]
        if not self.uses_vision:
            return
        if not self.vision_cameras or self.vision_image_size <= 0 or not self.vision_channels:
            raise ValueError(f"vision_embedding_dim={self.vision_embedding_dim} needs vision_cameras, "
                             f"vision_image_size and vision_channels (set --policy.vision_encoder_path to an encoder "
                             f"folder), got {self.vision_cameras}, {self.vision_image_size}, {self.vision_channels}")
        if self.window_sampling != "uniform":
            raise ValueError(f"window_sampling={self.window_sampling!r} bounds windows by the objects' motion in "
                             f"observation.state, which a pixel policy may not read: use "
                             f"--policy.window_sampling=uniform --policy.short_window_share=0")
        if self.image_keys is not None and sorted(self.image_keys) != sorted(self.vision_cameras):
            raise ValueError(f"image_keys {self.image_keys} differ from the cameras {self.vision_cameras} the vision "
                             f"encoder was trained on; leave image_keys unset for a pixel policy")



@dataclass
class RecipeConfig(LfpConfig):
    """The part of the recipe all four types share (not registered itself): an MLP policy network, chunks of 16
    actions executed whole, the loss on 16 drawn steps of each window, and the continuous head's loss weighted 25x
    against the gripper's. Each part won its trial on validation cases (gcbc on play; bc on grasp_lift demos: 85% /
    85% on two seeds against the GRU's 70% / 60%; results/recipe/trials/recipe_grid.jsonl, docs/policies.md).
    """

    policy_network: str = "mlp"
    chunk_size: int = 16
    n_action_steps: int = 16
    loss_steps: int = 16
    continuous_loss_weight: float = 25.0


@dataclass
class PlayRecipeConfig(RecipeConfig):
    """Base of the play policies (lmp, gcbc), so the two differ only by the plan and gcbc's windows (GCBCConfig);
    not registered itself.

    On top of RecipeConfig, what the play trials of results/recipe/ chose on validation cases: the network fed
    goal - state, trained on steps at least 16 steps before their goal; windows bounded by the first scene change
    after their start, up to 200 frames (docs/policies.md#defaults-and-why). configs/*_paper.json
    and the study's paper recipe (`study.presets.PAPER_POLICY_NETWORK`) pin the paper's GRU with one action a step
    on uniform windows instead.
    """

    goal_state_difference: bool = True
    kappa_low: int = 17
    kappa_high: int = 200
    min_goal_offset: int = 16
    window_sampling: str = "scene_change"
    # lmp 58.8% over three seeds against 49.1% without these (window_start_and_standardisation.jsonl): the plain
    # reference MLP's inputs (the normalised state itself, goal - state over its own RMS), learning rate,
    # standardised targets with one loss weight, goal mix; each window trained at its first step only.
    state_embedding_dim: int = 0
    standardise_goal_difference: bool = True
    optimizer_lr: float = 1e-3
    relative_targets: str = "standard"
    continuous_loss_weight: float = 1.0
    short_window_share: float = 0.5
    loss_steps: int = 1
    loss_step_position: str = "start"
    # With the lights in the goal the play policies press 0 of 60 button test cases (goal_lights.jsonl):
    # a light toggles once per press, so its standardised goal - state change is about 8 where a hand's is
    # about 1, and it sends the hand away from the button; hidden, lmp presses 24 of 24 validation cases. None hides
    # the desk's lights (`state_names.DESK_GOAL_IGNORE`) when observation.state names them and nothing otherwise; the
    # policy writes the list it used back here when it is built, so config.json names it.
    goal_ignore: list[str] | None = None
    # continuous_quaternions.jsonl: the block's quaternion, signed w >= 0, flips sign when the block turns
    # past a half turn, and a quarter turn's goal - state then reads like three quarters the other way; a quarter of
    # the rotations' validation cases do. Signed like the current state, lmp reaches 86.8% against 76.0% on two seeds
    # at 6,000 steps (the rotations 26 against 9 of 32).
    continuous_quaternions: bool = True
    # A rate that decays over the run (2% warm-up, then down to 1% of `optimizer_lr` at the last step, however long
    # the run): gcbc 79.4 against 73.4% on three seeds at 15,000 steps, lmp 91.7 against 84.4% on two seeds
    # (lr_schedule_{gcbc,lmp}.jsonl); at the study's 30,000 steps gcbc's test cases 78.3 against 65.3%.
    lr_schedule: str = "cosine"


@dataclass
class DemoRecipeConfig(RecipeConfig):
    """Base of the demo policies (bc, mtbc); not registered itself. Absolute actions won bc's trials on demos
    (results/recipe/: 85% against 5% relative with the MLP and chunks, 70% against 45% with the GRU); mtbc learns
    from the same demos. Windows stay uniform over 16-32 frames: a demo is one task, so there is no scene change to
    bound them by.
    """

    action_space: str = "absolute"
