"""`results/<preset>/`: README.md, summary.json and the figures, from the study's evaluations and analysis."""

from __future__ import annotations

import json
import platform
import re
import subprocess
from pathlib import Path

from lerobot_lfp.envs.tasks import TASKS
from lerobot_lfp.evaluation.stats import wilson_interval
from lerobot_lfp.study import plots
from lerobot_lfp.study.presets import PAPER

POLICIES = ("lmp", "gcbc", "bc", "mtbc")
MPC_LABELS = {"mpc": "goal states", "mpc_classifier": "{examples}-example classifiers"}
# The tasks of mpc's target: with goal states it at least matches GCBC on them (docs/mpc.md).
ARTICULATION_TASKS = ("open_sliding", "close_sliding", "open_drawer", "close_drawer", "push_red_button",
                      "push_green_button", "push_blue_button")


def _step(checkpoint: str) -> int | None:
    m = re.search(r"checkpoints/(\d+)/", checkpoint)
    return int(m.group(1)) if m else None


def _aggregate(results: list[dict], key: str) -> dict:
    """Per-task success, average and pooled 95% interval over one or several (bc: one per task) evaluations."""
    per_task, k, n = {}, 0, 0
    for r in results:
        if key not in r["test"]:
            continue
        for task, s in r["test"][key]["report"]["per_task"].items():
            per_task[task] = s["success"]
            k, n = k + s["successes"], n + s["episodes"]
    if not per_task:
        return {}
    lo, hi = wilson_interval(k, n)
    return {"per_task": per_task, "average": sum(per_task.values()) / len(per_task), "ci95": [lo, hi], "episodes": n}


def scene_goal_summary(results: list[dict]) -> dict:
    """The scene goals' results of one policy's evaluation (`envs.scene_goals`): withdrawn-hand goals' average over
    their tasks with its interval and per task, compound goals' share with and without a light; {} when not run."""
    found = results[0].get("scene_goals") if len(results) == 1 else None
    if not found:
        return {}
    out = {}
    if "withdrawn" in found:
        r = found["withdrawn"]["report"]
        out["withdrawn"] = {"average": r["average"]["success"], "ci95": r["average"]["ci95"],
                            "episodes": r["average"]["episodes"],
                            "per_task": {t: v["success"] for t, v in r["per_task"].items()}}
    if "compound" in found and found["compound"].get("compound"):
        out["compound"] = {k: v for k, v in found["compound"]["compound"].items() if k != "pairs"}
        out["compound"]["pairs"] = {k: v["success"] for k, v in found["compound"]["compound"]["pairs"].items()}
    return out


def _paper_steps(p: dict) -> str:
    """The paper-recipe runs' optimizer steps, in words (a preset without the field gave them the type's own)."""
    steps = p.get("paper_recipe_steps")
    return f"{steps:,} steps each" if steps else "the same steps as each type's defaults"


def summarize(evals: dict, analysis: dict, study, sessions: list[float], command: str) -> dict:
    """`sessions`: the seconds of each run of the work dir (a resumed study has several)."""
    p = study.p
    policies = {}
    paper_names = [f"{t}_paper" for t in getattr(p, "paper_recipe_policies", ()) if f"{t}_paper" in evals]
    mpc = [n for n in MPC_LABELS if n in evals]
    for name in (*POLICIES, *paper_names, *mpc):
        results = evals[name]
        keys = sorted({k for r in results for k in r["test"]}, key=float)
        main = _aggregate(results, f"{0.0:.2f}")
        policies[name] = {
            "average": main["average"], "ci95": main["ci95"], "episodes": main["episodes"],
            "per_task": main["per_task"],
            "perturbation": {k: _aggregate(results, k)["average"] for k in keys},
            "checkpoint_steps": sorted({_step(r["checkpoint"]) for r in results if _step(r["checkpoint"])}),
            "validation": {r["name"]: r["validation"] for r in results if r["validation"]},
        }
        if name in mpc:
            policies[name]["planning_ms_per_step"] = results[0].get("planning_ms_per_step")
        scene = scene_goal_summary(results)
        if scene:
            policies[name]["scene_goals"] = scene
    demo_minutes = analysis["coverage"]["curves"]["demos"]["total_minutes"]
    ablation = {}
    for r in evals["ablation"]:
        minutes = float(r["name"].split("_")[1].removesuffix("min"))
        ablation[f"{minutes:g}"] = {"average": _aggregate([r], f"{0.0:.2f}")["average"], "checkpoint_step":
                                    _step(r["checkpoint"])}
    ablation = dict(sorted(ablation.items(), key=lambda kv: float(kv[0])))
    lmp_retries = evals["lmp"][0]["test"][f"{0.0:.2f}"].get("retries")
    curves = analysis["coverage"]["curves"]
    data_minutes = {"play": curves["play"]["total_minutes"], "demos": demo_minutes}
    budget = {  # optimizer steps each policy got, and per minute of its own data (bc: one task's demos)
        n: {"steps": p.steps[n], "data_minutes": round(data_minutes["play" if n in ("lmp", "gcbc", "mpc") else "demos"]
                                                       / (len(TASKS) if n == "bc" else 1), 2)}
        for n in (*POLICIES, *(["mpc"] if mpc else []))}
    for b in budget.values():
        b["steps_per_data_minute"] = round(b["steps"] / max(b["data_minutes"], 1e-9), 1)
    cov = analysis["coverage"]["comparison"]
    summary = {
        "preset": p.name, "command": command, "wall_time_s": round(sum(sessions), 1),
        "wall_time_sessions_s": [round(x, 1) for x in sessions], "preset_config": p.to_dict(),
        "seeds": {"collection": p.seed, "training": p.seed, "test_cases": "seeds 0..n-1 of split 'test'",
                  "validation_cases": "seeds 0..n-1 of split 'val'"},
        "versions": versions(),
        "policies": policies,
        "ablation": {"play_minutes": ablation, "bc_demo_minutes": round(demo_minutes, 1),
                     "bc_average": policies["bc"]["average"], "steps": p.ablation_steps},
        "coverage": cov, "retries": lmp_retries, "budget": budget, "paper_recipe": paper_names,
        "demo_reset_seconds": analysis["coverage"]["curves"].get("demos_with_resets", {}).get("reset_seconds"),
        "latents_skipped": analysis["latents"].get("skipped"),
        "paper": PAPER, "mpc": mpc,
        "chains": {n.removeprefix("chains_"): evals[n]["chains"] for n in evals if n.startswith("chains_")},
    }
    summary["targets"] = targets(summary)
    return summary


def targets(s: dict) -> list[dict]:
    pol = s["policies"]
    lmp = pol["lmp"]["average"]
    lmp04 = pol["lmp"]["perturbation"].get(f"{0.4:.2f}")
    ratio = (s["coverage"].get("play_vs") or {}).get("demos")
    small = s["ablation"]["play_minutes"].get("30")
    worst = min(pol["lmp"]["per_task"].values())
    chains = s.get("chains") or {}
    out = [
        {"target": "LMP >= 85.5% over the 18 tasks", "value": lmp, "met": lmp >= 0.855},
        {"target": "GCBC >= 77.9%", "value": pol["gcbc"]["average"], "met": pol["gcbc"]["average"] >= 0.779},
        {"target": "BC >= 70.3%", "value": pol["bc"]["average"], "met": pol["bc"]["average"] >= 0.703},
        {"target": "MTBC >= 66.2%", "value": pol["mtbc"]["average"], "met": pol["mtbc"]["average"] >= 0.662},
        {"target": "every task above 50% for LMP (its worst task)", "value": worst, "met": worst > 0.5},
        {"target": "LMP ahead of GCBC, BC and MTBC", "value": lmp,
         "met": all(lmp > pol[n]["average"] for n in ("gcbc", "bc", "mtbc"))},
        {"target": "LMP >= 78.8% with a 0.4 m perturbation", "value": lmp04,
         "met": lmp04 is not None and lmp04 >= 0.788},
        {"target": "play coverage >= 4x the demos'", "value": ratio, "met": ratio is not None and ratio >= 4},
        {"target": "play coverage >= 4x the demos' (demo resets charged)",
         "value": (s["coverage"].get("play_vs") or {}).get("demos_with_resets"),
         "met": ((s["coverage"].get("play_vs") or {}).get("demos_with_resets") or 0) >= 4},
        {"target": "LMP on 30 min of play >= BC", "value": None if small is None else small["average"],
         "met": small is not None and small["average"] >= pol["bc"]["average"]},
        {"target": "(ambition) LMP >= 90%", "value": lmp, "met": lmp >= 0.90},
    ]
    if "mpc" in pol:
        mine = [pol["mpc"]["per_task"][t] for t in ARTICULATION_TASKS]
        theirs = [pol["gcbc"]["per_task"][t] for t in ARTICULATION_TASKS]
        out.append({"target": "MPC (goal states) >= GCBC on the door, drawer and button tasks",
                    "value": sum(mine) / len(mine), "met": sum(mine) >= sum(theirs)})
    scene = pol["lmp"].get("scene_goals") or {}
    if "withdrawn" in scene:
        v = scene["withdrawn"]["average"]
        out.append({"target": "LMP >= 70% on withdrawn-hand goals (average over their tasks)", "value": v,
                    "met": v >= 0.70})
    if "compound" in scene:
        v = scene["compound"]["all"]["success"]
        out.append({"target": "LMP >= 50% on compound goals", "value": v, "met": v >= 0.50})
    if scene:
        out.append({"target": "LMP >= 88% on the standard cases beside the scene goals", "value": lmp,
                    "met": lmp >= 0.88})
    if "lmp" in chains:
        length = chains["lmp"]["average_length"]
        out += [{"target": "LMP's average chain length > 3.0", "value": length, "met": length > 3.0}]
        if "gcbc" in chains:
            out += [{"target": "LMP's average chain length > GCBC's", "value": length,
                     "met": length > chains["gcbc"]["average_length"]}]
    return out


def versions() -> dict:
    from importlib.metadata import version

    out = {"python": platform.python_version()}
    for pkg in ("lerobot", "torch", "mujoco", "gymnasium", "lerobot_policy_lfp"):
        try:
            out[pkg] = version(pkg)
        except Exception:  # noqa: BLE001  (not installed: say so rather than fail the report)
            out[pkg] = "not installed"
    try:
        out["git_commit"] = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                           check=True, cwd=Path(__file__).parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        out["git_commit"] = "unknown"
    return out


def _batches(p: dict) -> str:
    """"batch 64" or "batch 64; lmp 256, gcbc 256" (a preset's per-type batches, where it has them)."""
    own = p.get("batch_sizes") or {}
    return f"batch {p['batch_size']}" + ("; " + ", ".join(f"{k} {v}" for k, v in own.items()) if own else "")


def _pct(x: float | None) -> str:
    return "n/a" if x is None else f"{100 * x:.1f}%"


def figures(out: Path, s: dict, analysis: dict) -> dict[str, str]:
    pol = s["policies"]
    files = {"per_task": "success_per_task.png", "perturbation": "perturbation.png", "ablation": "ablation.png",
             "latents": "latent_tsne.png", "coverage": "coverage.png"}
    plots.per_task_bars(out / files["per_task"], {n: pol[n]["per_task"] for n in POLICIES}, list(TASKS))
    plots.lines(out / files["perturbation"],
                {n: ([float(k) for k in pol[n]["perturbation"]], [100 * v for v in pol[n]["perturbation"].values()])
                 for n in POLICIES if len(pol[n]["perturbation"]) > 1},
                "start perturbation (m)", "success (%)", "Robustness to perturbed starts")
    abl = s["ablation"]["play_minutes"]
    plots.lines(out / files["ablation"], {"lmp": ([float(m) for m in abl], [100 * v["average"] for v in abl.values()])},
                "minutes of play", "success (%)", f"LMP against play budget ({s['ablation']['steps']} steps each)",
                reference={f"BC, {s['ablation']['bc_demo_minutes']:g} min of demos": 100 * s["ablation"]["bc_average"]})
    curves = analysis["coverage"]["curves"]
    plots.lines(out / files["coverage"], {k: (c["minutes"], c["cells"]) for k, c in curves.items()},
                "minutes of collection", "distinct interaction cells", "Coverage of the interaction space")
    chains = s.get("chains") or {}
    if chains:
        files["chains"] = "chains.png"
        plots.lines(out / files["chains"],
                    {n: (list(range(1, 6)), [100 * c["at_least"][str(k)]["share"] for k in range(1, 6)])
                     for n, c in chains.items()},
                    "tasks done in a row (chain position)", "chains (%)", "Chains of five goals (CALVIN's protocol)")
    lat = analysis["latents"]
    if "xy" in lat:
        plots.latent_scatter(out / files["latents"], lat["xy"], lat["labels"])
    else:
        del files["latents"]
    return files


def run_seconds(s: dict) -> list[float]:
    """Each run's seconds of the work dir the report came from (a summary from before they were kept: one run)."""
    return s.get("wall_time_sessions_s") or [s["wall_time_s"]]


def markdown(s: dict, files: dict[str, str]) -> str:
    p, pol = s["preset_config"], s["policies"]
    paper = s["paper"]["state"] if not p["cameras"] else s["paper"]["pixels"]
    runs = run_seconds(s)
    L = [f"# The study, preset `{s['preset']}`", "",
         "Measured by one run of" if len(runs) == 1 else f"Measured by {len(runs)} runs of the same work dir (a "
         "resumed study; the notes below say what each ran), each", "", "```", s["command"], "```", "",
         f"Wall time: **{s['wall_time_s'] / 60:.1f} min**"
         + ("" if len(runs) == 1 else " in all (runs of " + ", ".join(f"{x / 60:.1f}" for x in runs) + " min)")
         + f" on this machine ({s['versions']['python']}, "
         f"lerobot {s['versions']['lerobot']}, torch {s['versions']['torch']}, mujoco {s['versions']['mujoco']}, "
         f"commit {s['versions']['git_commit']}). Seeds: collection and training {s['seeds']['collection']}; "
         f"test cases {s['seeds']['test_cases']}; checkpoints chosen on {s['seeds']['validation_cases']} "
         f"({p['val_episodes_per_task']} per task), never on the test cases.", "",
         f"Data: {p['play_minutes']:g} min of play, {p['demos_per_task']} expert demos per task "
         f"({s['ablation']['bc_demo_minutes']:g} min), {p['random_minutes']:g} min of random exploration. "
         f"Observations: {'cameras ' + ', '.join(p['cameras']) if p['cameras'] else 'state only'}. "
         f"Training steps: {p['steps']} ({_batches(p)}).", "",
         "## Success on the 18 tasks (Fig. 6a)", "",
         f"{p['test_episodes_per_task']} seeded test cases per task; the average is over tasks, the interval is "
         "Wilson's 95% on the pooled episodes.", "",
         f"![per task]({files['per_task']})", "",
         "| task | " + " | ".join(POLICIES) + " |", "|---|" + "---|" * len(POLICIES)]
    for t in TASKS:
        L.append(f"| {t} | " + " | ".join(_pct(pol[n]["per_task"].get(t)) for n in POLICIES) + " |")
    L.append("| **average (ours)** | " + " | ".join(
        f"**{_pct(pol[n]['average'])}** ({100 * pol[n]['ci95'][0]:.0f}-{100 * pol[n]['ci95'][1]:.0f}%)"
        for n in POLICIES) + " |")
    L.append("| average (paper) | " + " | ".join(_pct(paper.get(n)) for n in POLICIES) + " |")
    L.append("")
    L.append("Checkpoint steps chosen on validation: " + ", ".join(
        f"{n} {pol[n]['checkpoint_steps'] if n == 'bc' else pol[n]['checkpoint_steps'][0]}" for n in POLICIES)
        + " (bc: the set over its 18 policies).")
    b = s.get("budget") or {}
    if b:
        L += ["", f"Training budget (optimizer steps, {_batches(p)}; per minute of each policy's own "
              "data, bc per task): " + ", ".join(f"{n} {v['steps']:,} ({v['steps_per_data_minute']:g}/min)"
                                            for n, v in b.items()) + "."]
    paper_names = s.get("paper_recipe") or []
    if paper_names:
        L += ["", "## The paper's recipe at this budget", "",
              "The same policy types trained with the paper's action recipe (absolute poses, one discretized "
              "logistic mixture over all 8 action dims with the gripper, the paper's GRU over whole windows; "
              f"`configs/*_paper.json`), same data and test cases, {_paper_steps(p)} (batch {p['batch_size']}), "
              "beside this project's defaults (relative actions, MSE head, binary gripper head; "
              "`results/recipe/`).", "",
              "| policy | defaults | paper's recipe | paper (reported) |",
              "|---|---|---|---|"]
        for name in paper_names:
            base = name.removesuffix("_paper")
            ci = pol[name]["ci95"]
            L.append(f"| {base} | {_pct(pol[base]['average'])} | {_pct(pol[name]['average'])} "
                     f"({100 * ci[0]:.0f}-{100 * ci[1]:.0f}%) | {_pct(paper.get(base))} |")
    mpc = s.get("mpc") or []
    if mpc:
        n_mpc = p["mpc_test_episodes_per_task"]
        L += ["", "## Planning from play (mpc)", "",
              "`mpc` (`policies/mpc`): an ensemble model of the desk fitted to the same play, a CEM planner "
              "through it, steered by the goal state or by success classifiers fitted from "
              f"{p['goal_examples']} examples per task (`lerobot-lfp goal-classifiers`). Planning costs tens of "
              f"ms a control step, so mpc is scored on the first {n_mpc} of the {p['test_episodes_per_task']} "
              "test cases per task; lmp and gcbc beside it are on all of them.", "",
              "| task | " + " | ".join("mpc, " + MPC_LABELS[n].format(examples=p["goal_examples"]) for n in mpc)
              + " | lmp | gcbc |",
              "|---|" + "---|" * (len(mpc) + 2)]
        for t in TASKS:
            L.append(f"| {t} | " + " | ".join(_pct(pol[n]["per_task"].get(t)) for n in (*mpc, "lmp", "gcbc")) + " |")
        L.append("| **average** | " + " | ".join(
            f"**{_pct(pol[n]['average'])}** ({100 * pol[n]['ci95'][0]:.0f}-{100 * pol[n]['ci95'][1]:.0f}%)"
            for n in (*mpc, "lmp", "gcbc")) + " |")
        L.append("| planning time a control step (one env, one core) | " + " | ".join(
            f"{pol[n]['planning_ms_per_step']:.1f} ms" if pol[n].get("planning_ms_per_step") else "n/a"
            for n in mpc) + " | - | - |")
    keys = sorted({k for n in POLICIES for k in pol[n]["perturbation"]}, key=float)
    L += ["", "## Perturbed starts (Fig. 6b)", "", f"![perturbation]({files['perturbation']})", "",
          f"{p['perturbed_episodes_per_task']} cases per task at each distance > 0.", "",
          "| policy | " + " | ".join(f"{float(k):.1f} m" for k in keys) + " |", "|---|" + "---|" * len(keys)]
    for n in POLICIES:
        L.append(f"| {n} | " + " | ".join(_pct(pol[n]["perturbation"].get(k)) for k in keys) + " |")
    pp = s["paper"]["perturbed_0.4m"]
    L.append(f"\nThe paper at 0.4 m: lmp {_pct(pp['lmp'])}, gcbc {_pct(pp['gcbc'])}, bc {_pct(pp['bc'])}.")
    abl = s["ablation"]
    L += ["", "## Play budget (Fig. 8)", "", f"![ablation]({files['ablation']})", "",
          f"LMP trained for {abl['steps']} steps on the first N minutes of play (each budget its own run, the whole "
          f"play's too), picked on validation at half and all of its steps; {p['perturbed_episodes_per_task']} "
          f"test cases per task; BC (dashed) uses {abl['bc_demo_minutes']:g} min of demos.", "",
          "| minutes of play | LMP success | checkpoint (steps) |", "|---|---|---|"]
    L += [f"| {m} | {_pct(v['average'])} | {v['checkpoint_step']} |" for m, v in abl["play_minutes"].items()]
    L.append(f"| BC on {abl['bc_demo_minutes']:g} min of demos | {_pct(abl['bc_average'])} |")
    cov = s["coverage"]
    L += ["", "## Coverage of the interaction space (Fig. 2c)", "", f"![coverage]({files['coverage']})", "",
          "Distinct quantized object states (block position in 5 cm cells and upright/flat, door and drawer in "
          "2 cm cells, three lights) visited against collection time.", "",
          f"At {cov['at_minutes']:g} min: " + ", ".join(f"{k} {v} cells" for k, v in cov["cells"].items()) + ". "
          "Play / demos: " + (f"**{cov['play_vs']['demos']:.2f}x**" if cov["play_vs"].get("demos") else "n/a")
          + f" (paper {s['paper']['coverage_play_vs_demos']}x); play / random: "
          + (f"**{cov['play_vs']['random']:.2f}x**" if cov["play_vs"].get("random") else "n/a")
          + f" (paper {s['paper']['coverage_play_vs_random']}x)."]
    with_resets = cov["play_vs"].get("demos_with_resets")
    if with_resets:
        reset_s = s.get("demo_reset_seconds")
        L += ["", f"With each demo charged the {reset_s:.1f} s the scripted expert needs to reset a random scene "
              "(one block pick-and-place, one door and one drawer move, 1.5 button presses; "
              "`study.coverage.demo_reset_seconds`): play / demos **" + f"{with_resets:.2f}x**."]
    chains = s.get("chains") or {}
    if chains:
        counts = sorted({c["chains"] for c in chains.values()}, reverse=True)
        n_chains = " or ".join(str(n) for n in counts) + (" (the first ones; see the table)" if len(counts) > 1 else "")
        L += ["", "## Chains of five goals (CALVIN's protocol)", "", f"![chains]({files['chains']})", "",
              f"{n_chains} seeded test chains (`envs/chains.py`): five different tasks whose preconditions hold in "
              "turn, each goal the scripted expert's state when that subtask's oracle fired (between subtasks the "
              "expert sets a block it holds down and no goal changes a part besides its own task's), the next goal "
              f"given once the current oracle fires, at most {p['episode_length']} steps per subtask. Average length: "
              "the mean number of "
              "tasks done in a row (95% t-interval)."]
        streamed = {n: c for n, c in chains.items() if c.get("rng_streams", 1) > 1}
        for n, c in streamed.items():
            L[-1] += (f" {n} draws at run time: its chains ran on {c['rng_streams']} random streams of its draws "
                      "(`evaluation.chains`), whose averages were "
                      + " / ".join(f"{x:.2f}" for x in c["stream_average_lengths"])
                      + "; the table pools them, the interval is over the chains' means.")
        L += ["", "| policy | chains | average length | >= 1 | >= 2 | >= 3 | >= 4 | 5 |",
              "|---|---|---|---|---|---|---|---|"]
        for n, c in chains.items():
            lo, hi = c["average_length_ci95"]
            runs = f" x {c['rng_streams']}" if n in streamed else ""
            L.append(f"| {n} | {c['chains']}{runs} | **{c['average_length']:.2f}** ({lo:.2f}-{hi:.2f}) | "
                     + " | ".join(_pct(c["at_least"][str(k)]["share"]) for k in range(1, 6)) + " |")
        counted = ("; " + ", ".join(streamed) + " over every stream's runs") if streamed else ""
        L += ["", f"Success per task where it came up inside a chain (done / attempted{counted}):", "",
              "| task | " + " | ".join(chains) + " |", "|---|" + "---|" * len(chains)]
        for t in TASKS:
            cells = []
            for c in chains.values():
                r = c["per_task"].get(t)
                cells.append("-" if r is None else f"{r['done']} / {r['attempted']}")
            L.append(f"| {t} | " + " | ".join(cells) + " |")
    L += scene_goal_markdown(s)
    L += ["", "## Latent plan space (Fig. 4)", ""]
    if "latents" in files:
        L += [f"![t-SNE]({files['latents']})", "", "Plan-recognition means of random play windows (grey) and of "
              "task demos (coloured), embedded with t-SNE."]
    else:
        L.append(f"Not drawn: {s['latents_skipped']}.")
    r = s["retries"]
    if r:
        L += ["", "## Retrying", "",
              f"Of {r['grasp_rollouts']} LMP test rollouts of grasping tasks, {r['retried']} closed the gripper "
              f"more than once ({_pct(r['retry_rate'])}); {_pct(r['success_after_retry'])} of those succeeded, and "
              f"{_pct(r['successes_needing_retry'])} of the successes came after a retry."]
    L += ["", "## Targets", "", "| target | measured | met |", "|---|---|---|"]
    for t in s["targets"]:
        v = t["value"]
        if v is None:
            shown = "n/a"
        elif "coverage" in t["target"]:
            shown = f"{v:.2f}x"
        elif "length" in t["target"]:
            shown = f"{v:.2f}"
        else:
            shown = _pct(v)
        L.append(f"| {t['target']} | {shown} | {'yes' if t['met'] else '**no**'} |")
    L.append("")
    return "\n".join(L)


def scene_goal_markdown(s: dict) -> list[str]:
    """The scene goals' section (`envs.scene_goals`), beside the standard cases; [] when none were run."""
    pol = s["policies"]
    names = [n for n in pol if pol[n].get("scene_goals")]
    if not names:
        return []
    p = s["preset_config"]

    def cell(r: dict | None) -> str:
        return "-" if r is None else f"{_pct(r['success'])} ({100 * r['ci95'][0]:.0f}-{100 * r['ci95'][1]:.0f}%)"

    L = ["", "## Scene goals: the hand withdrawn, two changes in one goal", "",
         f"The chosen checkpoints on scene goals (`docs/scene-goals.md`), unperturbed test cases: withdrawn-hand goals "
         f"({p.get('withdrawn_episodes_per_task')} per task, the 15 tasks whose change persists without the hand: the "
         "goal captured once the expert's arm is back at a rest pose, open) and compound goals "
         f"({p.get('compound_test_cases')} cases: two tasks' changes, half of them with a light; a success when both "
         "hold). Averages over tasks as in the standard table; intervals Wilson's 95% on the pooled episodes.", "",
         "| policy | standard (18 tasks) | withdrawn hand (15 tasks) | compound | compound, no light | "
         "compound, a light |", "|---|---|---|---|---|---|"]
    for n in names:
        g = pol[n]["scene_goals"]
        w = g.get("withdrawn")
        c = g.get("compound") or {}
        std = {"success": pol[n]["average"], "ci95": pol[n]["ci95"]}
        L.append(f"| {n} | {cell(std)} | {cell(None if w is None else {'success': w['average'], 'ci95': w['ci95']})}"
                 f" | {cell(c.get('all'))} | {cell(c.get('without_lamp'))} | {cell(c.get('with_lamp'))} |")
    withdrawn = [n for n in names if "withdrawn" in pol[n]["scene_goals"]]
    if withdrawn:
        tasks = list(pol[withdrawn[0]]["scene_goals"]["withdrawn"]["per_task"])
        L += ["", "Withdrawn-hand goals per task (standard cases beside them):", "",
              "| task | " + " | ".join(f"{n} withdrawn | {n} standard" for n in withdrawn) + " |",
              "|---|" + "---|---|" * len(withdrawn)]
        for t in tasks:
            L.append(f"| {t} | " + " | ".join(
                f"{_pct(pol[n]['scene_goals']['withdrawn']['per_task'].get(t))} | {_pct(pol[n]['per_task'].get(t))}"
                for n in withdrawn) + " |")
    return L


def write_report(study, evals: dict, analysis: dict, sessions: list[float], command: str) -> dict:
    out = study.out
    out.mkdir(parents=True, exist_ok=True)
    s = summarize(evals, analysis, study, sessions, command)
    files = figures(out, s, analysis)
    notes = out / "NOTES.md"  # hand-written findings, kept across reruns and appended to the README
    text = markdown(s, files) + (("\n" + notes.read_text()) if notes.exists() else "")
    (out / "README.md").write_text(text)
    (out / "summary.json").write_text(json.dumps(s, indent=2) + "\n")
    return s
