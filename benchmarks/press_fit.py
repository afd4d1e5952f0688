"""How a play policy's chunks fit play's own button presses: the predicted commands against the operator's.

For a sample of the red light's toggles in the play a checkpoint was trained on, the policy gets the state `back`
frames before the toggle and the toggle's frame as its goal (a window the scene-change sampler can draw) and
predicts its 16-action chunk; the script prints the mean signed and absolute error of entries 0 and 15 (metres,
x / y / z) against the commands the operator gave, beside the same on random play windows with scene-change goals.
A negative mean z error is a hand sent lower than the operator sent it (results/recipe/README.md, seventh session).

    .venv/bin/python benchmarks/press_fit.py outputs/long/gcbc/checkpoints/022500/pretrained_model [--back 40 24]
        [--dataset-root <play>]
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from lerobot_lfp.data.scene_changes import stream_horizons
from lerobot_lfp.envs.scene import STATE_INDEX, STATE_NAMES
from lerobot_lfp.evaluation.runner import load_policy
from lerobot_lfp.policies.common.processor_lfp import EE_POSE
from lerobot_lfp.policies.mpc.fit_goal_classifiers import normalizer_stats, play_windows


def chunk_errors(loaded, state: np.ndarray, action: np.ndarray, pairs: list[tuple[int, int]]) -> np.ndarray:
    """(n, chunk, 3): predicted minus given command positions, for each (start, goal) frame pair."""
    mean, std = (torch.as_tensor(x) for x in normalizer_stats(loaded.preprocessor))
    policy, out = loaded.policy, []
    for t, g in pairs:
        current, goal = ((torch.as_tensor(state[i]) - mean) / std for i in (t, g))
        batch = {"observation.state": torch.stack([current, goal])[None], EE_POSE: torch.as_tensor(state[t][:7])[None]}
        policy.reset()
        with torch.no_grad():
            chunk = policy.predict_action_chunk(batch)[0].numpy()
        out.append(chunk[:, :3] - action[t:t + len(chunk), :3])
    return np.asarray(out)


def report(label: str, errors: np.ndarray) -> None:
    r = lambda x: np.round(np.asarray(x, dtype=np.float64), 4).tolist()  # noqa: E731
    print(f"{label} (n={len(errors)}): entry 0 mean {r(errors[:, 0].mean(0))}; last entry mean "
          f"{r(errors[:, -1].mean(0))}, mean |error| {r(np.abs(errors[:, -1]).mean(0))}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--presses", type=int, default=300)
    ap.add_argument("--back", type=int, nargs="*", default=[40, 24])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--dataset-root", default=None,
                    help="the play it was trained on, for a policy saved without a train_config.json "
                         "(the recipe trials')")
    args = ap.parse_args()
    torch.set_num_threads(1)
    loaded = load_policy(args.checkpoint, device="cpu")
    loaded.policy.eval()
    if hasattr(loaded.policy.config, "plan_sampling"):
        loaded.policy.config.plan_sampling = "mean"  # lmp: the proposal's mean plan, no sampling noise
    play = play_windows(args.checkpoint, args.dataset_root, 2)
    state, action = play.state.numpy(), play.action.numpy()
    chunk = loaded.policy.config.chunk_size
    rng = np.random.default_rng(args.seed)
    toggles = np.flatnonzero(np.abs(np.diff(state[:, STATE_INDEX["light_red"]])) > 0.5) + 1
    toggles = rng.choice(toggles, size=min(args.presses, len(toggles)), replace=False)
    for back in args.back:
        pairs = [(int(e) - back, int(e)) for e in toggles if e - back >= 0 and e - back + chunk <= len(state)]
        report(f"start {back} frames before a red toggle, goal the toggle", chunk_errors(loaded, state, action, pairs))
    ep_from, ep_to = play.episode_from.numpy(), play.episode_to.numpy()
    horizons = stream_horizons(state, ep_from, ep_to, list(STATE_NAMES), 17, 200)
    pairs = []
    while len(pairs) < args.presses * 2:
        ep = int(rng.integers(len(ep_from)))
        if ep_to[ep] - ep_from[ep] < 240:
            continue
        t = int(rng.integers(ep_from[ep], ep_to[ep] - 220))
        pairs.append((t, t + int(rng.integers(17, horizons[t] + 1))))
    report("random play windows, scene-change goals", chunk_errors(loaded, state, action, pairs))


if __name__ == "__main__":
    main()
