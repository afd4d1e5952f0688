"""The `lerobot-lfp` command line: collect play, train and evaluate policies, run the study, replay and share
them (one line per subcommand in the README's command reference)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lerobot_lfp.envs.playground_env import CAMERAS
from lerobot_lfp.errors import UserError


def _camera_args(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--no-images", action="store_true", help="state only: no camera videos")
    g.add_argument("--image-size", type=int, default=128, help="camera resolution in pixels (square)")
    p.add_argument("--workers", type=int, default=2, help="simulation processes (default: 2, both cores)")
    p.add_argument("--resume", action="store_true", help="continue a collection that stopped before finishing")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def build_parser() -> argparse.ArgumentParser:
    from lerobot_lfp import __version__

    parser = argparse.ArgumentParser(prog="lerobot-lfp", description=__doc__)
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    collect = sub.add_parser("collect", help="record play, expert demos or random exploration as a LeRobotDataset")
    kinds = collect.add_subparsers(dest="kind", required=True)

    play = kinds.add_parser("play", help="unsegmented play sessions, one episode each")
    play.add_argument("--minutes", type=float, required=True, help="total minutes of play to record")
    play.add_argument("--episode-minutes", type=float, default=3.0, help="length of one play session")
    play.add_argument("--seed", type=int, default=0)
    play.add_argument("--noise", type=float, default=0.0,
                      help="std (m) of a slow offset added to the executed hand position; the operator's commands "
                           "stay the recorded actions (collect.ExecutionNoise; 0: none)")
    play.add_argument("--noise-moving", type=float, default=None,
                      help="the offset only while the command moves at least this fast (m per frame)")
    play.add_argument("--noise-clear", type=float, default=None,
                      help="the offset fades within 2x this distance (m) of the block and the handles, gone within it")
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
    from lerobot_lfp.policies.mpc.fit_goal_classifiers import add_parser as add_goal_classifiers

    add_goal_classifiers(sub)
    from lerobot_lfp.policies.mpc.refit import add_parser as add_mpc_refit

    add_mpc_refit(sub)
    from lerobot_lfp.policies.mpc.plan_prior import add_parser as add_mpc_prior

    add_mpc_prior(sub)
    render = sub.add_parser("render", help="a picture of the desk and a video of expert rollouts")
    render.add_argument("--out", type=Path, required=True)
    render.add_argument("--tasks", default="open_drawer,push_red_button,put_in_shelf,rotate_left")
    render.add_argument("--size", type=int, default=384)
    render.add_argument("--seed", type=int, default=0)
    _viz_parsers(sub)
    _hub_parsers(sub)
    cache = sub.add_parser("cache", help="what lerobot-lfp derived from datasets (decoded camera frames): list "
                           "with sizes, or clear")
    cache.add_argument("--clear", action="store_true", help="remove the caches (all, or --root's)")
    cache.add_argument("--root", type=Path, default=None, help="only the cache of this dataset root")
    return parser


# ----- viz: rerun replay of rollouts and datasets ----------------------------------------------------------------
def _rerun_sink_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--save", type=Path, help="write the recording to this .rrd file (open it with `rerun FILE`)")
    p.add_argument("--spawn", action="store_true", help="also stream to a native rerun viewer (needs a display)")
    p.add_argument("--serve", action="store_true", help="also stream to a `rerun --serve-web` web viewer")
    p.add_argument("--grpc-port", type=int, default=9876, help="rerun gRPC port for --spawn / --serve")
    p.add_argument("--web-port", type=int, default=9090, help="web viewer port for --serve")
    p.add_argument("--bind", default="127.0.0.1",
                   help="address the --serve servers listen on (default 127.0.0.1: this machine only; 0.0.0.0: "
                        "every interface, anyone who can reach this machine can read the recording)")


def _viz_parsers(sub) -> None:
    viz = sub.add_parser("viz", help="rerun recordings of policy rollouts and dataset episodes")
    kinds = viz.add_subparsers(dest="viz_kind", required=True)
    roll = kinds.add_parser("rollout", help="run a policy on one task and record it")
    roll.add_argument("--policy.path", dest="policy_path", required=True,
                      help="a checkpoint's pretrained_model folder or a Hub id")
    roll.add_argument("--task", required=True, help="one of the 18 tasks, or 'all' (seed s -> task s %% 18)")
    roll.add_argument("--seed", type=int, default=0, help="test case index (reset seed)")
    roll.add_argument("--perturbation", type=float, default=0.0, help="start end-effector offset, m")
    roll.add_argument("--split", default="test", help="test case split: test or val")
    roll.add_argument("--max-steps", type=int, default=300)
    roll.add_argument("--render-size", type=int, default=256,
                      help="state-only policies: render the static camera at this size for the recording (0: off)")
    roll.add_argument("--device", default=None, help="torch device (default: the policy's, cpu without CUDA)")
    _rerun_sink_args(roll)
    data = kinds.add_parser("dataset", help="one dataset episode with the oracles' events on the timeline")
    data.add_argument("--root", type=Path, required=True)
    data.add_argument("--episode", type=int, default=0)
    data.add_argument("--window", type=int, default=90,
                      help="frames back to the scene each oracle compares with (default 90 = 3 s)")
    _rerun_sink_args(data)


def _viz(args: argparse.Namespace) -> None:
    from lerobot_lfp.viz.rerun_sinks import close_recording, open_recording

    fresh_file = args.save is not None and not Path(args.save).exists()
    rec = open_recording(f"lerobot_lfp_{args.viz_kind}", save=args.save, spawn=args.spawn, serve=args.serve,
                         grpc_port=args.grpc_port, web_port=args.web_port, bind=args.bind)
    try:
        result = _record(args, rec)
    except BaseException:
        if fresh_file:  # a recording that failed before it began leaves no file behind
            rec.disconnect()
            Path(args.save).unlink(missing_ok=True)
        raise
    close_recording(rec)
    print(result + (f"; wrote {args.save}" if args.save else ""))


def _record(args: argparse.Namespace, rec) -> str:
    if args.viz_kind == "rollout":
        from lerobot_lfp.viz.rollout import record_rollout

        s = record_rollout(args.policy_path, args.task, rec, seed=args.seed, perturbation=args.perturbation,
                           split=args.split, max_steps=args.max_steps, render_size=args.render_size,
                           device=args.device, save=args.save)
        result = f"{s.task} seed {s.seed}: {'success' if s.success else 'failure'} after {s.steps} steps"
        result += f", {s.replans} re-plans" if s.replans else ""
    else:
        from lerobot_lfp.viz.dataset_replay import record_dataset_episode

        r = record_dataset_episode(args.root, args.episode, rec, window=args.window)
        result = f"episode {r.episode}: {r.frames} frames, {len(r.events)} oracle events"
    return result


# ----- hub: datasets and policies on the Hugging Face Hub --------------------------------------------------------
def _hub_parsers(sub) -> None:
    hub = sub.add_parser("hub", help="push / pull datasets and policies to / from the Hugging Face Hub")
    ops = hub.add_subparsers(dest="hub_op", required=True)
    push = ops.add_parser("push", help="upload a dataset root or a policy's pretrained_model folder")
    push.add_argument("dir", type=Path)
    push.add_argument("--repo-id", required=True, help="USER/NAME")
    push.add_argument("--private", action="store_true")
    push.add_argument("--eval-info", type=Path, default=None,
                      help="policies: lerobot-eval's eval_info.json, its results go into the model card")
    push.add_argument("--dataset-repo-id", default=None,
                      help="policies: the training data, if the folder has no train_config.json")
    pull = ops.add_parser("pull", help="download a dataset or policy repo into a folder")
    pull.add_argument("repo_id", help="USER/NAME")
    pull.add_argument("--root", type=Path, required=True, help="an empty folder (or one that does not exist yet)")
    pull.add_argument("--replace", action="store_true",
                      help="--root holds something: download beside it, then replace it whole with the download")


def _hub(args: argparse.Namespace) -> None:
    from lerobot_lfp import hub

    if args.hub_op == "push":
        done = hub.push(args.dir, args.repo_id, private=args.private, eval_info=args.eval_info,
                        dataset_repo_id=args.dataset_repo_id)
    else:
        done = hub.pull(args.repo_id, args.root, replace=args.replace)
    print(done)


def _cache(args: argparse.Namespace) -> None:
    from lerobot_lfp.data.cache_home import cache_entries, cache_home, clear_cache

    if args.clear:
        removed = clear_cache(args.root)
        print(f"removed {len(removed)} cache folder(s), {sum(e.bytes for e in removed) / 2**20:,.1f} MiB")
        return
    wanted = None if args.root is None else str(args.root.resolve())
    entries = [e for e in cache_entries() if wanted is None or e.root == wanted]
    print(f"cache home: {cache_home()} (set LEROBOT_LFP_CACHE to move it)")
    for e in entries:
        print(f"{e.bytes / 2**20:12,.1f} MiB  {e.root}  ({e.folder.name})")
    print(f"{sum(e.bytes for e in entries) / 2**20:12,.1f} MiB in {len(entries)} dataset cache(s)")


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
                             kind=args.kind, noise=getattr(args, "noise", 0.0),
                             noise_moving=getattr(args, "noise_moving", None),
                             noise_clear=getattr(args, "noise_clear", None))
    card = {"kind": args.kind, "seed": args.seed, "command": "lerobot-lfp " + " ".join(sys.argv[1:]),
            "description": {"play": "Unlabelled, unsegmented play on the lerobot_lfp desk.",
                            "demos": "Expert demonstrations of the 18 playground tasks.",
                            "random": "Random exploration of the lerobot_lfp desk."}[args.kind]}
    summary = c.collect(specs, args.root, args.repo_id, resume=args.resume, workers=args.workers, card=card,
                        progress=not args.no_progress, identity=_collection_identity(args))
    print(f"wrote {summary['episodes']} episodes, {summary['frames']} frames to {args.root}")
    return summary


def _collection_identity(args: argparse.Namespace) -> dict:
    """The options that decide the episodes (`collection_identity`): a `--resume` must repeat them."""
    from lerobot_lfp.data.collection_identity import collection_identity

    if args.kind == "demos":
        return collection_identity("demos", args.seed, tasks=parse_tasks(args.tasks), per_task=args.per_task)
    options = {"episode_minutes": args.episode_minutes}
    if args.kind == "play":
        options.update(noise=args.noise, noise_moving=args.noise_moving, noise_clear=args.noise_clear)
    return collection_identity(args.kind, args.seed, **options)


def _render(args: argparse.Namespace) -> None:
    from lerobot_lfp.viz.pictures import render_desk_and_rollouts

    paths = render_desk_and_rollouts(args.out, parse_tasks(args.tasks), args.size, args.seed)
    for p in paths:
        print(f"wrote {p}")


# Bad input and states on disk the user has to change: one line on stderr, exit 2. The project's own errors are
# UserError; ValueError and the file errors are what argument checks and LeRobot's loaders raise for bad values.
USER_ERRORS = (UserError, ValueError, FileExistsError, FileNotFoundError, NotADirectoryError, IsADirectoryError,
               PermissionError)


def one_line(e: BaseException) -> str:
    """The error's message on one line (a multi-line message, e.g. draccus's, is joined)."""
    text = " ".join(line.strip() for line in str(e).strip().splitlines() if line.strip())
    return text or type(e).__name__


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["train"]:  # lerobot-train's own arguments, passed through untouched
        from lerobot_lfp.lerobot_compat import UntrustedStepError
        from lerobot_lfp.train import main as train_main

        try:
            train_main(argv[1:])
        except UntrustedStepError as e:  # only this: a training's own errors keep their traceback
            print(f"lerobot-lfp train: error: {one_line(e)}", file=sys.stderr)
            return 2
        return 0
    if argv[:1] == ["eval"]:  # lerobot-eval's own arguments, evaluated per task
        from lerobot_lfp.evaluation.cli_eval import main as eval_main

        try:
            return eval_main(argv[1:])
        except USER_ERRORS as e:
            print(f"lerobot-lfp eval: error: {one_line(e)}", file=sys.stderr)
            return 2
    args = build_parser().parse_args(argv)
    try:
        if args.command == "collect":
            _collect(args)
        elif args.command == "render":
            _render(args)
        elif args.command == "viz":
            _viz(args)
        elif args.command == "hub":
            _hub(args)
        elif args.command == "cache":
            _cache(args)
        elif args.command == "reproduce":
            from lerobot_lfp.study.cli_reproduce import run as reproduce

            return reproduce(args)
        elif args.command == "goal-classifiers":
            from lerobot_lfp.policies.mpc.fit_goal_classifiers import run as fit_goal_classifiers

            return fit_goal_classifiers(args)
        elif args.command == "mpc-refit":
            from lerobot_lfp.policies.mpc.refit import run as mpc_refit

            return mpc_refit(args)
        elif args.command == "mpc-prior":
            from lerobot_lfp.policies.mpc.plan_prior import run as mpc_prior

            return mpc_prior(args)
    except USER_ERRORS as e:
        print(f"lerobot-lfp: error: {one_line(e)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("lerobot-lfp: interrupted; every completed episode is on disk (rerun with --resume)", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
