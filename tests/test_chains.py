"""Chains of five goals: seeded cases the expert finishes, the env's goal hand-over, the policies' hook on a new goal,
and `lerobot-lfp eval --chains` through LeRobot's own rollout."""

import json
import subprocess

import numpy as np
import pytest
import torch
from conftest import save_untrained_policy
from test_evaluation import ReplayPolicy, _identity_loaded

from lerobot_lfp.envs.chains import CHAIN_LENGTH, chain_case, chain_seed
from lerobot_lfp.envs.configuration_playground import PlaygroundEnvConfig
from lerobot_lfp.envs.desk_parts import changed_parts, side_effects, task_part
from lerobot_lfp.envs.playground_env import PlaygroundEnv
from lerobot_lfp.envs.scene import STATE_INDEX, STATE_NAMES
from lerobot_lfp.envs.tasks import TASKS, snapshot
from lerobot_lfp.envs.test_cases import case_seed
from lerobot_lfp.evaluation.chains import RNG_STREAM_STRIDE, chain_report, evaluate_chains, samples_at_run_time


def test_chain_cases_are_seeded_distinct_and_use_five_different_tasks():
    a, b = chain_case(0, "val"), chain_case(1, "val")
    assert a is chain_case(0, "val")  # drawn once per process
    assert a.tasks != b.tasks
    for case in (a, b, chain_case(0, "test")):
        assert len(case.tasks) == CHAIN_LENGTH == len(set(case.tasks)) and set(case.tasks) <= set(TASKS)
        assert len(case.goal_states) == len(case.expert_actions) == CHAIN_LENGTH
    single = {case_seed(t, i, s) for t in TASKS for i in range(100) for s in ("test", "val", "train")}
    chains = {chain_seed(i, s) for i in range(100) for s in ("test", "val")}
    assert not single & chains and len(chains) == 200
    with pytest.raises(ValueError, match="unknown split"):
        chain_seed(0, "dev")


def test_the_env_hands_over_each_goal_when_its_oracle_fires_and_the_experts_actions_finish_the_chain():
    env = PlaygroundEnv(task="chain", cameras=("static",), image_size=32, split="val", episode_steps=1500)
    obs, info = env.reset(seed=2)
    case = env.chain_case
    assert env.task_description == case.tasks[0] and info["chain_length"] == 0
    np.testing.assert_allclose(obs["robot_state"]["goal_state"], case.goal_states[0])
    goal_image = obs["pixels"]["goal_static"].copy()
    ends = np.cumsum(case.expert_steps)
    rewards, seen_tasks = [], []
    for t, action in enumerate(np.concatenate(case.expert_actions), start=1):
        obs, reward, terminated, truncated, info = env.step(action)
        rewards.append(reward)
        seen_tasks.append(info["task"])
        if t in ends[:-1]:  # the next goal is in the very observation that finished this one
            k = int(np.searchsorted(ends, t)) + 1
            np.testing.assert_allclose(obs["robot_state"]["goal_state"], case.goal_states[k])
            assert env.task_description == case.tasks[k]
            assert not np.array_equal(obs["pixels"]["goal_static"], goal_image)
            goal_image = obs["pixels"]["goal_static"].copy()
        assert not truncated
    assert terminated and info["is_success"] and info["chain_length"] == CHAIN_LENGTH
    assert sum(rewards) == CHAIN_LENGTH and [t for t, r in enumerate(rewards, 1) if r] == list(ends)
    env.close()


def test_each_subtask_starts_with_an_empty_gripper_and_its_goal_changes_only_its_own_part():
    """The expert ends each subtask as the play operator ends a behaviour (a held block set down where it is), and a
    task whose expert run moves another part of the desk is not drawn: each goal is one task done, as a single-task
    case's goal is. Checked by replaying the expert's actions in the env (the state each subtask's expert starts
    from is the one after the tidy-up)."""
    env = PlaygroundEnv(task="chain", cameras=(), split="val", episode_steps=1500)
    tidied = 0
    for seed in range(6):
        env.reset(seed=seed)
        case = env.chain_case
        assert case.tidy_steps[0] == 0
        for k, actions in enumerate(case.expert_actions):
            for t, action in enumerate(actions):
                if t == case.tidy_steps[k]:
                    assert not snapshot(env.scene).block.held, (seed, k, case.tasks)
                    assert not side_effects(env.scene.observation_state(), case.goal_states[k], case.tasks[k]), \
                        (seed, k, case.tasks)
                assert env.chain_done == k  # the tidy-up does not finish the next subtask early
                env.step(action)
            tidied += case.tidy_steps[k] > 0
        assert env.chain_done == CHAIN_LENGTH
    assert tidied > 0  # the check above ran after some tidy-ups, not only at chain starts
    env.close()


def test_side_effects_are_the_parts_a_goal_changes_besides_its_tasks_own():
    before = np.zeros(len(STATE_NAMES))
    before[STATE_INDEX["block_qw"]] = 1.0
    after = before.copy()
    after[STATE_INDEX["light_red"]] = 1.0
    after[STATE_INDEX["block_x"]] = 0.05
    after[STATE_INDEX["drawer"]] = 0.005  # under a centimetre: unchanged
    assert changed_parts(before, after) == {"light_red", "block"}
    assert side_effects(before, after, "push_red_button") == {"block"}
    assert side_effects(before, after, "grasp_lift") == {"light_red"}
    assert task_part("close_sliding") == "door" and task_part("open_drawer") == "drawer"
    with pytest.raises(ValueError, match="unknown task 'push_button'"):
        task_part("push_button")


def test_a_subtask_that_runs_out_of_steps_ends_the_chain():
    first = chain_case(2, "val").expert_actions[0]
    limit = len(first) + 5  # the first subtask fits, holding still through the second does not
    env = PlaygroundEnv(task="chain", cameras=(), split="val", episode_steps=1500, subtask_steps=limit)
    env.reset(seed=2)
    hold = np.tile(first[-1], (2 * limit, 1))
    steps = 0
    for action in np.concatenate([first, hold]):
        _, _, terminated, truncated, info = env.step(action)
        steps += 1
        if terminated or truncated:
            break
    assert truncated and not terminated and info["chain_length"] == 1
    assert steps == len(first) + limit  # `limit` steps for the second subtask, then the end
    with pytest.raises(ValueError, match="perturbation"):
        PlaygroundEnv(task="chain", cameras=(), perturbation=0.2)


def test_chain_report_counts_chains_by_length_and_tasks_where_they_came_up():
    tasks = [("a", "b", "c", "d", "e"), ("a", "c", "b", "d", "e"), ("b", "a", "c", "d", "e")]
    r = chain_report([5, 1, 0], tasks)
    assert [r["at_least"][str(k)]["chains"] for k in range(1, 6)] == [2, 1, 1, 1, 1]
    assert r["average_length"] == 2.0
    lo, hi = r["average_length_ci95"]
    assert lo < 2.0 < hi
    # chain 1 reached c and failed it; chain 2 failed b at once.
    assert r["per_task"]["c"] == {"success": 0.5, "done": 1, "attempted": 2, "ci95": r["per_task"]["c"]["ci95"]}
    assert r["per_task"]["b"]["attempted"] == 2 and r["per_task"]["b"]["done"] == 1
    assert chain_report([3, 3], tasks[:2])["average_length_ci95"] == [3.0, 3.0]
    with pytest.raises(ValueError, match="0..5"):
        chain_report([6], tasks[:1])


def test_a_report_over_random_streams_pools_the_runs_and_takes_its_interval_over_the_chains():
    tasks = [("a", "b", "c", "d", "e"), ("b", "a", "c", "d", "e")]
    r = chain_report([5, 1, 3, 1], tasks * 2, streams=2)  # chain 0: 5 then 3, chain 1: 1 twice
    assert r["chains"] == 2 and r["runs"] == 4 and r["rng_streams"] == 2
    assert r["average_length"] == 2.5 and r["stream_average_lengths"] == [3.0, 2.0]
    assert r["average_length_ci95"] == list(chain_report([4, 1], tasks)["average_length_ci95"])  # chain means 4, 1
    assert [r["at_least"][str(k)]["chains"] for k in range(1, 6)] == [4, 2, 2, 1, 1]  # runs, not chains
    assert r["per_task"]["a"] == {"success": 0.5, "done": 2, "attempted": 4, "ci95": None}  # chain 1 fails a
    assert "rng_streams" not in chain_report([5, 1], tasks)
    with pytest.raises(ValueError, match="3 runs do not split into 2 streams"):
        chain_report([5, 1, 3], tasks + tasks[:1], streams=2)
    with pytest.raises(ValueError, match="same chains in the same order"):
        chain_report([5, 1, 3, 1], tasks + tasks[::-1], streams=2)


class DrawnReplayPolicy(ReplayPolicy):
    """Replays each chain's expert actions whole, or only its first two subtasks, by a draw of torch's generator at
    each reset: a policy whose chains depend on its random stream."""

    samples_at_run_time = True

    def __init__(self, whole: list[np.ndarray], two: list[np.ndarray]) -> None:
        super().__init__(whole)
        self.whole, self.two = whole, two

    def reset(self) -> None:
        super().reset()
        cut = torch.rand(len(self.whole)) < 0.5
        self.actions = [t if c else w for w, t, c in zip(self.whole, self.two, cut.tolist(), strict=True)]


def test_chains_on_random_streams_repeat_the_same_chains_with_other_draws():
    env_cfg = PlaygroundEnvConfig(task="chain", cameras=[], split="val")
    cases = [chain_case(i, "val") for i in (0, 1)]
    whole = [np.concatenate(c.expert_actions) for c in cases]
    two = [np.concatenate(c.expert_actions[:2]) for c in cases]
    policy = DrawnReplayPolicy(whole, two)
    assert samples_at_run_time(policy) and not samples_at_run_time(ReplayPolicy(whole))
    one = evaluate_chains(_identity_loaded(policy), env_cfg, 2, seed=0, batch_size=2)["chains"]
    out = evaluate_chains(_identity_loaded(policy), env_cfg, 2, seed=0, batch_size=2, rng_streams=3)["chains"]
    assert out["rng_streams"] == 3 and out["chains"] == 2 and len(out["lengths"]) == 6
    assert out["lengths"][:2] == one["lengths"]  # stream 0 is the one-stream run
    want = []  # stream r seeds the policy's draws with seed + r * RNG_STREAM_STRIDE
    for r in range(3):
        torch.manual_seed(r * RNG_STREAM_STRIDE)
        want += [2 if c else 5 for c in (torch.rand(2) < 0.5).tolist()]
    assert out["lengths"] == want and len(set(want)) == 2  # the streams drew differently
    # A policy that draws nothing runs one stream: the others would repeat it.
    fixed = evaluate_chains(_identity_loaded(ReplayPolicy(whole)), env_cfg, 2, seed=0, batch_size=2, rng_streams=3)
    assert fixed["chains"]["lengths"] == [5, 5] and "rng_streams" not in fixed["chains"]
    with pytest.raises(ValueError, match="rng_streams must be >= 1, got 0"):
        evaluate_chains(_identity_loaded(policy), env_cfg, 2, rng_streams=0)


def test_the_policies_say_whether_they_draw_when_they_act(checkpoint_kinds):
    from lerobot_lfp.evaluation.runner import load_policy

    lmp, gcbc = (load_policy(checkpoint_kinds[k], device="cpu").policy for k in ("lmp", "gcbc"))
    assert samples_at_run_time(lmp) and not samples_at_run_time(gcbc)  # lmp draws its plans; gcbc's head is MSE
    lmp.config.plan_sampling = "mean"
    assert not samples_at_run_time(lmp)
    gcbc.config.action_head = "logistic_mixture"  # a mixture head draws its actions (action_sampling="sample")
    assert samples_at_run_time(gcbc)


def test_evaluate_chains_through_lerobots_rollout_measures_the_length():
    env_cfg = PlaygroundEnvConfig(task="chain", cameras=[], split="val")
    full = [np.concatenate(chain_case(i, "val").expert_actions) for i in (0, 1)]
    two = np.concatenate(chain_case(2, "val").expert_actions[:2])
    out = evaluate_chains(_identity_loaded(ReplayPolicy([*full, two])), env_cfg, 3, seed=0, batch_size=3)
    assert out["chains"]["lengths"] == [5, 5, 2]
    assert out["overall"]["avg_sum_reward"] == pytest.approx(4.0)
    with pytest.raises(ValueError, match="env.task=chain"):
        evaluate_chains(_identity_loaded(ReplayPolicy(full)), PlaygroundEnvConfig(task="all", cameras=[]), 1)


def test_a_new_goal_gives_that_row_a_new_chunk_at_once_and_lmp_a_new_plan(checkpoint_kinds):
    from lerobot_lfp.evaluation.runner import load_policy

    for kind in ("gcbc", "lmp"):
        loaded = load_policy(checkpoint_kinds[kind], device="cpu")
        policy, pre = loaded.policy, loaded.preprocessor
        policy.reset()
        env = PlaygroundEnv(task="all", cameras=(), split="val")
        obs, _ = env.reset(seed=0)
        other = env.reset(seed=5)[0]["robot_state"]["goal_state"]

        def batch(goal_rows, obs=obs, pre=pre):
            from lerobot.envs.utils import preprocess_observation

            o = {"agent_pos": np.stack([obs["agent_pos"]] * 2),
                 "robot_state": {"goal_state": np.stack(goal_rows)}}
            b = preprocess_observation(o)
            b["task"] = ["", ""]
            return pre(b)

        goal = obs["robot_state"]["goal_state"]
        for _ in range(3):
            policy.select_action(batch([goal, goal]))
        assert policy._chunk_pos.tolist() == [3, 3]
        plan = policy._plan.clone() if kind == "lmp" else None
        policy.select_action(batch([goal, other]))  # row 1 gets the next goal of a chain
        assert policy._chunk_pos.tolist() == [4, 1]
        if kind == "lmp":
            assert torch.equal(policy._plan[0], plan[0]) and not torch.equal(policy._plan[1], plan[1])
            # From then on each row's plan is re-drawn exactly when its chunk restarts (row 0 at step 16, row 1 at
            # 19), not on the episode's clock: a plan drawn at the state its chunk starts from.
            restarts, redraws = [], []
            for _ in range(30):
                plan = policy._plan.clone()
                policy.select_action(batch([goal, other]))
                restarts.append((policy._chunk_pos == 1).tolist())
                redraws.append((policy._plan != plan).any(dim=-1).tolist())
            assert redraws == restarts
            assert [i + 4 for i, r in enumerate(restarts) if r[0]] == [16, 32]
            assert [i + 4 for i, r in enumerate(restarts) if r[1]] == [19]
        env.close()


@pytest.fixture(scope="module")
def checkpoint_kinds(play_root, tmp_path_factory):
    """Untrained gcbc and lmp checkpoints (random weights + processors) on state-only play."""
    base = tmp_path_factory.mktemp("chain_ckpt")
    torch.manual_seed(0)
    return {kind: save_untrained_policy(kind, play_root, "t/play", base / kind, device="cpu", image_keys=[],
                                        policy_mlp_dims=(32, 32), state_hidden_dims=(32,))
            for kind in ("gcbc", "lmp")}

def test_lerobot_lfp_eval_chains_and_stock_lerobot_eval_on_the_chain_env(checkpoint_kinds, tmp_path, bin_dir,
                                                                          subprocess_env):
    common = [f"--policy.path={checkpoint_kinds['gcbc']}", "--env.type=playground", "--env.cameras=[]",
              "--env.split=val", "--env.episode_length=20", "--eval.batch_size=2", "--policy.device=cpu"]
    out = tmp_path / "lfp"
    proc = subprocess.run([str(bin_dir / "lerobot-lfp"), "eval", *common, "--eval.n_episodes=2", "--chains=2",
                           f"--output_dir={out}", f"--rerun={tmp_path / 'chain.rrd'}"], capture_output=True,
                          text=True, env=subprocess_env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = json.loads((out / "eval_info.json").read_text())["chains"]
    assert report["chains"] == 2 and len(report["lengths"]) == 2
    assert "Average length" in (out / "eval_chains.md").read_text()
    assert list((out / "videos").rglob("*.mp4")) and (tmp_path / "chain.rrd").stat().st_size > 0
    stock = tmp_path / "stock"
    proc = subprocess.run([str(bin_dir / "lerobot-eval"), *common, "--env.task=chain", "--eval.n_episodes=2",
                           f"--output_dir={stock}"], capture_output=True, text=True, env=subprocess_env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    overall = json.loads((stock / "eval_info.json").read_text())["overall"]
    assert overall["n_episodes"] == 2 and "avg_sum_reward" in overall
