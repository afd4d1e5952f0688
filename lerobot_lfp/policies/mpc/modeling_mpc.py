"""`mpc` as a LeRobot policy: training fits the ensemble's rolled-out predictions to play windows; acting plans
with the cross-entropy method through the ensemble toward the goal state and executes the plan's first action(s).

Batches: `observation.state` (B, T, D) normalised, `action` (B, T, 8) raw commands, `observation.ee_pose`
(B, T, 7) the raw end-effector pose (the processor's), T = train_horizon + 1. At run time the goal arrives stacked
onto the state as (B, 2, D), as for the play policies (`processor_lfp.StackGoalProcessorStep`).
"""

from __future__ import annotations

import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION, OBS_STATE
from torch import Tensor

from lerobot_lfp.envs.controller import ACTION_HIGH, ACTION_LOW
from lerobot_lfp.policies.common.action_codec import ActionCodec
from lerobot_lfp.policies.common.processor_lfp import EE_POSE
from lerobot_lfp.policies.common.state_names import state_name_index, state_names
from lerobot_lfp.policies.common.task_index import task_indices
from lerobot_lfp.policies.mpc.configuration_mpc import MPCConfig
from lerobot_lfp.policies.mpc.cost import goal_cost, state_weights
from lerobot_lfp.policies.mpc.dynamics import EnsembleDynamics
from lerobot_lfp.policies.mpc.goal_classifier import GoalClassifiers, classifier_cost
from lerobot_lfp.policies.mpc.latent import LatentWorld
from lerobot_lfp.policies.mpc.plan_prior import load_prior
from lerobot_lfp.policies.mpc.planner import cem_plan, shift

MODEL_ACTION_DIM = 7  # the codec's relative action: position offset, rotation vector, gripper in [-1, 1]
PLANNED_DIMS = 5  # what the planner chooses: position offset (3), turn about the vertical, gripper
YAW = 5  # the rotation vector's z in the model's action


def planned_to_model(planned: Tensor) -> Tensor:
    """(..., 5) planned actions -> (..., 7) the model's: no tilt, the gripper open (-1) or closed (+1)."""
    zeros = planned.new_zeros(*planned.shape[:-1], 2)
    grip = torch.where(planned[..., 4:5] > 0, 1.0, -1.0).to(planned.dtype)
    return torch.cat([planned[..., :3], zeros, planned[..., 3:4], grip], dim=-1)


def model_to_planned(model: Tensor) -> Tensor:
    """(..., 7) the model's actions -> (..., 5) planned ones (tilt dropped): the inverse of `planned_to_model` on
    what the planner can express."""
    return torch.cat([model[..., :3], model[..., YAW:YAW + 1], model[..., 6:7]], dim=-1)


class MPCPolicy(PreTrainedPolicy):
    config_class = MPCConfig
    name = "mpc"
    samples_at_run_time = True  # the planner samples its candidate action sequences

    def __init__(self, config: MPCConfig, dataset_meta=None, **kwargs) -> None:
        super().__init__(config)
        config.validate_features()
        self.config = config
        config.state_names = state_names(config, dataset_meta)  # the cost weights are resolved against them
        # Derived from the config at every load (not saved), so overriding the weights of a saved policy takes effect.
        cost_weight = state_weights(config.state_names, config.cost_weights)
        loss_weight = state_weights(config.state_names, config.model_loss_weights, default=1.0)
        self.world: LatentWorld | None = None
        if config.pixels:  # the model's state: the cameras' latent, then the proprio dims
            index = state_name_index(config.state_names, config.proprio_names, "proprio_names")
            self.register_buffer("proprio_index", index, persistent=False)
            self.world = LatentWorld(config.camera_keys, config.image_size, config.latent_dim, config.decoder_size)
            cost_weight = torch.cat([torch.full((config.latent_dim,), config.latent_cost_weight), cost_weight[index]])
            loss_weight = torch.cat([torch.ones(config.latent_dim), loss_weight[index]])
        self.register_buffer("cost_weight", cost_weight, persistent=False)
        self.register_buffer("loss_weight", loss_weight, persistent=False)
        self.model = EnsembleDynamics(config.ensemble_size, len(cost_weight), MODEL_ACTION_DIM,
                                      tuple(config.model_hidden_dims))
        self.codec = ActionCodec("relative", False, config.relative_position_scale, config.relative_rotation_scale,
                                 config.action_dim)
        self.model.predicted.copy_((self.loss_weight > 0).float())
        self.goal_classifiers = (GoalClassifiers(len(config.goal_tasks), config.state_dim,
                                                 config.goal_classifier_hidden_dim)
                                 if config.goal == "classifier" else None)
        self.generator: torch.Generator | None = None
        self.__dict__["prior"] = None  # kept out of the module tree: its weights stay in its own checkpoint
        if config.prior_policy_path is not None:
            self.attach_prior(load_prior(config.prior_policy_path, config.state_dim))
        self.reset()

    # ----- LeRobot API -----------------------------------------------------------------------------
    def get_optim_params(self) -> dict:
        return self.parameters()

    def reset(self) -> None:
        self._plan: Tensor | None = None  # (B, H, 5): the warm start for the next planning step
        self._queue: Tensor | None = None  # (B, n, 8): planned commands not executed yet
        self._queue_pos = 0
        self._goal: Tensor | None = None
        self._task: Tensor | None = None  # (B,) goal=classifier: each row's task index
        self._start: Tensor | None = None  # (B, D) goal=classifier: the state when the row's task was given

    def forward(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict]:
        parts = self._window_losses(batch)
        errors, mask = parts["prediction"], parts["mask"]
        per_window = (errors * mask).sum(1) / mask.sum(1).clamp(min=1)  # (B,)
        info = {"model_error_h1": float(errors[:, 0].mean().detach()),
                f"model_error_h{errors.shape[1]}": float(errors[:, -1].mean().detach())}
        if self.world is not None:  # pixels: the decoder's reconstructions make the latent describe the scene
            predicted_recon = (parts["predicted_reconstruction"] * mask).sum(1) / mask.sum(1).clamp(min=1)
            per_window = (per_window + self.config.reconstruction_weight * parts["reconstruction"]
                          + self.config.predicted_reconstruction_weight * predicted_recon)
            info["reconstruction"] = float(parts["reconstruction"].mean().detach())
            info["predicted_reconstruction"] = float(predicted_recon.mean().detach())
        if reduction == "none":
            return per_window, info
        loss = per_window.mean()
        info["loss"] = float(loss.detach())
        return loss, info

    @torch.no_grad()
    def validation_metrics(self, batch: dict[str, Tensor]) -> dict[str, float]:
        """The held-out prediction error (mean squared, normalised state; with pixels, the latent and proprio dims)
        after 1, H/2 and H rolled-out steps, beside that of predicting no change at all (the reference a model must
        beat); with pixels also the decoder's reconstruction error (summed over pixels)."""
        was_training = self.training
        self.eval()
        try:
            parts = self._window_losses(batch)
        finally:
            self.train(was_training)
        errors, still = parts["prediction"], parts["no_change"]
        h = errors.shape[1]
        out = {}
        for k in sorted({1, max(1, h // 2), h}):
            out[f"val_model_error_h{k}"] = float(errors[:, k - 1].mean())
            out[f"val_no_change_error_h{k}"] = float(still[:, k - 1].mean())
        if "reconstruction" in parts:
            out["val_reconstruction"] = float(parts["reconstruction"].mean())
        return out

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor]) -> Tensor:
        """Plan when the last plan's executed part is used up (or the goal changed), then its next action."""
        self.eval()
        current, goal, ee_pose = self._inputs(batch)
        changed = self._goal is None or self._goal.shape != goal.shape or bool((self._goal - goal).abs().max() > 1e-6)
        if self.goal_classifiers is not None:
            task = task_indices(batch, self.config.goal_tasks, current.shape[0], current.device,
                                "goal='classifier' picks each episode's classifier by its task",
                                "no goal classifier for task(s) {unknown}; this policy has classifiers for {names}")
            new = self._task is None or self._task.shape != task.shape or bool((self._task != task).any())
            if new or changed:
                self._start = current.clone()  # the task's classifier judges changes from here
            self._task, changed = task, changed or new
        if changed:
            self._plan = None  # a new goal (a chain's next one): the old plan's warm start is for the old goal
        self._goal = goal
        if changed or self._queue is None or self._queue_pos >= self._queue.shape[1]:
            plan = self.plan(current, goal, ee_pose)
            self._queue, self._queue_pos = self._compose(plan[:, : self.config.n_action_steps], ee_pose), 0
        action = self._queue[:, self._queue_pos]
        self._queue_pos += 1
        return action

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor]) -> Tensor:
        """The whole planned sequence (B, horizon, 8) as absolute commands (`_compose`)."""
        self.eval()
        current, goal, pose = self._inputs(batch)
        return self._compose(self.plan(current, goal, pose), pose)

    def plan(self, current: Tensor, goal: Tensor, ee_pose: Tensor | None = None) -> Tensor:
        """(B, D) normalised state and goal -> (B, horizon, 5) planned actions; keeps the warm start. `ee_pose` (B, 7),
        the raw pose, is needed with a plan prior (its chunks are decoded from it)."""
        cfg = self.config
        self._check_trained()
        b = current.shape[0]
        if self._plan is None or self._plan.shape[0] != b:
            self._plan = current.new_zeros(b, cfg.horizon, PLANNED_DIMS)

        def cost(candidates: Tensor) -> Tensor:  # (B, N, H, 5) -> (B, N)
            n = candidates.shape[1]
            start = current[:, None].expand(-1, n, -1).reshape(b * n, -1)
            predicted = self.model.rollout(start, planned_to_model(candidates).reshape(b * n, cfg.horizon, -1))
            predicted = predicted.view(cfg.ensemble_size, b, n, cfg.horizon, -1)
            if self.goal_classifiers is None:
                return goal_cost(predicted, goal, self.cost_weight, cfg.terminal_weight)
            logits = self.goal_classifiers.task_logits(self._task, self._start, predicted.transpose(0, 1))
            return classifier_cost(logits.transpose(0, 1), cfg.terminal_weight, cfg.goal_classifier_cost)

        first = None if self.prior is None else self._prior_candidates(current, goal, ee_pose)
        best, mean = cem_plan(cost, self._plan, cfg.initial_std, cfg.num_iterations, cfg.num_samples,
                              cfg.num_elites, cfg.min_std, self.generator, first)
        self._plan = shift(mean, cfg.n_action_steps)
        return best

    @torch.no_grad()
    def planning_ms(self, task: str = "", repeats: int = 20) -> float:
        """Wall time of one planning step for one env (median of `repeats`, after 3 warm-up steps), in ms: what the
        study reports beside mpc's success. Planner state is reset before and after."""
        import statistics
        import time

        d = self.config.state_dim
        pose = torch.tensor([[0.4, 0.0, 0.25, 0.0, 1.0, 0.0, 0.0]])
        goal = torch.zeros(1, d)
        goal[:, :3] = 0.5
        batch = {OBS_STATE: torch.stack([torch.zeros(1, d), goal], 1), EE_POSE: pose,
                 "task": [task or (self.config.goal_tasks or ["none"])[0]]}
        size = self.config.image_size
        batch.update({k: torch.rand(1, 2, 3, size, size) for k in self.config.camera_keys})
        self.reset()
        times = []
        for i in range(repeats + 3):
            start = time.perf_counter()
            self._queue = None  # the last plan used up: this call plans, as a control step with a new plan does
            self.select_action(batch)
            if i >= 3:
                times.append(1000 * (time.perf_counter() - start))
        self.reset()
        return statistics.median(times)

    def attach_goal_classifiers(self, classifiers: GoalClassifiers) -> None:
        """Plan toward these fitted classifiers from now on (`config.goal` and `goal_tasks` must say so)."""
        cfg = self.config
        if cfg.goal != "classifier" or not cfg.goal_tasks or len(cfg.goal_tasks) != classifiers.num_tasks:
            raise ValueError(f"set goal='classifier' and one goal_tasks name per classifier first; got goal="
                             f"{cfg.goal!r}, goal_tasks={cfg.goal_tasks}, {classifiers.num_tasks} classifiers")
        self.goal_classifiers = classifiers
        self.reset()

    def attach_prior(self, prior) -> None:
        """Draw the first round's candidates from this lmp's plan proposal (`config.prior_*` must be set)."""
        cfg = self.config
        if cfg.prior_state_scale is None or cfg.prior_state_shift is None:
            raise ValueError("set prior_state_scale and prior_state_shift first (`lerobot-lfp mpc-prior` does)")
        if len(cfg.prior_state_scale) != cfg.state_dim or len(cfg.prior_state_shift) != cfg.state_dim:
            raise ValueError(f"prior_state_scale / prior_state_shift have {len(cfg.prior_state_scale)} / "
                             f"{len(cfg.prior_state_shift)} entries; the state has {cfg.state_dim}")
        self.__dict__["prior"] = prior
        self.reset()

    def _prior_candidates(self, current: Tensor, goal: Tensor, ee_pose: Tensor | None) -> Tensor:
        """(B, prior_samples, horizon, 5): the prior's chunks for this state and goal, as planned actions."""
        cfg = self.config
        if ee_pose is None:
            raise ValueError("planning with a plan prior needs the raw end-effector pose (observation.ee_pose)")
        prior = self.prior.to(current.device)
        scale = torch.as_tensor(cfg.prior_state_scale, dtype=current.dtype, device=current.device)
        offset = torch.as_tensor(cfg.prior_state_shift, dtype=current.dtype, device=current.device)
        chunks = prior.sample_chunks(current * scale + offset, goal * scale + offset, ee_pose, cfg.prior_samples,
                                     self.generator)
        return self._planned_from_commands(chunks, ee_pose)

    def generate_model_card(self, dataset_repo_id: str, model_type: str, license: str | None,
                            tags: list[str] | None):
        from lerobot_lfp.hub.model_card import card_head

        return card_head(dataset_repo_id, model_type, license, tags)

    # ----- helpers ---------------------------------------------------------------------------------
    def _window_losses(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        """Per window and step (B, H): the rolled-out prediction's squared error (the members' mean, under the
        model's loss weights), that of predicting no change, and the mask of real next frames; with pixels also the
        reconstructions (`LatentWorld.losses`)."""
        state, actions = batch[OBS_STATE], batch[ACTION]
        if state.dim() != 3:
            raise ValueError(f"{OBS_STATE} has shape {tuple(state.shape)}; training expects windows (B, T, D)")
        ee_pose = batch.get(EE_POSE)
        if ee_pose is None:
            raise ValueError(f"mpc needs the raw end-effector pose {EE_POSE} (its processor's lfp_raw_ee_pose step)")
        h = self.config.train_horizon
        if state.shape[1] < h + 1:
            raise ValueError(f"windows of {state.shape[1]} frames; train_horizon={h} needs {h + 1}")
        encoded, _ = self.codec.encode(actions[:, :h], ee_pose[:, :h])
        pad = batch.get(f"{OBS_STATE}_is_pad")
        valid = (torch.ones(state.shape[0], h, dtype=torch.bool, device=state.device) if pad is None
                 else ~pad[:, 1 : h + 1])
        valid = valid & ~batch.get(f"{ACTION}_is_pad", torch.zeros_like(valid, dtype=torch.bool))[:, :h]
        if self.world is not None:
            proprio = state[:, : h + 1].index_select(-1, self.proprio_index)
            if self.training:
                latent = proprio.new_zeros(*proprio.shape[:-1], self.config.latent_dim)
                self.model.fit_change_scale(self.world.join(latent, proprio), unit_dims=self.config.latent_dim)
            self._check_trained()
            images = {k: batch[k][:, : h + 1] for k in self.config.camera_keys if k in batch}
            out = self.world.losses(self.model, images, proprio, encoded, self.loss_weight)
            return {**out, "mask": valid.float()}
        if self.training:
            self.model.fit_change_scale(state[:, : h + 1])
        self._check_trained()
        predicted = self.model.rollout(state[:, 0], encoded)  # (E, B, H, D)
        errors = self._weighted_mean((predicted - state[None, :, 1 : h + 1]) ** 2).mean(0)  # (B, H)
        still = self._weighted_mean((state[:, 1 : h + 1] - state[:, :1]) ** 2)
        return {"prediction": errors, "no_change": still, "mask": valid.float()}

    def _check_trained(self) -> None:
        if not bool(self.model.change_scale.any()):
            raise ValueError("this mpc model was never trained (its change scale is unset): train it first")

    def _compose(self, planned: Tensor, ee_pose: Tensor) -> Tensor:
        """(B, n, 5) planned actions from the pose (B, 7) -> (B, n, 8) absolute commands, each offset composed onto the
        command before it, as the model rolled them out. Executing several planned actions each from the hand's
        actual pose instead would add up the controller's lag behind its commands."""
        out = []
        for h in range(planned.shape[1]):
            action = self._command(planned[:, h], ee_pose)
            out.append(action)
            ee_pose = action[:, :7]
        return torch.stack(out, dim=1)

    def _planned_from_commands(self, commands: Tensor, ee_pose: Tensor) -> Tensor:
        """(B, N, C, 8) absolute command sequences from the pose (B, 7) -> (B, N, horizon, 5) planned actions, each
        command as an offset from the one before (the inverse of `_compose`). A sequence shorter than the horizon
        holds its last command."""
        n, c, h = commands.shape[1], commands.shape[2], self.config.horizon
        if c < h:
            commands = torch.cat([commands, commands[:, :, -1:].expand(-1, -1, h - c, -1)], dim=2)
        commands = commands[:, :, :h]
        previous = torch.cat([ee_pose[:, None, None, :7].expand(-1, n, 1, -1), commands[:, :, :-1, :7]], dim=2)
        encoded, _ = self.codec.encode(commands, previous)  # clamped to one step's reach
        return model_to_planned(encoded)

    def _command(self, planned: Tensor, ee_pose: Tensor) -> Tensor:
        """(B, 5) planned action -> (B, 8) the env's absolute command, inside the playground's action box."""
        action = self.codec.decode(planned_to_model(planned), None, ee_pose)
        low, high = (torch.as_tensor(b, dtype=action.dtype, device=action.device) for b in (ACTION_LOW, ACTION_HIGH))
        return torch.maximum(torch.minimum(action, high), low)

    def _weighted_mean(self, squared: Tensor) -> Tensor:
        """Mean over the state's parts under the model's loss weights."""
        return (squared * self.loss_weight).sum(-1) / self.loss_weight.sum().clamp(min=1e-8)

    def _inputs(self, batch: dict[str, Tensor]) -> tuple[Tensor, Tensor, Tensor]:
        """The current and goal states in the model's space (B, D) (with pixels: the cameras' latents joined with the
        proprio dims) and the raw end-effector pose (B, 7)."""
        state = batch[OBS_STATE]
        if state.dim() != 3 or state.shape[1] != 2:
            raise ValueError(f"mpc needs a goal: {OBS_STATE} stacked as (B, 2, D) with the goal (the playground env "
                             f"and the lfp_stack_goal processor step do this); got shape {tuple(state.shape)}")
        ee_pose = batch.get(EE_POSE)
        if ee_pose is None:
            raise ValueError(f"mpc needs the raw end-effector pose {EE_POSE} (its processor's lfp_raw_ee_pose step)")
        if ee_pose.dim() == 3:
            ee_pose = ee_pose[:, 0]
        if self.world is not None:
            images = {}
            for key in self.config.camera_keys:
                image = batch.get(key)
                if image is None or image.dim() != 5 or image.shape[1] != 2:
                    raise ValueError(f"the pixel mpc needs {key} stacked with its goal image as (B, 2, 3, H, W) (the "
                                     f"playground env with this camera and the lfp_stack_goal step do this); got "
                                     f"{None if image is None else tuple(image.shape)}")
                images[key] = image
            state = self.world.join(self.world.encode(images), state.index_select(-1, self.proprio_index))
        return state[:, 0], state[:, 1], ee_pose
