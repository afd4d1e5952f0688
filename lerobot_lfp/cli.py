"""The `lerobot-lfp` command line: data collection and pictures of the playground."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lerobot_lfp.envs.playground_env import CAMERAS


def _camera_args(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--no-images", action="store_true", help="state only: no camera videos")
    g.add_argument("--image-size", type=int, default=128, help="camera resolution in pixels (square)")
    p.add_argument("--workers", type=int, default=2, help="simulation processes (default: 2, both cores)")
    p.add_argument("--resume", action="store_true", help="continue a collection that stopped before finishing")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lerobot-lfp", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    collect = sub.add_parser("collect", help="record play, expert demos or random exploration as a LeRobotDataset")
    kinds = collect.add_subparsers(dest="kind", required=True)

    play = kinds.add_parser("play", help="unsegmented play sessions, one episode each")
    play.add_argument("--minutes", type=float, required=True, help="total minutes of play to record")
    play.add_argument("--episode-minutes", type=float, default=3.0, help="length of one play session")
    play.add_argument("--seed", type=int, default=0)
    play.add_argument("--root", type=Path, required=True)
    play.add_argument("--repo-id", default="local/lfp_play")
    _camera_args(play)

    demos = kinds.add_parser("demos", help="scripted expert demos, one episode per demo")
    demos.add_argument("--tasks", default="all", help="'all' or a comma-separated list of task names")
    demos.add_argument("--per-task", type=int, required=True)
    demos.add_argument("--seed", type=int, default=0)
    demos.add_argument("--root", type=Path, required=True)
    demos.add_argument("--repo-id", default="local/lfp_demos")
    _camera_args(demos)

    rand = kinds.add_parser("random", help="random exploration (for the coverage comparison)")
    rand.add_argument("--minutes", type=float, required=True)
    rand.add_argument("--episode-minutes", type=float, default=3.0)
    rand.add_argument("--seed", type=int, default=0)
    rand.add_argument("--root", type=Path, required=True)
    rand.add_argument("--repo-id", default="local/lfp_random")
    _camera_args(rand)

    sub.add_parser("train", help="lerobot-train with the in-memory hindsight window sampler (takes lerobot-train's "
                   "arguments)", add_help=False)
    sub.add_parser("eval", help="lerobot-eval per task: success per task and on average with 95%% intervals (takes "
                   "lerobot-eval's arguments)", add_help=False)
    from lerobot_lfp.study.cli_reproduce import add_parser as add_reproduce

    add_reproduce(sub)
    render = sub.add_parser("render", help="a picture of the desk and a video of expert rollouts")
    render.add_argument("--out", type=Path, required=True)
    render.add_argument("--tasks", default="open_drawer,push_red_button,put_in_shelf,rotate_left")
    render.add_argument("--size", type=int, default=384)
    render.add_argument("--seed", type=int, default=0)
    return parser


def parse_tasks(text: str) -> list[str]:
    from lerobot_lfp.envs.tasks import TASKS, check_task_name

    if text == "all":
        return list(TASKS)
    return [check_task_name(t.strip()) for t in text.split(",") if t.strip()]


def _collect(args: argparse.Namespace) -> dict:
    from lerobot_lfp.data import collect as c

    cameras = () if args.no_images else CAMERAS
    if args.image_size < 16:
        raise ValueError(f"--image-size must be >= 16 pixels, got {args.image_size}")
    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    if args.kind == "demos":
        specs = c.demo_specs(parse_tasks(args.tasks), args.per_task, args.seed, cameras, args.image_size)
    else:
        specs = c.play_specs(args.minutes, args.seed, args.episode_minutes, cameras, args.image_size,
                             kind=args.kind)
    card = {"kind": args.kind, "seed": args.seed, "command": "lerobot-lfp " + " ".join(sys.argv[1:]),
            "description": {"play": "Unlabelled, unsegmented play on the lerobot_lfp desk.",
                            "demos": "Expert demonstrations of the 18 playground tasks.",
                            "random": "Random exploration of the lerobot_lfp desk."}[args.kind]}
    summary = c.collect(specs, args.root, args.repo_id, resume=args.resume, workers=args.workers, card=card,
                        progress=not args.no_progress)
    print(f"wrote {summary['episodes']} episodes, {summary['frames']} frames to {args.root}")
    return summary


def _render(args: argparse.Namespace) -> None:
    from lerobot_lfp.viz.pictures import render_desk_and_rollouts

    paths = render_desk_and_rollouts(args.out, parse_tasks(args.tasks), args.size, args.seed)
    for p in paths:
        print(f"wrote {p}")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["train"]:  # lerobot-train's own arguments, passed through untouched
        from lerobot_lfp.train import main as train_main

        train_main(argv[1:])
        return 0
    if argv[:1] == ["eval"]:  # lerobot-eval's own arguments, evaluated per task
        from lerobot_lfp.evaluation.cli_eval import main as eval_main

        try:
            return eval_main(argv[1:])
        except (ValueError, FileNotFoundError) as e:
            print(f"lerobot-lfp eval: error: {e}", file=sys.stderr)
            return 2
    args = build_parser().parse_args(argv)
    try:
        if args.command == "collect":
            _collect(args)
        elif args.command == "render":
            _render(args)
        elif args.command == "reproduce":
            from lerobot_lfp.study.cli_reproduce import run as reproduce

            return reproduce(args)
    except (ValueError, FileExistsError, FileNotFoundError) as e:
        print(f"lerobot-lfp: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("lerobot-lfp: interrupted; every completed episode is on disk (rerun with --resume)", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
