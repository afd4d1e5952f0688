"""Would reaching a chain's goal finish its subtask? Per subtask of each chain, run as the env runs it.

A chain's goal k is the scripted expert's state when its subtask k fired, after the expert's own subtasks and
tidy-ups; the subtask's oracle is judged against the scene the *policy* left when goal k was given. Where that scene
differs from the expert's in the part the subtask moves (a drawer the policy opened less far, a block it still holds),
the goal itself can fail the oracle: a close_drawer goal 5 cm in from a drawer the policy left 5 cm short of the
expert's. This runs the chains one by one (batch 1, the policy's draws seeded by `set_seed(0)` per chain, so its
lengths are another random stream than `lerobot-lfp eval --chains`'s) and, at each goal given, checks the oracle
between the scene at that moment and the expert's goal scene (`goal_ok`). Reported: subtasks done, split by
`goal_ok`, and the failed subtasks whose goal would not have counted. Usage (the cli's validation chains are seeds
1000..1099):

    .venv/bin/python benchmarks/chain_goal_reach.py <checkpoint> --first 1000 --chains 100 [--split val] [--out F]
"""

from __future__ import annotations

import argparse
import collections
import json

from chain_probe import chain_env_of
from lerobot.utils.random_utils import set_seed

from lerobot_lfp.envs.chains import CHAIN_LENGTH, chain_case
from lerobot_lfp.envs.scene import Scene
from lerobot_lfp.envs.tasks import achieved, snapshot
from lerobot_lfp.evaluation.runner import policy_action


def run_chain(loaded, venv, env, env_pre, env_post, seed: int, split: str, goal_scene: Scene) -> dict:
    """One chain: its tasks, how many subtasks were done, and `goal_ok` for each subtask given."""
    set_seed(0)
    loaded.policy.reset()
    obs, _ = venv.reset(seed=[seed])
    case = chain_case(seed, split)

    def goal_ok(k: int) -> bool:  # env._start: the snapshot the env judges subtask k against
        goal_scene.set_state(case.goal_scenes[k])
        return bool(achieved(case.tasks[k], env._start, snapshot(goal_scene)))

    oks, done = [goal_ok(0)], 0
    while True:
        obs, reward, terminated, truncated, _ = venv.step(policy_action(loaded, venv, obs, env_pre, env_post))
        if reward[0] > 0:
            done += 1
            if done == CHAIN_LENGTH:
                break
            oks.append(goal_ok(done))
        elif terminated[0] or truncated[0]:
            break
    return {"seed": seed, "tasks": list(case.tasks), "done": done, "goal_ok": oks}


def summary(rows: list[dict]) -> str:
    counts = collections.Counter()
    unreachable = collections.Counter()
    for r in rows:
        for k, ok in enumerate(r["goal_ok"]):
            counts[("first" if k == 0 else "later", ok, k < r["done"])] += 1
        if r["done"] < CHAIN_LENGTH and not r["goal_ok"][r["done"]]:
            unreachable[r["tasks"][r["done"]]] += 1
    mean = sum(r["done"] for r in rows) / len(rows)
    lines = [f"{len(rows)} chains, average length {mean:.2f} (this script's own random stream)", "",
             "| subtasks | the goal finishes the subtask from the policy's scene | done / given |", "|---|---|---|"]
    for pos in ("first", "later"):
        for ok in (True, False):
            d, n = counts[(pos, ok, True)], counts[(pos, ok, True)] + counts[(pos, ok, False)]
            lines.append(f"| {pos} | {'yes' if ok else 'no'} | {d} / {n} |")
    failed = sum(r["done"] < CHAIN_LENGTH for r in rows)
    lines += ["", f"Chains ended on a subtask whose goal would not have finished it: {sum(unreachable.values())} of "
              f"{failed} ended chains (" + ", ".join(f"{t} {n}" for t, n in unreachable.most_common()) + ")."]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--first", type=int, default=1000, help="the first chain seed (the cli's: its --seed, 1000)")
    ap.add_argument("--chains", type=int, default=100)
    ap.add_argument("--split", default="val")
    ap.add_argument("--out", default=None, help="write the per-chain rows here (JSON)")
    args = ap.parse_args()
    loaded, _, venv, env, env_pre, env_post = chain_env_of(args.checkpoint, args.split)
    goal_scene, rows = Scene(), []
    for seed in range(args.first, args.first + args.chains):
        rows.append(run_chain(loaded, venv, env, env_pre, env_post, seed, args.split, goal_scene))
        print(json.dumps(rows[-1]), flush=True)
    venv.close()
    print(summary(rows))
    if args.out:
        with open(args.out, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
