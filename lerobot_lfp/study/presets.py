"""The sizes of one run of the study. `smoke` checks the machinery in CI, `state` is sized for 2 CPU cores and 2.5 h
(from its jobs' measured times), `pixels-gpu` for one GPU."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

# The paper's averages over its 18 tasks (Lynch et al. 2019, Fig. 6 and Table 1), in 0..1.
PAPER = {
    "state": {"lmp": 0.855, "gcbc": 0.779, "bc": 0.703, "mtbc": 0.662},
    "perturbed_0.4m": {"lmp": 0.788, "gcbc": 0.683, "bc": 0.232},
    "pixels": {"lmp": 0.694, "bc": 0.665, "gcbc": 0.587},
    "coverage_play_vs_demos": 4.2,
    "coverage_play_vs_random": 14.4,
}


# The paper's action recipe (absolute poses, one discretized logistic mixture over all 8 dims, the gripper
# included); the same fields as configs/*_paper.json. The study trains lmp and gcbc with it beside the defaults.
# The GRU with one action a step: the paper's policy network (and lmp's / gcbc's defaults before the play recipe).
# With the paper's windows: kappa ~ U{16..32} on every step, and one loss weight for all action dims.
PAPER_POLICY_NETWORK = {"policy_network": "rnn", "goal_state_difference": False, "chunk_size": 1,
                        "n_action_steps": 1, "kappa_low": 16, "kappa_high": 32, "min_goal_offset": 0,
                        "window_sampling": "uniform", "loss_steps": 0, "continuous_loss_weight": 1.0,
                        "loss_step_position": "uniform", "short_window_share": 0.0, "state_embedding_dim": 64,
                        "standardise_goal_difference": False, "optimizer_lr": 0.0002, "relative_targets": "reach",
                        "goal_ignore": [], "continuous_quaternions": False,
                        "lr_schedule": "constant"}
PAPER_RECIPE = ["--policy.action_space=absolute", "--policy.gripper_head=continuous",
                "--policy.action_head=logistic_mixture", "--policy.num_mixtures=10", "--policy.num_bins=256",
                "--policy.mixture_init_log_scale=0.0", "--policy.mixture_log_scale_min=-7.0",
                *(f"--policy.{k}={str(v).lower()}" for k, v in PAPER_POLICY_NETWORK.items())]
# lmp's own fields of the paper recipe
PAPER_RECIPE_LMP = ["--policy.beta=0.01", "--policy.recognition_stride=1", "--policy.replan_every=32"]


# The study's three datasets (repo ids of the local LeRobotDatasets it collects).
REPO_IDS = {"play": "local/lfp_play", "demos": "local/lfp_demos", "random": "local/lfp_random"}

PIXEL_WINDOWS = ["--policy.window_sampling=uniform", "--policy.kappa_high=32", "--policy.loss_steps=0",
                 "--policy.loss_step_position=uniform", "--policy.short_window_share=0",
                 "--policy.continuous_quaternions=false"]


@dataclass(frozen=True)
class Preset:
    name: str
    play_minutes: float
    episode_minutes: float
    demos_per_task: int
    random_minutes: float
    steps: dict[str, int]  # optimizer steps per policy type
    save_every: dict[str, int]  # checkpoints kept as candidates for validation-based selection
    ablation_minutes: tuple[float, ...]  # smaller play budgets (the whole play is the last point: ablation_budgets)
    ablation_steps: int
    val_episodes_per_task: int
    test_episodes_per_task: int
    perturbations: tuple[float, ...]
    perturbed_episodes_per_task: int
    perturbed_policies: tuple[str, ...] = ("lmp", "gcbc", "bc")
    cameras: tuple[str, ...] = ()
    image_size: int = 128
    episode_length: int = 300
    batch_size: int = 64
    # Per policy type, where it differs from `batch_size` (the play recipe's trials ran 256 windows a step: one
    # trained step each, results/recipe/). The paper-recipe runs keep `batch_size`, the paper-era study's.
    batch_sizes: dict[str, int] = field(default_factory=dict)
    eval_batch_size: int = 10
    device: str = "cpu"
    tsne_windows: int = 512
    tsne_demos_per_task: int = 10
    lanes: int = 2  # training/eval processes run side by side
    threads_per_lane: int = 1
    policy_overrides: dict[str, list[str]] = field(default_factory=dict)
    paper_recipe_policies: tuple[str, ...] = ("lmp", "gcbc")  # also trained as <type>_paper with PAPER_RECIPE
    # Their optimizer steps (batch `batch_size`) where they differ from `steps` (None: the same as the type's own).
    paper_recipe_steps: int | None = None
    # Evaluated on chains of five goals (CALVIN's); "mpc" (goal states) where `mpc_goals` has "state".
    chain_policies: tuple[str, ...] = ("lmp", "gcbc", "mtbc")
    test_chains: int = 100
    mpc_test_chains: int = 20  # mpc plans tens of ms a control step: the first ones of the same test chains
    # Random streams of a sampling policy's draws over the same test chains (`evaluation.chains`; a policy that draws
    # nothing runs one): one stream's average length moves by tenths with the stream alone.
    chain_rng_streams: int = 1
    # Planning from play (`mpc`, trained on the same play): "state" plans toward the goal states, "classifier" toward
    # success classifiers fitted from `goal_examples` examples per task (train-split cases). Each plans for tens of
    # ms a control step, so it is scored on the first `mpc_test_episodes_per_task` of the same test cases.
    mpc_goals: tuple[str, ...] = ()
    mpc_test_episodes_per_task: int = 5
    goal_examples: int = 5
    # Scene goals (`envs.scene_goals`) the chosen checkpoints of these policies are also tested on, unperturbed:
    # withdrawn-hand goals on the 15 tasks that have them, `withdrawn_episodes_per_task` each, and
    # `compound_test_cases` goals of two tasks' changes (half of them with a light).
    scene_goal_policies: tuple[str, ...] = ("lmp", "gcbc")
    withdrawn_episodes_per_task: int = 20
    compound_test_cases: int = 100
    seed: int = 1000

    def __post_init__(self):
        if any(not 0 < m < self.play_minutes for m in self.ablation_minutes):
            raise ValueError(f"preset {self.name!r}: ablation_minutes {self.ablation_minutes} must lie between 0 and "
                             f"play_minutes {self.play_minutes:g} (the whole play is the ablation's last budget)")
        if "mpc" in self.chain_policies and "state" not in self.mpc_goals:
            raise ValueError(f"preset {self.name!r}: chain_policies has 'mpc' but mpc_goals {self.mpc_goals} has no "
                             "'state' (the chains give mpc goal states)")

    def batch_of(self, policy: str) -> int:
        return self.batch_sizes.get(policy, self.batch_size)

    def ablation_budgets(self) -> tuple[float, ...]:
        """Minutes of play of each point of the play-budget ablation: the smaller budgets, then the whole play. Each
        is its own lmp run of `ablation_steps` (the whole play's too, not a checkpoint of the main run: with a
        decaying rate that checkpoint is taken mid-schedule, while the smaller runs have decayed by their last step)."""
        return (*self.ablation_minutes, self.play_minutes)

    def to_dict(self) -> dict:
        return asdict(self)


PRESETS = {
    "smoke": Preset(
        name="smoke", play_minutes=2, episode_minutes=1, demos_per_task=1, random_minutes=1,
        steps={"lmp": 20, "gcbc": 20, "mtbc": 20, "bc": 10, "mpc": 10},
        save_every={"lmp": 10, "gcbc": 10, "mtbc": 20, "bc": 10, "mpc": 10},
        ablation_minutes=(1,), ablation_steps=10, val_episodes_per_task=1, test_episodes_per_task=1,
        perturbations=(0.0, 0.4), perturbed_episodes_per_task=1, episode_length=40, batch_size=8, test_chains=2,
        eval_batch_size=1, tsne_windows=64, tsne_demos_per_task=1, mpc_goals=("state", "classifier"),
        mpc_test_episodes_per_task=1, goal_examples=1, chain_policies=("lmp", "gcbc", "mtbc", "mpc"), mpc_test_chains=1,
        chain_rng_streams=2, withdrawn_episodes_per_task=1, compound_test_cases=2,
        policy_overrides={**{t: ["--policy.rnn_hidden_dim=32", "--policy.state_hidden_dims=[32]"]
                             for t in ("lmp", "gcbc", "bc", "mtbc")},
                          "mpc": ["--policy.ensemble_size=2", "--policy.model_hidden_dims=[32]",
                                  "--policy.num_samples=16", "--policy.num_elites=4"]},
    ),
    "state": Preset(
        name="state", play_minutes=180, episode_minutes=3, demos_per_task=100, random_minutes=60,
        # lmp trains 30,000 steps: its validation success still rose there on 180 min of play (71.5 / 78.5 / 84.0% at
        # 6k / 20k / 30k on validation). Fair budgets: gcbc as many steps as lmp (they differ
        # only by the plan); mtbc 15,000, lmp's steps per minute of data (167) on its 88 min of demos; each bc 1,000
        # on ~5 min of demos, 1.2x lmp's steps per minute (2,000, its validation trials' budget, takes 58 min of a core
        # over the 18 tasks). Checkpoints every 5,000, chosen on 6 validation cases a
        # task (108 episodes).
        # mpc (not run by this preset, below): 6,000 steps, the budget of results/mpc (26 min on one core).
        steps={"lmp": 30000, "gcbc": 30000, "mtbc": 15000, "bc": 1000, "mpc": 6000},
        save_every={"lmp": 5000, "gcbc": 5000, "mtbc": 5000, "bc": 500, "mpc": 6000},
        # Sized to 2.5 h from measured job times (lmp 60-80 min, gcbc 14, a paper-recipe run of 5,000 steps 36, an
        # evaluation 7-10): the play-budget ablation trains 5,000 steps on 30, 60 and all 180 min of play, each
        # picked on validation at 2,500 or 5,000 (its own run on all the play, not the main run's 5,000-step
        # checkpoint, which under a decaying rate is taken at nearly the full rate),
        # the paper's recipe only lmp (5,000 steps of 64), perturbed starts at 0.2 and 0.4 m, and no mpc (its
        # training, planning evaluations and chains, about 50 min of a core: results/mpc, or the `smoke` preset).
        ablation_minutes=(30, 60), ablation_steps=5000, val_episodes_per_task=6, test_episodes_per_task=20,
        perturbations=(0.0, 0.2, 0.4), perturbed_episodes_per_task=10, paper_recipe_policies=("lmp",),
        paper_recipe_steps=5000,
        # lmp and gcbc train one step of each window (loss_step_position="start"): 256 windows, their trials' batch;
        # mpc (when a preset names it) 256, the batch of results/mpc's 6,000 steps.
        batch_sizes={"lmp": 256, "gcbc": 256, "mpc": 256},
        # lmp draws its plans: on the same 100 validation chains its chosen checkpoint averages 2.77 on one stream and
        # 3.22 on another (docs/evaluation.md#chains), so its test chains average 5 streams (513 s for the five).
        chain_rng_streams=5,
    ),
    # The study with both 128 px cameras, sized for one GPU: image encoders trained end to end beside the full
    # observation.state (objects included), so it is not a pixels-only study; the CPU pixel recipe (frozen encoder,
    # proprioception only) is docs/pixels.md's.
    "pixels-gpu": Preset(
        name="pixels-gpu", play_minutes=180, episode_minutes=3, demos_per_task=100, random_minutes=60,
        steps={"lmp": 30000, "gcbc": 30000, "mtbc": 15000, "bc": 3000},
        save_every={"lmp": 5000, "gcbc": 5000, "mtbc": 5000, "bc": 1000},
        ablation_minutes=(30, 60), ablation_steps=15000, val_episodes_per_task=2, test_episodes_per_task=20,
        perturbations=(0.0, 0.2, 0.4), perturbed_episodes_per_task=10, cameras=("static", "gripper"),
        image_size=128, device="cuda", lanes=1, threads_per_lane=8,
        # Scene-change windows run to 200 frames: 64 of them with two 128 px cameras would not fit in memory.
        policy_overrides={t: PIXEL_WINDOWS for t in ("lmp", "gcbc")},
    ),
}


def get_preset(name: str) -> Preset:
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; expected one of {sorted(PRESETS)}")
    return PRESETS[name]
