"""The simple reference: a plain MLP behaviour-cloned on single states of one task's demos, in seconds.

What a task's data allows before any recipe: 2 x 512 ReLU MLP, inputs standardised, targets standardised,
MSE for the pose and (by default) binary cross-entropy for the gripper, Adam 1e-3, batches of 256; scored by
rolling it out on the task's validation cases in the plain gymnasium env. Not a policy type: a yardstick.

    .venv/bin/python benchmarks/mlp_reference.py --rel 2                       # relative pose, full state
    .venv/bin/python benchmarks/mlp_reference.py --rel 2 --dims 0-7,15-21      # only end-effector + block dims
    .venv/bin/python benchmarks/mlp_reference.py --rel 2 --n 400 --noise 0.01  # 400 demos, input noise

`--rel 0`: absolute targets; `1`: position relative to the end effector; `2`: position and rotation relative.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from recipe_trials import simulate  # noqa: E402


def parse_dims(spec: str) -> list[int]:
    if spec == "all":
        return list(range(30))
    out = []
    for part in spec.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="grasp_lift")
    p.add_argument("--n", type=int, default=100, help="demos")
    p.add_argument("--rel", type=int, default=1, choices=[0, 1, 2])
    p.add_argument("--hist", type=int, default=0, help="also feed the state's change over the last k steps")
    p.add_argument("--steps", type=int, default=5000)
    p.add_argument("--cases", type=int, default=20)
    p.add_argument("--bce", type=int, default=1, help="1: gripper by cross-entropy; 0: by MSE on sigmoid")
    p.add_argument("--noise", type=float, default=0.0, help="N(0, noise) on the standardised inputs")
    p.add_argument("--dims", default="all", help="state dims fed to the MLP, e.g. 0-7,15-21")
    p.add_argument("--wd", type=float, default=0.0)
    p.add_argument("--drop", type=float, default=0.0)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()

    import torch
    from scipy.spatial.transform import Rotation
    from torch import nn

    from lerobot_lfp.envs.controller import ACTION_HIGH, ACTION_LOW
    from lerobot_lfp.envs.playground_env import PlaygroundEnv

    torch.set_num_threads(1)
    torch.manual_seed(a.seed)
    np.random.seed(a.seed)
    states, actions = simulate("demo", a.n, 0, a.task)
    dims = parse_dims(a.dims)

    def rot(q):
        return Rotation.from_quat(np.asarray(q)[..., [1, 2, 3, 0]])

    def features(s: np.ndarray) -> np.ndarray:
        s = s[:, dims]
        parts = [s] + [s - np.concatenate([np.repeat(s[:1], h, 0), s[:-h]], 0) for h in range(1, a.hist + 1)]
        return np.concatenate(parts, 1)

    def targets(s: np.ndarray, act: np.ndarray) -> np.ndarray:
        t = act.copy()
        if a.rel:
            t[:, :3] = act[:, :3] - s[:, :3]
        if a.rel == 2:
            rv = (rot(act[:, 3:7]) * rot(s[:, 3:7]).inv()).as_rotvec()
            t = np.concatenate([t[:, :3], rv, t[:, 7:]], 1)
        return t

    x = np.concatenate([features(s) for s in states])
    y = np.concatenate([targets(s, ac) for s, ac in zip(states, actions, strict=True)])
    na = y.shape[1] - 1
    xm, xs = x.mean(0), x.std(0) + 1e-3
    ym, ys = y[:, :na].mean(0), y[:, :na].std(0) + 1e-3
    xt = torch.tensor((x - xm) / xs, dtype=torch.float32)
    yt = torch.tensor((y[:, :na] - ym) / ys, dtype=torch.float32)
    gt = torch.tensor(y[:, na] > 0.5, dtype=torch.float32)
    net = nn.Sequential(nn.Linear(x.shape[1], 512), nn.ReLU(), nn.Dropout(a.drop), nn.Linear(512, 512), nn.ReLU(),
                        nn.Dropout(a.drop), nn.Linear(512, na + 1))
    opt = torch.optim.AdamW(net.parameters(), 1e-3, weight_decay=a.wd)
    for _ in range(a.steps):
        i = torch.randint(0, len(xt), (256,))
        out = net(xt[i] + a.noise * torch.randn_like(xt[i]))
        loss = ((out[:, :na] - yt[i]) ** 2).mean()
        if a.bce:
            loss = loss + nn.functional.binary_cross_entropy_with_logits(out[:, na], gt[i])
        else:
            loss = loss + ((torch.sigmoid(out[:, na]) - gt[i]) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    net.eval()

    env = PlaygroundEnv(task=a.task, cameras=(), split="val")
    successes = 0
    for case in range(a.cases):
        obs, _ = env.reset(seed=case)
        history = [obs["agent_pos"]]
        for _ in range(300):
            recent = np.stack(history[-(a.hist + 1):])
            recent = np.concatenate([np.repeat(recent[:1], a.hist + 1 - len(recent), 0), recent])
            f = features(recent)[-1]
            with torch.no_grad():
                o = net(torch.tensor((f - xm) / xs, dtype=torch.float32)[None])[0].numpy()
            pred = o[:na] * ys + ym
            act = np.empty(8, np.float32)
            if a.rel == 2:
                act[:3] = pred[:3]
                act[3:7] = (Rotation.from_rotvec(pred[3:6]) * rot(obs["agent_pos"][3:7])).as_quat()[[3, 0, 1, 2]]
            else:
                act[:7] = pred
            if a.rel:
                act[:3] += obs["agent_pos"][:3]
            act[7] = float(o[na] > 0)
            obs, _, terminated, _, _ = env.step(np.clip(act, ACTION_LOW, ACTION_HIGH))
            history.append(obs["agent_pos"])
            if terminated:
                successes += 1
                break
    print(f"{vars(a)} loss={loss.item():.4f} success={successes}/{a.cases}", flush=True)


if __name__ == "__main__":
    main()
