"""Configuration of `--policy.type=mpc`.

Planning from play: an ensemble of networks learns how an action changes `observation.state` from play's own
(state, action, next state) triples, with a loss over `train_horizon` rolled-out steps; at run time a
cross-entropy-method planner draws action sequences, predicts each one's future with the ensemble, scores it by
its weighted distance to the goal state, executes the first action of the best and plans again (warm-started).

Actions are planned relative to the current end-effector pose, as the play policies predict them
(`action_codec`): a position offset of at most `relative_position_scale` metres, a turn about the vertical of at
most `relative_rotation_scale` radians, and the gripper open or closed; the env gets the absolute command.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs.policies import PreTrainedConfig
from lerobot.configs.types import FeatureType, NormalizationMode
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_lfp.policies.common.configuration_lfp import WindowHooks

# Weight of each part of observation.state in the goal cost, by name prefix (normalised units); parts not named
# cost nothing. The hand's position counts most: where the goal has the hand is the plan's surest guide (validation
# trials, results/mpc/README.md: weight 0.3, 3, 10, 30 solved 4, 8, 11, 15 of 28 door, drawer and button cases); the
# objects and articulations next; the arm's joints, the fingers' width and the buttons (which spring back) not at all.
DEFAULT_COST_WEIGHTS = {"ee_x": 30.0, "ee_y": 30.0, "ee_z": 30.0, "block_x": 3.0, "block_y": 3.0, "block_z": 3.0,
                        "block_q": 0.5, "door": 5.0, "drawer": 5.0, "light_": 5.0}
# Weight of each part of observation.state in the model's loss, by name prefix; parts not named count 1. A part
# weighted 0 is not predicted: the model carries it over unchanged. The buttons spring back within a few frames and
# their tiny range makes their normalised values jump by tens of units, which would swamp the loss (measured on
# play: one-step squared changes of 0.08-0.17 against < 0.002 for the hand); the hand's quaternion flips sign
# between its two equivalent forms in play (0.07 for qy), which no model can predict; the arm's joints follow the
# hand (the controller's inverse kinematics), cost nothing, and over a plan's horizon are better held than predicted
# (on held-out play the networks predicted joint5 and joint7 worse than "no change").
DEFAULT_MODEL_LOSS_WEIGHTS = {"button_": 0.0, "joint": 0.0, "ee_q": 0.1}
PLANNERS = ("cem",)
GOALS = ("state", "classifier")


@PreTrainedConfig.register_subclass("mpc")
@dataclass
class MPCConfig(WindowHooks, PreTrainedConfig):
    # The model: `ensemble_size` MLPs, each predicting the change of the normalised state from the normalised
    # state and the encoded action, trained on windows of `train_horizon` actions rolled out from their first
    # state (the multi-step loss keeps a plan's predictions sound past one step).
    ensemble_size: int = 5
    model_hidden_dims: tuple[int, ...] = (256, 256)
    train_horizon: int = 10
    model_loss_weights: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_MODEL_LOSS_WEIGHTS))
    # The planner (CEM): `num_samples` sequences of `horizon` actions a round, `num_iterations` rounds, each
    # refitting a Gaussian to the `num_elites` cheapest; the next control step starts from this one's mean,
    # shifted by one step.
    planner: str = "cem"
    horizon: int = 10
    # 96 / 12: as good as 128 / 16 on the validation trials (16 against 15 of 28 cases, results/mpc/README.md) and
    # faster (the speed target: one planning step within 33 ms).
    num_samples: int = 96
    num_elites: int = 12
    num_iterations: int = 3
    initial_std: float = 0.6
    min_std: float = 0.05
    # Executed actions of each plan before planning again (1: replan at every step).
    n_action_steps: int = 1
    # The goal cost: weights by state name prefix (see DEFAULT_COST_WEIGHTS), summed over the planned steps
    # with the last step counted `terminal_weight` times; the ensemble's members' costs are averaged.
    cost_weights: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_COST_WEIGHTS))
    terminal_weight: float = 5.0
    # What the planner steers toward: "state", the goal state the env gives (the cost above); or "classifier", the
    # predicted success of per-task classifiers fitted from a few examples of success (`lerobot-lfp
    # goal-classifiers`, which fills `goal_tasks`; the env's task name picks the classifier).
    goal: str = "state"
    goal_tasks: list[str] | None = None
    goal_classifier_hidden_dim: int = 64
    goal_classifier_cost: str = "log_prob"  # per planned state: -log p(success), or "logit": -min(logit, 5)
    # LMP's plan proposal as the planner's first proposal (`lerobot-lfp mpc-prior`, policies/mpc/plan_prior.py): a
    # trained lmp (policy_network=mlp) at `prior_policy_path` proposes `prior_samples` plans a planning step, each
    # decoded into its action chunk; the first round scores those instead of Gaussian draws. `prior_state_scale` and
    # `prior_state_shift` map this policy's normalised state into the prior's (set by the command).
    prior_policy_path: str | None = None
    prior_samples: int = 32
    prior_state_scale: list[float] | None = None
    prior_state_shift: list[float] | None = None
    # observation.state's names, which the weights above are resolved against: filled from the dataset when the
    # policy is made, and saved with it, so a saved policy takes new weights (`--policy.cost_weights=...`).
    state_names: list[str] | None = None
    # Relative action scales (metres, radians), as in the play policies' relative actions.
    relative_position_scale: float = 0.05
    relative_rotation_scale: float = 0.35
    # Training.
    optimizer_lr: float = 1e-3
    optimizer_weight_decay: float = 0.0
    optimizer_grad_clip_norm: float = 10.0
    lr_schedule: str = "constant"  # or "cosine", as the play policies' (WindowHooks.get_scheduler_preset)
    lr_warmup_fraction: float = 0.02
    push_to_hub: bool = False
    pretrained_revision: str | None = None  # 0.6 writes it; declared so 0.4.4 loads 0.6 checkpoints
    # Pixels: with `image_keys` (cameras of the dataset, e.g. ["observation.images.static"]) the model lives in a
    # latent space learned from those cameras (policies/mpc/latent.py: encoder, decoder, latent dynamics), joined with
    # the robot's own sensing, the observation.state parts named by the prefixes `proprio_names`; the rest of the
    # state (objects, articulations) is not used. The goal is the goal image(s) with the goal state's proprio part; the
    # cost is the latent's squared distance, `latent_cost_weight` a dimension, plus `cost_weights` on the proprio dims.
    # Training adds the decoder's reconstruction of every frame and of the predicted frames to the rolled-out loss.
    # Empty: plan on observation.state itself.
    image_keys: list[str] | None = field(default_factory=list)
    proprio_names: list[str] = field(default_factory=lambda: ["ee_", "gripper_width"])
    latent_dim: int = 64
    decoder_size: int = 32
    latent_cost_weight: float = 1.0
    reconstruction_weight: float = 1.0
    predicted_reconstruction_weight: float = 1.0

    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.IDENTITY,
            "STATE": NormalizationMode.MEAN_STD,
            "ACTION": NormalizationMode.IDENTITY,  # raw commands: the codec turns them into relative offsets
        }
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        positive = {"ensemble_size": self.ensemble_size, "train_horizon": self.train_horizon,
                    "horizon": self.horizon, "num_samples": self.num_samples, "num_elites": self.num_elites,
                    "num_iterations": self.num_iterations, "n_action_steps": self.n_action_steps}
        bad = {k: v for k, v in positive.items() if v < 1}
        if bad:
            raise ValueError(f"these mpc settings must be >= 1: {bad}")
        if self.num_elites > self.num_samples:
            raise ValueError(f"num_elites ({self.num_elites}) must be <= num_samples ({self.num_samples})")
        if self.n_action_steps > self.horizon:
            raise ValueError(f"n_action_steps ({self.n_action_steps}) must be <= horizon ({self.horizon})")
        if self.planner not in PLANNERS:
            raise ValueError(f"planner {self.planner!r} is not one of {PLANNERS}")
        if not 0 < self.min_std <= self.initial_std:
            raise ValueError(f"need 0 < min_std <= initial_std, got {self.min_std}, {self.initial_std}")
        negative = {k: v for k, v in {**self.cost_weights, **self.model_loss_weights}.items() if v < 0}
        if negative or self.terminal_weight < 0:
            raise ValueError(f"cost weights must be >= 0, got {negative or {'terminal_weight': self.terminal_weight}}")
        self.check_lr_schedule()
        if self.goal not in GOALS:
            raise ValueError(f"goal {self.goal!r} is not one of {GOALS}")
        if self.goal == "classifier" and not self.goal_tasks:
            raise ValueError("goal='classifier' needs fitted classifiers: run `lerobot-lfp goal-classifiers "
                             "--policy-path <trained mpc> --output-dir <dir>` and use the policy it writes")
        if self.goal_classifier_cost not in ("log_prob", "logit"):
            raise ValueError(f"goal_classifier_cost {self.goal_classifier_cost!r} is not 'log_prob' or 'logit'")
        if self.goal_classifier_hidden_dim < 1:
            raise ValueError(f"goal_classifier_hidden_dim must be >= 1, got {self.goal_classifier_hidden_dim}")
        if self.image_keys:
            self._check_pixel_settings()
        if self.prior_samples < 1:
            raise ValueError(f"prior_samples must be >= 1, got {self.prior_samples}")
        if self.prior_policy_path is not None:
            if self.prior_state_scale is None or self.prior_state_shift is None:
                raise ValueError(f"prior_policy_path={self.prior_policy_path!r} needs prior_state_scale and "
                                 "prior_state_shift: attach the prior with `lerobot-lfp mpc-prior --policy-path <mpc> "
                                 "--prior-path <lmp> --output-dir <dir>`")
            if self.num_elites > self.prior_samples + 1:
                raise ValueError(f"num_elites ({self.num_elites}) must be <= prior_samples + 1 "
                                 f"({self.prior_samples + 1}): the first round scores the prior's plans and the "
                                 "warm start")

    def _check_pixel_settings(self) -> None:
        if self.goal != "state":
            raise ValueError(f"the pixel mpc (image_keys={self.image_keys}) plans toward goal images: goal must be "
                             f"'state', got goal={self.goal!r}")
        if self.prior_policy_path is not None:
            raise ValueError(f"the pixel mpc (image_keys={self.image_keys}) takes no plan prior; got "
                             f"prior_policy_path={self.prior_policy_path!r}")
        if not self.proprio_names:
            raise ValueError("the pixel mpc needs the hand's pose in its model: proprio_names must name the "
                             "observation.state parts it joins to the latent (e.g. ['ee_', 'gripper_width'])")
        if self.latent_dim < 1:
            raise ValueError(f"latent_dim must be >= 1, got {self.latent_dim}")
        if self.decoder_size < 8 or self.decoder_size & (self.decoder_size - 1):
            raise ValueError(f"decoder_size must be a power of two >= 8, got {self.decoder_size}")
        weights = {"latent_cost_weight": self.latent_cost_weight, "reconstruction_weight": self.reconstruction_weight,
                   "predicted_reconstruction_weight": self.predicted_reconstruction_weight}
        negative = {k: v for k, v in weights.items() if v < 0}
        if negative:
            raise ValueError(f"these pixel mpc weights must be >= 0: {negative}")

    @property
    def pixels(self) -> bool:
        return bool(self.image_keys)

    @property
    def camera_keys(self) -> list[str]:
        """The cameras the model reads (none: the state variant), as the evaluation runner asks every config."""
        return sorted(self.image_keys or [])

    @property
    def image_size(self) -> int:
        """The cameras' side in pixels (all cameras share it; `validate_features` checks)."""
        return self.input_features[self.image_keys[0]].shape[-1] if self.pixels else 0

    # ----- windows, as lerobot-lfp train's in-memory sampler and LeRobot's loader read them -----------------
    @property
    def window_frames(self) -> int:
        return self.train_horizon + 1

    @property
    def kappa_low(self) -> int:
        return self.window_frames

    @property
    def kappa_high(self) -> int:
        return self.window_frames

    @property
    def window_sampling(self) -> str:
        return "uniform"

    @property
    def short_window_share(self) -> float:
        return 0.0

    @property
    def short_kappa_high(self) -> int:
        return self.window_frames

    # ----- LeRobot hooks: the delta indices, optimizer and state / action sizes are WindowHooks' -----------
    def validate_features(self) -> None:
        if ACTION not in self.output_features or OBS_STATE not in self.input_features:
            raise ValueError(f"mpc needs '{OBS_STATE}' and '{ACTION}'; got inputs {sorted(self.input_features)}, "
                             f"outputs {sorted(self.output_features)}")
        if self.action_dim != 8:
            raise ValueError(f"mpc plans the playground's 8-D action (x, y, z, quaternion, gripper); the dataset's "
                             f"action has {self.action_dim} dims")
        if self.state_dim < 7:
            raise ValueError(f"{OBS_STATE} has {self.state_dim} dims; mpc needs the end-effector pose as its first 7")
        cameras = sorted(k for k, ft in self.input_features.items() if ft.type is FeatureType.VISUAL)
        missing = [k for k in self.image_keys or [] if k not in cameras]
        if missing:
            raise ValueError(f"image_keys {missing} are not cameras of the dataset; it has {cameras or 'none'}")
        shapes = {k: tuple(self.input_features[k].shape) for k in self.image_keys or []}
        bad = {k: s for k, s in shapes.items() if len(s) != 3 or s[0] != 3 or s[1] != s[2]}
        if bad or len(set(shapes.values())) > 1:
            raise ValueError(f"the pixel mpc needs square (3, H, H) cameras of one size; got {shapes}")
