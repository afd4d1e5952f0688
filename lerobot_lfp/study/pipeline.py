"""`lerobot-lfp reproduce --preset {smoke,state,pixels-gpu}`: the whole study from one command.

Collect play, expert demos and random exploration; train lmp and gcbc on play, one bc per task and one
mtbc on the demos, and lmp on smaller play budgets; pick each policy's checkpoint on validation cases;
evaluate on the seeded test cases (and with perturbed starts) and on chains of five goals; then coverage, the latent
map and the report.
Every step is a subprocess with a log under `<work>/logs` and a marker under `<work>/markers`: rerunning the
command continues an interrupted study.
"""

from __future__ import annotations

import json
import shutil
import sys
import time
from pathlib import Path

from lerobot_lfp.envs.tasks import TASKS
from lerobot_lfp.study.jobs import Job, run_jobs, with_dependencies
from lerobot_lfp.study.presets import PAPER_RECIPE, PAPER_RECIPE_LMP, REPO_IDS, Preset

PY = sys.executable
CLI = [PY, "-m", "lerobot_lfp.cli"]


class Study:
    def __init__(self, preset: Preset, work: Path, out: Path) -> None:
        self.p, self.work, self.out = preset, Path(work), Path(out)

    # ----- paths ---------------------------------------------------------------------------------
    def data(self, kind: str) -> Path:
        return self.work / "data" / kind

    def run_dir(self, name: str) -> Path:
        return self.work / "train" / name

    def eval_out(self, name: str) -> Path:
        return self.work / "eval" / f"{name}.json"

    # ----- jobs ----------------------------------------------------------------------------------
    def jobs(self) -> list[Job]:
        p = self.p
        cams = [] if p.cameras else ["--no-images"]
        size = ["--image-size", str(p.image_size)] if p.cameras else []
        common = [*cams, *size, "--workers", "2", "--no-progress"]

        def collect(kind: str, args: list[str]) -> Job:
            root = self.data(kind)
            return Job(f"collect_{kind}", lambda: [*CLI, "collect", kind, *args, "--root", str(root),
                                                    "--repo-id", REPO_IDS[kind], "--seed", str(p.seed), *common,
                                                    *(["--resume"] if root.exists() else [])],
                       exclusive=True)

        jobs = [
            collect("play", ["--minutes", str(p.play_minutes), "--episode-minutes", str(p.episode_minutes)]),
            collect("demos", ["--per-task", str(p.demos_per_task)]),
            collect("random", ["--minutes", str(p.random_minutes), "--episode-minutes", str(p.episode_minutes)]),
        ]
        trains = [self._train("lmp", "lmp", "play"), self._train("gcbc", "gcbc", "play"),
                  self._train("mtbc", "mtbc", "demos")]
        trains += [self._train(f"{t}_paper", t, "play", extra=PAPER_RECIPE + (PAPER_RECIPE_LMP if t == "lmp" else []),
                               batch=p.batch_size, steps=p.paper_recipe_steps) for t in p.paper_recipe_policies]
        trains += [self._train(f"lmp_{m:g}min", "lmp", "play", minutes=m) for m in p.ablation_budgets()]
        trains += [self._train(f"bc_{t}", "bc", "demos", task=t) for t in TASKS]
        evals = [self._eval_job(name, [name]) for name in ("lmp", "gcbc", "mtbc")]
        evals += [self._eval_job(f"{t}_paper", [f"{t}_paper"]) for t in p.paper_recipe_policies]
        evals += [self._eval_job("bc", [f"bc_{t}" for t in TASKS])]
        evals += [self._eval_job("ablation", [f"lmp_{m:g}min" for m in p.ablation_budgets()])]
        evals += [self._chain_job(name) for name in p.chain_policies]
        if p.mpc_goals:
            trains.append(self._train("mpc", "mpc", "play"))
            if "classifier" in p.mpc_goals:
                trains.append(self._goal_classifier_job())
            evals += [self._mpc_eval_job(goal) for goal in p.mpc_goals]
        # Longest first within each stage keeps both lanes busy to the end (lmp's 30,000 steps are the longest).
        order = ["train_lmp", *[f"train_{t}_paper" for t in p.paper_recipe_policies],
                 *[f"train_lmp_{m:g}min" for m in reversed(p.ablation_budgets())], "train_mpc", "train_mtbc",
                 "train_gcbc"]
        trains.sort(key=lambda j: order.index(j.name) if j.name in order else len(order))
        # Evaluations ahead of the trainings still to start: a lane that frees runs the evaluation of a finished
        # training first (lmp's evaluation and chains are the run's critical path), not another bc.
        return jobs + evals + trains

    def _train(self, name: str, policy: str, data: str, task: str | None = None, minutes: float | None = None,
               extra: list[str] | None = None, batch: int | None = None, steps: int | None = None) -> Job:
        p = self.p
        batch = p.batch_of(policy) if batch is None else batch
        out = self.run_dir(name)
        if steps is None:
            steps = p.ablation_steps if minutes is not None else p.steps[policy]
        # Each play budget is picked on validation at half and all of its steps: its own optimum, not a fixed step.
        save = max(1, steps // 2) if minutes is not None else p.save_every[policy]

        def command() -> list[str]:
            args = [*CLI, "train", f"--policy.type={policy}", f"--dataset.repo_id={REPO_IDS[data]}",
                    f"--dataset.root={self.data(data)}", "--dataset.video_backend=pyav", f"--output_dir={out}",
                    f"--job_name={name}", f"--steps={steps}", f"--save_freq={save}", "--eval_freq=0",
                    "--log_freq=100", f"--batch_size={batch}", "--num_workers=0", f"--seed={p.seed}",
                    f"--policy.device={p.device}", "--wandb.enable=false", *p.policy_overrides.get(policy, []),
                    *(extra or [])]
            if task is not None:
                args += [f"--policy.task={task}", f"--dataset.episodes={episodes_of_task(self.data(data), task)}"]
            if minutes is not None:
                n = max(1, round(minutes / p.episode_minutes))
                args += [f"--dataset.episodes={list(range(n))}"]
            return args

        return Job(f"train_{name}", command, deps=[f"collect_{data}"], before=lambda: shutil.rmtree(out, True))

    def _candidates(self, name: str) -> list[str]:
        root = self.run_dir(name) / "checkpoints"
        steps = sorted(int(d.name) for d in root.iterdir() if d.name.isdigit())
        if not steps:
            raise FileNotFoundError(f"no checkpoints of {name} under {root}")
        return [str(root / f"{s:06d}" / "pretrained_model") for s in steps]

    def _spec(self, name: str, tasks: list[str], candidates: list[str], perturbations: list[float],
              test_episodes: int, record: bool = False) -> dict:
        p = self.p
        return {"name": name, "candidates": candidates, "tasks": tasks, "seed": 0, "threads": p.threads_per_lane,
                "env": {"task": "all", "cameras": list(p.cameras), "image_size": p.image_size,
                        "episode_length": p.episode_length},
                "val_episodes": p.val_episodes_per_task, "test_episodes": test_episodes,
                "perturbations": perturbations, "perturbed_episodes": p.perturbed_episodes_per_task,
                "batch_size": p.eval_batch_size, "record_actions": record,
                "videos_dir": str(self.work / "videos" / name) if record else None}

    def _eval_job(self, name: str, runs: list[str]) -> Job:
        p = self.p
        spec_path, out = self.work / "eval" / f"{name}.spec.json", self.eval_out(name)

        def perturb(policy: str) -> list[float]:
            return list(p.perturbations) if policy in p.perturbed_policies else [0.0]

        def command() -> list[str]:
            if name == "bc":
                specs = [self._spec(r, [r[3:]], self._candidates(r), perturb("bc"), p.test_episodes_per_task)
                         for r in runs]
            elif name == "ablation":
                specs = [self._spec(r, list(TASKS), self._candidates(r), [0.0], p.perturbed_episodes_per_task)
                         for r in runs]
            else:
                perturbations = [0.0] if name.endswith("_paper") else perturb(name)
                specs = [self._spec(name, list(TASKS), self._candidates(name), perturbations,
                                    p.test_episodes_per_task, record=name == "lmp")]
                if name in p.scene_goal_policies:
                    specs[0]["scene_goals"] = {"withdrawn": p.withdrawn_episodes_per_task,
                                               "compound": p.compound_test_cases}
            spec_path.parent.mkdir(parents=True, exist_ok=True)
            spec_path.write_text(json.dumps(specs, indent=2))
            return [PY, "-m", "lerobot_lfp.study.eval_job", str(spec_path), str(out)]

        return Job(f"eval_{name}", command, deps=[f"train_{r}" for r in runs])

    def _goal_classifier_job(self) -> Job:
        """`mpc` with 5-example success classifiers in place of goal states (`lerobot-lfp goal-classifiers`)."""
        out = self.run_dir("mpc_classifier")
        return Job("goals_mpc", lambda: [*CLI, "goal-classifiers", f"--policy-path={self._candidates('mpc')[-1]}",
                                         f"--output-dir={out}", f"--examples={self.p.goal_examples}",
                                         f"--seed={self.p.seed}"],
                   deps=["train_mpc"], before=lambda: shutil.rmtree(out, True))

    def _mpc_eval_job(self, goal: str) -> Job:
        """mpc on the first `mpc_test_episodes_per_task` test cases, unperturbed, with its planning time a step."""
        p = self.p
        name = mpc_names([goal])[0]
        spec_path, out = self.work / "eval" / f"{name}.spec.json", self.eval_out(name)

        def command() -> list[str]:
            model = self._candidates("mpc")[-1] if goal == "state" else str(self.run_dir(name))
            spec = self._spec(name, list(TASKS), [model], [0.0], p.mpc_test_episodes_per_task)
            spec_path.parent.mkdir(parents=True, exist_ok=True)
            spec_path.write_text(json.dumps([spec], indent=2))
            return [PY, "-m", "lerobot_lfp.study.eval_job", str(spec_path), str(out)]

        return Job(f"eval_{name}", command, deps=["train_mpc" if goal == "state" else "goals_mpc"])

    def _chain_job(self, name: str) -> Job:
        """Chains of five goals for `name`, with the checkpoint its eval job chose on validation."""
        p = self.p
        spec_path, out = self.work / "eval" / f"chains_{name}.spec.json", self.eval_out(f"chains_{name}")

        def command() -> list[str]:
            chains = p.mpc_test_chains if name == "mpc" else p.test_chains
            spec = {"name": name, "eval_json": str(self.eval_out(name)), "chains": chains, "seed": 0,
                    "rng_streams": p.chain_rng_streams,
                    "env": {"cameras": list(p.cameras), "image_size": p.image_size,
                            "episode_length": p.episode_length},
                    "batch_size": p.eval_batch_size, "threads": p.threads_per_lane,
                    "videos_dir": str(self.work / "videos" / f"chains_{name}"),
                    "rerun": str(self.work / "videos" / f"chains_{name}.rrd") if name == "lmp" else None}
            spec_path.parent.mkdir(parents=True, exist_ok=True)
            spec_path.write_text(json.dumps(spec, indent=2))
            return [PY, "-m", "lerobot_lfp.study.chain_job", str(spec_path), str(out)]

        return Job(f"chains_{name}", command, deps=[f"eval_{name}"])

    # ----- the whole run -------------------------------------------------------------------------
    def run(self, command: str, report_only: bool = False, only: list[str] | None = None) -> dict | None:
        """Run every job not done yet, then the analysis and the report (`report_only`: only those two; `only`: just
        the named jobs and what they depend on, then stop without a report, returning None)."""
        self.work.mkdir(parents=True, exist_ok=True)
        timing_path = self.work / "timing.json"
        timing = json.loads(timing_path.read_text()) if timing_path.exists() else {"sessions": []}
        t0 = time.time()
        env = {"OMP_NUM_THREADS": str(self.p.threads_per_lane), "MKL_NUM_THREADS": str(self.p.threads_per_lane),
               "HF_HUB_OFFLINE": "1", "TQDM_DISABLE": "1", "PYTHONUNBUFFERED": "1"}
        # The report goes without these (a study run before they existed can still be reported).
        optional = {f"chains_{n}" for n in self.p.chain_policies}
        if self.p.mpc_goals:
            optional |= {"train_mpc", "goals_mpc", *(f"eval_{n}" for n in mpc_names(self.p.mpc_goals))}
        if report_only:
            missing = [j.name for j in self.jobs() if j.name not in optional
                       and not (self.work / "markers" / f"{j.name}.done").exists()]
            if missing:
                raise FileNotFoundError(f"--report-only: these jobs of {self.work} are not done: {missing}")
        try:
            if not report_only:
                jobs = self.jobs() if only is None else with_dependencies(self.jobs(), only)
                run_jobs(jobs, self.work, self.p.lanes, env, log=lambda m: print(f"[reproduce] {m}", flush=True))
            if only is not None:
                return None
            from lerobot_lfp.study.analysis import analyse

            analysis = analyse(self)
        finally:
            if not report_only:  # the wall time is the study's own; a rewritten report adds nothing to it
                timing["sessions"].append({"started": t0, "seconds": time.time() - t0})
                timing_path.write_text(json.dumps(timing, indent=2))
        sessions = [s["seconds"] for s in timing["sessions"]]  # one per run of this work dir that ran jobs or not
        from lerobot_lfp.study.report import write_report

        names = ["lmp", "gcbc", "mtbc", "bc", "ablation", *[f"{t}_paper" for t in self.p.paper_recipe_policies]]
        names += [n for n in (*sorted(o for o in optional if o.startswith("chains_")), *mpc_names(self.p.mpc_goals))
                  if self.eval_out(n).exists()]
        evals = {n: json.loads(self.eval_out(n).read_text()) for n in names}
        return write_report(self, evals, analysis, sessions, command)


def mpc_names(goals) -> list[str]:
    """The study's names of the mpc evaluations: "mpc" (goal states), "mpc_<goal>" otherwise."""
    return ["mpc" if g == "state" else f"mpc_{g}" for g in goals]


def episodes_of_task(root: Path, task: str) -> list[int]:
    """Episode indices of a demos dataset whose task is `task`."""
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    meta = LeRobotDatasetMetadata("local/lfp_demos", root=root)
    eps = meta.episodes
    found = [int(e["episode_index"]) for e in eps if task in list(e["tasks"])]
    if not found:
        raise ValueError(f"no demos of task {task!r} in {root}")
    return found
