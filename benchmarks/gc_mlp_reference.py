"""The simple reference on play: a plain goal-conditioned MLP (Play-GCBC without the RNN), trained in minutes.

What play data allows before any recipe. Each sample is one frame t of a play session, a hindsight goal
frame t + d (d ~ U{goal_low..goal_high}, inside the session) and the operator's action at t, as an offset
from the current end-effector pose (position and world-frame rotation vector) plus the open/closed gripper.
Inputs: [state, goal, goal - state], standardised. 2 x `--hidden` ReLU MLP, MSE on the standardised pose
offsets, cross-entropy on the gripper, Adam. Scored by rolling it out on validation cases of all 18 tasks
in the plain gymnasium env (seed s: task s % 18). Not a policy type: a yardstick. `--until-event N` draws
d ~ U{goal_low..H(t)} instead, H(t) the frames to the end of the first scene change ending at least goal_low
frames after t (at most N; `lerobot_lfp.data.scene_changes`), `--event-mix p` for a share p of the samples.

    .venv/bin/python benchmarks/gc_mlp_reference.py --minutes 60 --goal-low 16 --goal-high 32
    .venv/bin/python benchmarks/gc_mlp_reference.py --minutes 180 --goal-low 1 --goal-high 200 --steps 20000
    .venv/bin/python benchmarks/gc_mlp_reference.py --chunk 16 --exec 16 --until-event 200 --cases 8
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from mlp_reference import parse_dims  # noqa: E402
from recipe_trials import simulate  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--minutes", type=int, default=60)
    p.add_argument("--goal-low", type=int, default=16)
    p.add_argument("--goal-high", type=int, default=32)
    p.add_argument("--steps", type=int, default=10000)
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--hidden", type=int, default=512)
    p.add_argument("--layers", type=int, default=2)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--cases", type=int, default=4, help="validation cases per task")
    p.add_argument("--val-at", nargs="*", type=int, default=[])
    p.add_argument("--abs", action="store_true", help="absolute pose targets instead of offsets")
    p.add_argument("--no-diff", action="store_true", help="inputs [state, goal] without goal - state")
    p.add_argument("--head", default="mse", choices=["mse", "bins"],
                   help="bins: each pose dim a categorical over --bins bins of [-3, 3] std, cross-entropy, argmax")
    p.add_argument("--bins", type=int, default=32)
    p.add_argument("--trace", default="", help="also roll out these tasks' first case and print the hand, "
                   "block and gripper every 10 steps, e.g. grasp_lift,push_red_button")
    p.add_argument("--chunk", type=int, default=1, help="predict this many future actions (relative to the "
                   "current pose); MSE head only")
    p.add_argument("--exec", type=int, default=1, help="run-time: execute this many of each chunk before re-querying")
    p.add_argument("--fixed-scale", action="store_true",
                   help="targets over the policies' fixed relative scales (5 cm, 0.35 rad), not standardised")
    p.add_argument("--reach-scale", action="store_true",
                   help="relative targets as the policies' codec makes them: entry j over (j + 1) x (5 cm, 0.35 rad), "
                        "clamped to [-1, 1], instead of standardised per dimension")
    p.add_argument("--pose-weight", type=float, default=1.0, help="weight of the pose MSE against the gripper's "
                   "cross-entropy (the policies' continuous_loss_weight)")
    p.add_argument("--keep", default="all", help="state dims fed in (state and goal), e.g. 0-7,15-29")
    p.add_argument("--until-event", type=int, default=0, help="goals d ~ U{goal_low..H(t)} instead, H(t) the frames "
                   "to the end of the first scene change (block, door, drawer, lights) ending >= goal_low ahead, "
                   "capped at this many frames (lerobot_lfp.data.scene_changes); 0: off")
    p.add_argument("--event-mix", type=float, default=1.0, help="share of samples drawn --until-event's way")
    p.add_argument("--velocity", type=int, default=0, help="also feed s(t) - s(t - K), K frames back inside the "
                   "session (0: none): the hand's motion tells the phase of a behaviour a single state does not")
    p.add_argument("--state-norm", action="store_true", help="inputs as the policies get them: state and goal over "
                   "the state's mean and std (no floor), goal - state over the state's std, not each over its own")
    p.add_argument("--std-floor", type=float, default=1e-3, help="added to each input's std before dividing by it")
    p.add_argument("--probe-mix", action="store_true", help="fit the input standardisation on goals drawn as the "
                   "training samples are (--until-event's mix), not on goals --goal-low..--goal-high ahead")
    p.add_argument("--fixed-mix", action="store_true", help="choose once per frame whether its goals are short or "
                   "reach to the scene change (as the policies' mix_short_windows does), not per sample")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--name", default="")
    p.add_argument("--log", default="outputs/recipe/gc_mlp.jsonl")
    a = p.parse_args()

    import torch
    from scipy.spatial.transform import Rotation
    from torch import nn

    from lerobot_lfp.envs.controller import ACTION_HIGH, ACTION_LOW
    from lerobot_lfp.envs.playground_env import PlaygroundEnv
    from lerobot_lfp.envs.tasks import TASKS

    torch.set_num_threads(1)
    torch.manual_seed(a.seed)
    rng = np.random.default_rng(a.seed)
    states, actions = simulate("play", a.minutes, 0)
    lengths = np.array([len(s) for s in states])
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    s_all, a_all = np.concatenate(states), np.concatenate(actions)

    def rot(q):
        return Rotation.from_quat(np.asarray(q)[..., [1, 2, 3, 0]])

    def targets(s: np.ndarray, act: np.ndarray) -> np.ndarray:
        if a.abs:
            return act[:, :7]
        rv = (rot(act[:, 3:7]) * rot(s[:, 3:7]).inv()).as_rotvec()
        return np.concatenate([act[:, :3] - s[:, :3], rv], 1)

    keep = parse_dims(a.keep)

    def features(s: np.ndarray, g: np.ndarray, prev: np.ndarray | None = None) -> np.ndarray:
        s, g = s[..., keep], g[..., keep]
        parts = [s, g] if a.no_diff else [s, g, g - s]
        if a.velocity:
            parts.append(s - (s if prev is None else prev[..., keep]))
        return np.concatenate(parts, -1)

    y_all = targets(s_all, a_all).astype(np.float32)
    # Every frame with at least goal_low frames after it in its session can be a sample.
    episode_of = np.repeat(np.arange(len(lengths)), lengths)
    end_of = (starts + lengths)[episode_of]
    if a.chunk > 1 and (a.abs or a.head != "mse"):
        raise SystemExit("--chunk > 1 needs relative MSE targets")
    ahead = [np.minimum(np.arange(len(s_all)) + j, end_of - 1) for j in range(a.chunk)]  # frame t+j, clamped
    y_chunk = np.stack([targets(s_all, a_all[i]) for i in ahead], 1).astype(np.float32)  # (N, H, na)
    grip_all = np.stack([a_all[i, 7] > 0.5 for i in ahead], 1).astype(np.float32)  # (N, H)
    usable = np.flatnonzero(end_of - np.arange(len(s_all)) > a.goal_low)
    horizon = np.full(len(s_all), a.goal_high)  # the largest goal offset each frame may draw
    if a.until_event:
        from lerobot_lfp.data.scene_changes import stream_horizons
        from lerobot_lfp.envs.scene import STATE_NAMES

        horizon = stream_horizons(s_all, starts, starts + lengths, STATE_NAMES, a.goal_low, a.until_event)
    probe_t = rng.choice(usable, 20000)
    probe_high = np.full(len(probe_t), a.goal_high)
    if a.probe_mix and a.until_event:
        probe_high = np.where(rng.random(len(probe_t)) < a.event_mix, horizon[probe_t], a.goal_high)
    probe_g = np.minimum(probe_t + rng.integers(a.goal_low, probe_high + 1), end_of[probe_t] - 1)
    start_of = starts[episode_of]
    back = np.maximum(np.arange(len(s_all)) - a.velocity, start_of)  # frame t - K, clamped to the session's start
    x_probe = features(s_all[probe_t], s_all[probe_g], s_all[back[probe_t]])
    xm, xs = x_probe.mean(0), x_probe.std(0) + a.std_floor
    if a.state_norm:
        if a.no_diff or a.velocity:
            raise SystemExit("--state-norm is for the inputs [state, goal, goal - state]")
        sm, ss = s_all[:, keep].mean(0), s_all[:, keep].std(0) + a.std_floor
        xm, xs = np.concatenate([sm, sm, 0 * sm]), np.concatenate([ss, ss, ss])
    ym, ys = y_all.mean(0), y_all.std(0) + 1e-3
    if a.fixed_scale or a.reach_scale:
        ym, ys = np.zeros(6, np.float32), np.array([0.05] * 3 + [0.35] * 3, np.float32)
    # (H, 6): each chunk entry's scale; the policies' codec scales entry j by j + 1 and clamps
    ys_rows = np.outer(np.arange(1, a.chunk + 1), ys).astype(np.float32) if a.reach_scale else np.tile(ys, (a.chunk, 1))
    st = torch.tensor(s_all)
    scaled = (y_chunk - ym) / ys_rows
    yt = torch.tensor(np.clip(scaled, -1.0, 1.0) if a.reach_scale else scaled)
    gt = torch.tensor(grip_all)
    xm_t, xs_t = torch.tensor(xm, dtype=torch.float32), torch.tensor(xs, dtype=torch.float32)

    dims = [features(s_all[:1], s_all[:1]).shape[1]] + [a.hidden] * a.layers
    layers: list[nn.Module] = []
    for i, o in zip(dims[:-1], dims[1:], strict=True):
        layers += [nn.Linear(i, o), nn.ReLU()]
    na = 7 if a.abs else 6  # continuous outputs; one more for the gripper's logit
    width = na * a.bins if a.head == "bins" else na
    net = nn.Sequential(*layers, nn.Linear(dims[-1], a.chunk * (width + 1)))
    centers = torch.linspace(-3, 3, a.bins)

    def pose_loss(out, y):
        if a.head == "mse":
            return ((out - y) ** 2).mean()
        labels = torch.bucketize(y.clamp(-3, 3), (centers[1:] + centers[:-1]) / 2)
        return nn.functional.cross_entropy(out.reshape(-1, a.bins), labels.reshape(-1)) * 0.1

    def pose_of(out):
        return out if a.head == "mse" else centers[out.reshape(*out.shape[:-1], na, a.bins).argmax(-1)]
    opt = torch.optim.Adam(net.parameters(), a.lr)

    env = PlaygroundEnv(task="all", cameras=(), split="val")

    last_reach: dict[str, float] = {}

    def query(state: np.ndarray, goal: np.ndarray, prev: np.ndarray | None = None) -> list[np.ndarray]:
        """The chunk of absolute env actions the net proposes from this state towards this goal."""
        f = (features(state, goal, prev) - xm) / xs
        with torch.no_grad():
            o = net(torch.tensor(f, dtype=torch.float32)[None])[0].reshape(a.chunk, -1).numpy()
        out = []
        for j, row in enumerate(o):
            pred = pose_of(torch.as_tensor(row[:-1])).numpy() * ys_rows[j] + ym
            act = np.empty(8, np.float32)
            if a.abs:
                act[:7] = pred
            else:
                act[:3] = state[:3] + pred[:3]
                act[3:7] = (Rotation.from_rotvec(pred[3:6]) * rot(state[3:7])).as_quat()[[3, 0, 1, 2]]
            act[7] = float(row[-1] > 0)
            out.append(act)
        return out

    def validate(seeds: list[int] | None = None, trace: bool = False) -> dict:
        net.eval()
        per_task: dict[str, list[float]] = {t: [] for t in TASKS}
        reach: dict[str, list[float]] = {t: [] for t in TASKS}  # closest the hand came to the goal's hand, m
        for seed in range(len(TASKS) * a.cases) if seeds is None else seeds:
            obs, _ = env.reset(seed=seed)
            goal = obs["robot_state"]["goal_state"]
            if trace:
                print(f"{TASKS[seed % len(TASKS)]} case {seed // len(TASKS)}: goal hand {np.round(goal[:3], 3)} "
                      f"block {np.round(goal[15:18], 3)} gripper {goal[7]:.3f}")
            ok, closest, plan = False, np.inf, []
            history = [obs["agent_pos"].copy()]
            for step in range(300):
                if trace and step % 10 == 0:
                    s_ = obs["agent_pos"]
                    print(f"  {step:3d} hand {np.round(s_[:3], 3)} block {np.round(s_[15:18], 3)} "
                          f"gripper {s_[7]:.3f}")
                closest = min(closest, float(np.linalg.norm(obs["agent_pos"][:3] - goal[:3])))
                if not plan:
                    prev = history[max(0, len(history) - 1 - a.velocity)]
                    plan = query(obs["agent_pos"], goal, prev)[: a.exec]
                obs, _, terminated, _, _ = env.step(np.clip(plan.pop(0), ACTION_LOW, ACTION_HIGH))
                history.append(obs["agent_pos"].copy())
                if terminated:
                    ok = True
                    break
            per_task[TASKS[seed % len(TASKS)]].append(float(ok))
            reach[TASKS[seed % len(TASKS)]].append(closest)
        net.train()
        out = {t: float(np.mean(v)) for t, v in per_task.items()}
        out["average"] = float(np.mean(list(out.values())))
        last_reach.clear()
        last_reach.update({t: round(float(np.mean(v)), 3) for t, v in reach.items()})
        return out

    curve, t0 = {}, time.time()
    gen = np.random.default_rng(a.seed + 1)
    frame_draw = np.random.default_rng(0).random(len(s_all))  # --fixed-mix: each frame's one draw
    for step in range(1, a.steps + 1):
        t = torch.as_tensor(gen.choice(usable, a.batch))
        end = torch.as_tensor(end_of[t.numpy()])
        if a.until_event:
            draw = frame_draw[t.numpy()] if a.fixed_mix else gen.random(a.batch)
            high = np.where(draw < a.event_mix, horizon[t.numpy()], a.goal_high)
            d = gen.integers(a.goal_low, high + 1)
        else:
            d = gen.integers(a.goal_low, a.goal_high + 1, a.batch)
        g = torch.minimum(t + torch.as_tensor(d), end - 1)
        s, goal = st[t][:, keep], st[g][:, keep]
        parts = [s, goal] if a.no_diff else [s, goal, goal - s]
        if a.velocity:
            parts.append(s - st[torch.as_tensor(back[t.numpy()])][:, keep])
        x = (torch.cat(parts, -1) - xm_t) / xs_t
        out = net(x).reshape(a.batch, a.chunk, -1)
        loss = a.pose_weight * pose_loss(out[..., :-1], yt[t]) + \
            nn.functional.binary_cross_entropy_with_logits(out[..., -1], gt[t])
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step in a.val_at and step != a.steps:
            curve[step] = validate()["average"]
            print(f"  step {step}: {100 * curve[step]:.1f}% (loss {loss.item():.4f}, {time.time() - t0:.0f} s)",
                  flush=True)
    train_s = time.time() - t0
    if a.trace:
        validate([TASKS.index(t) for t in a.trace.split(",")], trace=True)
    result = validate()
    curve[a.steps] = result["average"]
    row = {"name": a.name, **{k: v for k, v in vars(a).items() if k not in ("log", "name", "val_at")},
           "val_success": result, "closest_hand_to_goal_m": last_reach, "curve": curve,
           "loss": loss.item(), "train_s": round(train_s, 1)}
    Path(a.log).parent.mkdir(parents=True, exist_ok=True)
    with open(a.log, "a") as f:
        f.write(json.dumps(row) + "\n")
    print(json.dumps({k: row[k] for k in ("name", "minutes", "goal_low", "goal_high", "steps", "curve")}),
          " ".join(f"{k}={v:.2f}" for k, v in result.items()), flush=True)


if __name__ == "__main__":
    main()
