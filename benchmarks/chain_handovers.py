"""What a chain's later subtasks ask for, and how a chain evaluation fared on each kind of handover.

For every subtask after the first of chains 0..N-1: whether the scripted expert still held the block when the
previous subtask's oracle fired (the moment the env hands the next goal over), and whether the goal changes a part
besides the subtask's own, seen from that moment (its "side effects": before the sixteenth session, the block the
expert carried through a button press, a drawer pushed on the way; since, the expert's tidy-up: a held block set
down, a push finished). With a chain evaluation's JSON (`lerobot-lfp eval --chains` or the study's
`eval/chains_<policy>.json`), also the policy's success on the subtasks it reached, split by those kinds.

Why (sixteenth session): lmp finishes 88% of single-task test cases but 63% of the subtasks after the first inside
chains. The play operator ends every grasp by setting the block down; the chain's expert stopped at the oracle, so
the next subtask was at times a button pressed with the block in hand, which play never shows. CALVIN's chains give
no task but a placement while a block is held (its tasks' `grasped: 0` conditions). Usage:

    .venv/bin/python benchmarks/chain_handovers.py --chains 100 --split test [--single-tasks 10] \\
        [--eval <chains_*.json> ...]
"""

from __future__ import annotations

import argparse
import json
from collections import Counter

import mujoco

from lerobot_lfp.envs.chains import CHAIN_LENGTH, chain_case
from lerobot_lfp.envs.desk_parts import side_effects
from lerobot_lfp.envs.scene import Scene
from lerobot_lfp.envs.tasks import snapshot


def handovers(n_chains: int, split: str) -> list[dict]:
    """One row per subtask after the first: its chain, position, task, the previous task, whether the expert held
    the block when the previous subtask ended, and the goal's side effects."""
    scene = Scene()
    rows = []
    for i in range(n_chains):
        case = chain_case(i, split)
        for k in range(1, CHAIN_LENGTH):
            scene.set_state(case.goal_scenes[k - 1])
            mujoco.mj_forward(scene.model, scene.data)
            side = side_effects(case.goal_states[k - 1], case.goal_states[k], case.tasks[k])
            rows.append({"chain": i, "k": k, "task": case.tasks[k], "previous": case.tasks[k - 1],
                         "held": snapshot(scene).block.held, "side_effects": sorted(side)})
    return rows


def single_task_side_effects(per_task: int, split: str) -> tuple[int, int]:
    """(goals, goals with side effects) over the first `per_task` single-task cases of every task."""
    from lerobot_lfp.envs.controller import EndEffectorController
    from lerobot_lfp.envs.tasks import TASKS
    from lerobot_lfp.envs.test_cases import make_test_case

    scene = Scene()
    controller = EndEffectorController(scene)
    hits = n = 0
    for task in TASKS:
        for i in range(per_task):
            case = make_test_case(scene, controller, task, i, split)
            scene.set_state(case.initial)
            hits += bool(side_effects(scene.observation_state(), case.goal_state, task))
            n += 1
    return n, hits


def share(hits: int, n: int) -> str:
    return f"{hits} / {n} ({100 * hits / n:.0f}%)" if n else "0 / 0"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--chains", type=int, default=100)
    ap.add_argument("--split", default="test")
    ap.add_argument("--eval", nargs="*", default=[], help="chain evaluations' JSON: their lengths scored by handover")
    ap.add_argument("--single-tasks", type=int, default=0, metavar="N",
                    help="also count the side effects of the goals of N single-task cases a task (same split)")
    args = ap.parse_args()
    rows = handovers(args.chains, args.split)
    held = [r for r in rows if r["held"]]
    side = [r for r in rows if r["side_effects"]]
    print(f"Chains 0-{args.chains - 1} ({args.split}), subtasks 2-{CHAIN_LENGTH}: {len(rows)}\n")
    print(f"- the expert held the block when the previous subtask ended: {share(len(held), len(rows))}")
    print(f"- the goal changes a part besides the subtask's own: {share(len(side), len(rows))}; "
          f"of those after a held block: {share(sum(bool(r['side_effects']) for r in held), len(held))}")
    kinds = Counter(", ".join(r["side_effects"]) for r in side)
    print("- side effects: " + "; ".join(f"{k} {n}" for k, n in kinds.most_common()))
    by_previous = Counter(r["previous"] for r in held)
    print("- held after: " + "; ".join(f"{t} {n}" for t, n in by_previous.most_common()))
    mix = Counter(t for i in range(args.chains) for t in chain_case(i, args.split).tasks)
    print(f"- tasks over the {sum(mix.values())} subtasks: " + "; ".join(f"{t} {n}" for t, n in mix.most_common()))
    if args.single_tasks:
        n, hits = single_task_side_effects(args.single_tasks, args.split)
        print(f"- single-task goals ({args.single_tasks} a task) that change a part besides their own: "
              f"{share(hits, n)}")
    for path in args.eval:
        data = json.load(open(path))
        lengths = (data.get("chains") or data)["lengths"]
        if len(lengths) < args.chains:
            raise ValueError(f"{path} has {len(lengths)} chains; --chains is {args.chains}")
        print(f"\n{path}: subtasks 2-{CHAIN_LENGTH} the policy reached, done / reached\n")
        print("| handover | done / reached |\n|---|---|")
        for name, keep in (("the expert held the block", lambda r: r["held"]),
                           ("the hand was empty", lambda r: not r["held"]),
                           ("goal with side effects", lambda r: bool(r["side_effects"])),
                           ("goal without side effects", lambda r: not r["side_effects"]),
                           ("all", lambda r: True)):
            reached = [r for r in rows if keep(r) and lengths[r["chain"]] >= r["k"]]
            print(f"| {name} | {share(sum(lengths[r['chain']] > r['k'] for r in reached), len(reached))} |")


if __name__ == "__main__":
    main()
