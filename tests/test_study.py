"""`lerobot-lfp reproduce --preset smoke` end to end, and the study's own measurements."""

import importlib.metadata
import json
import subprocess

import numpy as np
import pytest
from conftest import run_bounded
from PIL import Image

from lerobot_lfp.envs.scene import STATE_NAMES
from lerobot_lfp.envs.tasks import TASKS
from lerobot_lfp.study.coverage import cells, compare, coverage_curve
from lerobot_lfp.study.jobs import with_dependencies
from lerobot_lfp.study.pipeline import Study
from lerobot_lfp.study.presets import PRESETS, get_preset

FIGURES = ("success_per_task.png", "perturbation.png", "ablation.png", "latent_tsne.png", "coverage.png",
           "chains.png")


@pytest.fixture(scope="module")
def smoke(tmp_path_factory, bin_dir, subprocess_env):
    base = tmp_path_factory.mktemp("smoke")
    cmd = [str(bin_dir / "lerobot-lfp"), "reproduce", "--preset", "smoke", "--out", str(base / "results"),
           "--work", str(base / "work")]
    # 2,700 s: in CI it runs beside the other LeRobot's suite (786 s with the machine to itself)
    r = subprocess.run(cmd, env=subprocess_env, capture_output=True, text=True, timeout=2700)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return base, cmd, r


@pytest.mark.study_whole
def test_smoke_preset_writes_every_artefact(smoke):
    base, _, _ = smoke
    out = base / "results"
    s = json.loads((out / "summary.json").read_text())
    assert s["preset"] == "smoke" and s["wall_time_s"] > 0 and len(s["wall_time_sessions_s"]) == 1
    assert "Measured by one run of" in (out / "README.md").read_text()
    assert set(s["policies"]) == {"lmp", "gcbc", "bc", "mtbc", "lmp_paper", "gcbc_paper", "mpc", "mpc_classifier"}
    for name, pol in s["policies"].items():
        assert list(pol["per_task"]) == list(TASKS), name
        assert all(0 <= v <= 1 for v in pol["per_task"].values())
        assert pol["average"] == pytest.approx(np.mean(list(pol["per_task"].values())))
        assert 0 <= pol["ci95"][0] <= pol["average"] <= pol["ci95"][1] <= 1
        assert "0.00" in pol["perturbation"]
    for name in ("lmp", "gcbc", "bc"):
        assert list(s["policies"][name]["perturbation"]) == ["0.00", "0.40"]
    assert set(s["ablation"]["play_minutes"]) == {"1", "2"}
    cov = s["coverage"]
    assert set(cov["cells"]) == {"play", "demos", "random", "demos_with_resets"}
    assert all(cov["cells"][k] > 0 for k in ("play", "demos", "random"))
    assert s["demo_reset_seconds"] > 5  # a scripted reset of a random scene takes seconds, not nothing
    assert set(s["paper_recipe"]) == {"lmp_paper", "gcbc_paper"}
    assert set(s["budget"]) == {"lmp", "gcbc", "bc", "mtbc", "mpc"}
    assert all(b["steps"] > 0 for b in s["budget"].values())
    assert s["retries"]["grasp_rollouts"] == sum(t in s["policies"]["lmp"]["per_task"] for t in
                                                 ("grasp_lift", "grasp_upright", "grasp_flat", "put_in_shelf",
                                                  "pull_out_of_shelf", "rotate_left", "rotate_right"))
    assert {t["target"] for t in s["targets"]} >= {"LMP >= 85.5% over the 18 tasks", "play coverage >= 4x the demos'"}
    assert set(s["mpc"]) == {"mpc", "mpc_classifier"}
    for name in s["mpc"]:  # planning from the same play, toward goal states and toward 1-example classifiers
        mpc = s["policies"][name]
        assert list(mpc["per_task"]) == list(TASKS) and mpc["episodes"] == len(TASKS)
        assert mpc["planning_ms_per_step"] > 0
    assert json.loads((base / "work" / "train" / "mpc_classifier" / "config.json").read_text())["goal"] == "classifier"
    assert "MPC (goal states) >= GCBC on the door, drawer and button tasks" in {t["target"] for t in s["targets"]}
    assert set(s["chains"]) == {"lmp", "gcbc", "mtbc", "mpc"}
    for n, c in s["chains"].items():
        k = 1 if n == "mpc" else 2  # mpc on the first of the test chains (its planning's cost)
        # The smoke preset's 2 random streams: run by the policies that draw (lmp's plans, mpc's planner) only.
        streams = 2 if n in ("lmp", "mpc") else 1
        assert c.get("rng_streams", 1) == streams, n
        assert c["chains"] == k and 0 <= c["average_length"] <= 5 and len(c["lengths"]) == k * streams
    assert {"LMP's average chain length > 3.0", "LMP's average chain length > GCBC's", "BC >= 70.3%"} <= {
        t["target"] for t in s["targets"]}
    assert list((base / "work" / "videos" / "chains_lmp").rglob("*.mp4"))
    assert (base / "work" / "videos" / "chains_lmp.rrd").stat().st_size > 0
    assert s["versions"]["lerobot"] == importlib.metadata.version("lerobot")  # whichever LeRobot ran it
    for f in FIGURES:
        with Image.open(out / f) as im:
            assert im.size[0] > 300 and im.size[1] > 200, f
    readme = (out / "README.md").read_text()
    for section in ("Success on the 18 tasks", "The paper's recipe at this budget", "Perturbed starts", "Play budget",
                    "Coverage", "Latent plan space", "Retrying", "Chains of five goals", "Targets",
                    "Planning from play (mpc)", "lerobot-lfp reproduce --preset smoke"):
        assert section in readme, section
    for f in FIGURES:
        assert f"({f})" in readme
    # Checkpoints were chosen on validation cases only, and every bc policy was trained for its own task.
    ev = json.loads((base / "work" / "eval" / "lmp.json").read_text())[0]
    assert ev["validation"] and all("val_success" in v for v in ev["validation"])
    bc = json.loads((base / "work" / "eval" / "bc.json").read_text())
    assert [list(r["test"]["0.00"]["report"]["per_task"]) for r in bc] == [[t] for t in TASKS]
    cfg = json.loads((base / "work" / "train" / "bc_open_drawer" / "checkpoints" / "last" / "pretrained_model"
                      / "config.json").read_text())
    assert cfg["task"] == "open_drawer"


@pytest.mark.study_whole
def test_rerunning_a_finished_study_reuses_its_work(smoke, subprocess_env):
    base, cmd, _ = smoke
    before = json.loads((base / "results" / "summary.json").read_text())
    r = subprocess.run(cmd, env=subprocess_env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "[reproduce] start" not in r.stdout
    after = json.loads((base / "results" / "summary.json").read_text())
    assert after["policies"] == before["policies"] and after["wall_time_s"] >= before["wall_time_s"]
    assert len(after["wall_time_sessions_s"]) == len(before["wall_time_sessions_s"]) + 1  # a second run of the dir
    assert f"Measured by {len(after['wall_time_sessions_s'])} runs" in (base / "results" / "README.md").read_text()


@pytest.mark.study_whole
def test_report_only_rewrites_the_report_from_finished_jobs(smoke, subprocess_env):
    base, cmd, _ = smoke
    out = base / "results"
    timing = (base / "work" / "timing.json").read_text()
    (out / "NOTES.md").write_text("## Hand-written findings\n")
    r = subprocess.run([*cmd, "--report-only"], env=subprocess_env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "[reproduce] start" not in r.stdout
    readme = (out / "README.md").read_text()
    assert "## Hand-written findings" in readme and "--report-only" not in readme
    assert (base / "work" / "timing.json").read_text() == timing  # rewriting a report is not study time
    (base / "work" / "markers" / "eval_gcbc.done").rename(base / "work" / "gcbc.done.aside")
    try:
        r = subprocess.run([*cmd, "--report-only"], env=subprocess_env, capture_output=True, text=True, timeout=600)
        assert r.returncode != 0 and "eval_gcbc" in r.stderr
    finally:
        (base / "work" / "gcbc.done.aside").rename(base / "work" / "markers" / "eval_gcbc.done")
    (out / "NOTES.md").unlink()


@pytest.mark.study_whole
def test_the_analysis_is_redone_after_lmp_is_evaluated_again(smoke):
    """analysis.json (coverage, lmp's latent map) is reused while it is newer than lmp's evaluation; a rerun of lmp's
    jobs in the same work dir (a new checkpoint picked) makes it map the latents again."""
    import os

    from lerobot_lfp.study.analysis import analyse
    from lerobot_lfp.study.pipeline import Study

    base, _, _ = smoke
    work = base / "work"
    study = Study(get_preset("smoke"), work, base / "results")
    cache, lmp_eval = work / "analysis.json", work / "eval" / "lmp.json"
    fresh = json.loads(cache.read_text())
    cache.write_text(json.dumps({**fresh, "marker": "cached"}) + "\n")
    assert analyse(study)["marker"] == "cached"
    later = cache.stat().st_mtime + 10
    os.utime(lmp_eval, (later, later))
    redone = analyse(study)
    assert "marker" not in redone and "marker" not in json.loads(cache.read_text())
    assert redone["latents"]["checkpoint"] == json.loads(lmp_eval.read_text())[0]["checkpoint"]


# The smoke study's jobs that lean on LeRobot's API where 0.4.4 and 0.6 differ (lerobot_compat.py): play and demos
# written as LeRobotDatasets, `lerobot-lfp train` on lerobot-train's loop (lmp, mtbc, mpc, and a bc on the episodes
# of its task), checkpoints loaded and evaluated on the playground env (eval_job), chains with a rerun recording,
# goal classifiers fitted from a checkpoint. The other LeRobot's suite runs these instead of the whole study.
SUBSET = ["chains_lmp", "eval_mtbc", "eval_mpc_classifier", "train_bc_open_drawer"]


@pytest.mark.study_subset
def test_the_version_sensitive_jobs_of_the_smoke_study(tmp_path, bin_dir, subprocess_env):
    work = tmp_path / "work"
    cmd = [str(bin_dir / "lerobot-lfp"), "reproduce", "--preset", "smoke", "--out", str(tmp_path / "results"),
           "--work", str(work), "--only", *SUBSET]
    r = run_bounded(cmd, subprocess_env, timeout=1800)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert sorted(p.stem for p in (work / "markers").glob("*.done")) == sorted(
        j.name for j in with_dependencies(Study(get_preset("smoke"), work, tmp_path / "results").jobs(), SUBSET))
    assert not (tmp_path / "results" / "summary.json").exists()  # --only writes no report
    for name in ("lmp", "mtbc", "mpc_classifier"):
        ev = json.loads((work / "eval" / f"{name}.json").read_text())[0]
        per_task = ev["test"]["0.00"]["report"]["per_task"]
        assert list(per_task) == list(TASKS) and all(0 <= v["success"] <= 1 for v in per_task.values()), name
    assert json.loads((work / "eval" / "lmp.json").read_text())[0]["validation"]  # chosen on validation
    assert json.loads((work / "eval" / "mpc_classifier.json").read_text())[0]["planning_ms_per_step"] > 0
    chains = json.loads((work / "eval" / "chains_lmp.json").read_text())["chains"]
    assert chains["chains"] == 2 and len(chains["lengths"]) == 2 * chains["rng_streams"]
    assert all(0 <= n <= 5 for n in chains["lengths"])
    assert (work / "videos" / "chains_lmp.rrd").stat().st_size > 0
    bc = work / "train" / "bc_open_drawer" / "checkpoints" / "last" / "pretrained_model" / "config.json"
    assert json.loads(bc.read_text())["task"] == "open_drawer"


def test_sigterm_stops_the_study_with_its_jobs(tmp_path, bin_dir, subprocess_env):
    """`kill` on a running study ends it as Ctrl-C does: the running job and its worker processes are gone and the
    study's wall time so far is kept. (Collection's pool workers also exit once their parent dies, so this checks
    the SIGTERM handling, not that jobs are stopped as process groups.)"""
    import os
    import signal
    import time
    from pathlib import Path

    work = tmp_path / "work"
    cmd = [str(bin_dir / "lerobot-lfp"), "reproduce", "--preset", "smoke", "--out", str(tmp_path / "results"),
           "--work", str(work)]

    def job_processes() -> list[str]:  # live processes working on this study's directory, the runner's aside
        found = []
        for p in Path("/proc").iterdir():
            try:
                line = (p / "cmdline").read_bytes().replace(b"\0", b" ").decode()
                alive = (p / "stat").read_text().split(") ")[-1][0] != "Z"
            except (OSError, IndexError):
                continue
            if p.name.isdigit() and int(p.name) not in (os.getpid(), proc.pid) and str(work) in line and alive:
                found.append(line)
        return found

    proc = subprocess.Popen(cmd, env=subprocess_env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        assert proc.stdout.readline().startswith("[reproduce] start collect_play")
        deadline = time.time() + 60  # until the job runs, then a moment for its worker pool to come up beside it
        while not job_processes() and time.time() < deadline:
            time.sleep(0.2)
        assert job_processes()
        time.sleep(2.0)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=60) == 128 + signal.SIGTERM
    finally:
        proc.kill()

    deadline = time.time() + 10
    while job_processes() and time.time() < deadline:
        time.sleep(0.2)
    assert job_processes() == []
    assert len(json.loads((work / "timing.json").read_text())["sessions"]) == 1


def test_unknown_preset_is_refused():
    with pytest.raises(ValueError, match="unknown preset 'big'"):
        get_preset("big")
    assert set(PRESETS) == {"smoke", "state", "pixels-gpu"}


def test_only_picks_the_named_jobs_and_what_they_need(tmp_path):
    """`reproduce --only chains_lmp` runs play's collection, lmp's training and evaluation and its chains: no other."""
    from lerobot_lfp.study.jobs import with_dependencies
    from lerobot_lfp.study.pipeline import Study

    jobs = Study(get_preset("state"), tmp_path / "work", tmp_path / "out").jobs()
    assert sorted(j.name for j in with_dependencies(jobs, ["chains_lmp"])) == ["chains_lmp", "collect_play",
                                                                                 "eval_lmp", "train_lmp"]
    assert sorted(j.name for j in with_dependencies(jobs, ["eval_gcbc", "train_lmp"])) == [
        "collect_play", "eval_gcbc", "train_gcbc", "train_lmp"]
    with pytest.raises(ValueError, match=r"unknown jobs \['train_lmpp'\]"):
        with_dependencies(jobs, ["train_lmpp"])


def test_mpc_chains_need_goal_state_mpc():
    from dataclasses import replace

    smoke = get_preset("smoke")
    assert "mpc" in smoke.chain_policies and "state" in smoke.mpc_goals
    with pytest.raises(ValueError, match="chain_policies has 'mpc' but mpc_goals \\('classifier',\\)"):
        replace(smoke, mpc_goals=("classifier",))


def test_ablation_budgets_are_picked_at_half_and_all_their_steps(tmp_path):
    """Every play budget, the whole play included, is its own lmp run of `ablation_steps` saved at half and all of
    them and evaluated on validation like the others (the whole play's point is not a checkpoint of the main run)."""
    from dataclasses import replace

    from lerobot_lfp.study.pipeline import Study

    preset = get_preset("state")
    study = Study(preset, tmp_path / "work", tmp_path / "out")
    jobs = {j.name: j for j in study.jobs()}
    assert preset.ablation_budgets() == (30, 60, 180)

    def arg(name: str, flag: str) -> str:
        (a,) = [a for a in jobs[name].command() if a.startswith(flag + "=")]
        return a.split("=", 1)[1]

    for m, episodes in ((30, 10), (60, 20), (180, 60)):
        assert int(arg(f"train_lmp_{m}min", "--save_freq")) == preset.ablation_steps // 2
        assert int(arg(f"train_lmp_{m}min", "--steps")) == preset.ablation_steps
        assert arg(f"train_lmp_{m}min", "--dataset.episodes") == str(list(range(episodes)))
    assert jobs["eval_ablation"].deps == ["train_lmp_30min", "train_lmp_60min", "train_lmp_180min"]
    with pytest.raises(ValueError, match=r"ablation_minutes \(30, 200\) must lie between 0 and play_minutes 180"):
        replace(preset, ablation_minutes=(30, 200))


def test_state_preset_trains_each_type_at_its_own_batch(tmp_path):
    """lmp and gcbc (one trained step a window) at 256 windows, the ablation's lmp too; the paper-recipe run and the
    demo policies at the preset's common batch."""
    from lerobot_lfp.study.pipeline import Study

    preset = get_preset("state")
    jobs = {j.name: j for j in Study(preset, tmp_path / "work", tmp_path / "out").jobs()}

    def batch(name: str) -> int:
        (arg,) = [a for a in jobs[name].command() if a.startswith("--batch_size=")]
        return int(arg.split("=")[1])

    assert preset.batch_sizes == {"lmp": 256, "gcbc": 256, "mpc": 256} and preset.batch_size == 64
    assert [batch(n) for n in ("train_lmp", "train_gcbc", "train_lmp_30min")] == [256] * 3
    assert [batch(n) for n in ("train_lmp_paper", "train_mtbc")] == [64] * 2


def test_state_preset_gives_each_run_its_own_step_budget(tmp_path):
    """The paper-recipe runs train `paper_recipe_steps`, the ablation's budgets `ablation_steps`, the rest their
    type's `steps`; lmp's long run starts first."""
    from lerobot_lfp.study.pipeline import Study

    preset = get_preset("state")
    jobs = Study(preset, tmp_path / "work", tmp_path / "out").jobs()
    by_name = {j.name: j for j in jobs}

    def steps(name: str) -> int:
        (arg,) = [a for a in by_name[name].command() if a.startswith("--steps=")]
        return int(arg.split("=")[1])

    assert preset.paper_recipe_steps is not None and preset.paper_recipe_steps != preset.steps["lmp"]
    assert [steps(n) for n in by_name if n.startswith("train_") and n.endswith("_paper")] == [preset.paper_recipe_steps]
    assert [steps(n) for n in ("train_lmp_30min", "train_lmp_60min")] == [preset.ablation_steps] * 2
    assert [steps(n) for n in ("train_lmp", "train_gcbc", "train_mtbc")] == [preset.steps[t] for t in
                                                                             ("lmp", "gcbc", "mtbc")]
    assert [j.name for j in jobs if j.name.startswith("train_")][0] == "train_lmp"


def _states(n: int) -> np.ndarray:
    s = np.zeros((n, len(STATE_NAMES)), dtype=np.float32)
    s[:, STATE_NAMES.index("block_qw")] = 1
    return s


def test_coverage_counts_distinct_cells_in_collection_order():
    s = _states(300)
    s[100:, STATE_NAMES.index("door")] = 0.1  # a new cell after 100 frames
    s[200:, STATE_NAMES.index("block_x")] = 0.3  # and another after 200
    c = cells(s)
    assert len(np.unique(c, axis=0)) == 3
    curve = coverage_curve(s, fps=30, points=3)
    assert curve["cells"] == [1, 2, 3] and curve["total_minutes"] == pytest.approx(300 / 30 / 60)
    still = coverage_curve(_states(600), fps=30, points=3)
    cmp = compare({"play": curve, "demos": still})
    assert cmp["cells"] == {"play": 3, "demos": 1} and cmp["play_vs"]["demos"] == 3
    with pytest.raises(ValueError, match=r"\(T, 30\)"):
        cells(np.zeros((5, 7)))


def test_demo_resets_delay_what_later_episodes_reach():
    s = _states(300)
    s[100:, STATE_NAMES.index("door")] = 0.1  # episode 2 (frames 100..199) reaches a new cell at once
    s[200:, STATE_NAMES.index("block_x")] = 0.3  # episode 3 another
    plain = coverage_curve(s, fps=30, points=3, episode_lengths=[100, 100, 100])
    charged = coverage_curve(s, fps=30, points=3, episode_lengths=[100, 100, 100], reset_seconds=10.0)
    # Two resets of 10 s: the stream ends 20 s later and each new cell is seen 10 s later per reset before it.
    assert charged["total_minutes"] == pytest.approx((300 / 30 + 20) / 60)
    assert plain["cells"] == [1, 2, 3] and charged["cells"] == [1, 2, 3]
    assert charged["minutes"][0] == pytest.approx(30 / 60 / 3)
    cmp = compare({"play": plain, "demos_with_resets": charged})
    assert cmp["at_minutes"] == pytest.approx(round(300 / 30 / 60, 2))  # compared at the simulated length
    assert cmp["cells"]["demos_with_resets"] == 1  # 10 s in: episode 2 has not started yet
    with pytest.raises(ValueError, match="episode_lengths summing to the 300 frames"):
        coverage_curve(s, fps=30, reset_seconds=5.0, episode_lengths=[100, 100])


def test_checkpoint_choice_breaks_ties_to_the_later_one_even_when_the_averages_differ_in_the_last_bits():
    from lerobot_lfp.study.eval_job import best_index

    # a study's lmp: 94 of 108 validation episodes at 15,000 and at 25,000 steps, averaged in another order
    assert best_index([0.7962962962962963, 0.8703703703703705, 0.8425925925925926, 0.8703703703703703]) == 3
    assert best_index([0.5, 0.75, 0.7]) == 1
    assert best_index([0.5]) == 0
    with pytest.raises(ValueError, match="no validation results"):
        best_index([])
