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
from lerobot.configs.types import NormalizationMode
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
    image_keys: list[str] | None = field(default_factory=list)  # state only (the pixel variant is not built yet)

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
            raise ValueError(f"mpc plans on observation.state only; got image_keys={self.image_keys}")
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
