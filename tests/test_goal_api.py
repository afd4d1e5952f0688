"""The goal API (`lerobot_lfp.goals`): a checkpoint driven toward a goal observation on the real playground, through
GoalPolicy and through LeRobot's own `predict_action` with the goal carried by the checkpoint's preprocessor; a pixel
policy from goal images alone; one-line errors for goals and checkpoints that do not fit."""

import numpy as np
import pytest
import torch

import lerobot_lfp

lerobot_lfp.register()

from lerobot.configs.policies import PreTrainedConfig  # noqa: E402
from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata  # noqa: E402
from lerobot.policies.factory import make_policy, make_pre_post_processors  # noqa: E402

try:  # LeRobot 0.4.4
    from lerobot.utils.control_utils import predict_action  # noqa: E402
except ModuleNotFoundError:  # LeRobot 0.6 moved it
    from lerobot.common.control_utils import predict_action  # noqa: E402

from lerobot_lfp.data.collect import collect, play_specs  # noqa: E402
from lerobot_lfp.data.windows import InMemoryWindows  # noqa: E402
from lerobot_lfp.envs.playground_env import PlaygroundEnv  # noqa: E402
from lerobot_lfp.envs.scene import STATE_DIM  # noqa: E402
from lerobot_lfp.goals import (  # noqa: E402
    GoalPolicy,
    check_dataset_features,
    goal_from_dataset,
    goal_step_of,
    load_goal_frame,
    save_goal_frame,
)
from lerobot_lfp.goals import main as goals_main  # noqa: E402
from lerobot_lfp.policies.common.processor_lfp import ROBOT_STATE, GoalObservationStep  # noqa: E402
from lerobot_lfp.vision.embedding_cache import load_or_build_embeddings  # noqa: E402
from lerobot_lfp.vision.encoder import EncoderSpec, load_encoder, save_encoder  # noqa: E402
from lerobot_lfp.vision.play_frames import load_play_frames  # noqa: E402
from lerobot_lfp.vision.train_encoder import train_encoder  # noqa: E402

REPO = "t/goalplay"
CAMERA = "observation.images.static"
SMALL = dict(
    state_hidden_dims=[32],
    policy_mlp_dims=[64, 64],
    device="cpu",
    window_sampling="uniform",
    short_window_share=0.0,
    kappa_low=8,
    kappa_high=24,
    min_goal_offset=4,
)


@pytest.fixture(scope="module")
def play_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("goalplay") / "play"
    collect(
        play_specs(0.5, seed=4, episode_minutes=0.25, cameras=("static",), image_size=32),
        root,
        REPO,
        workers=1,
        progress=False,
    )
    return root


def _train_and_save(config, root, out, frame_arrays=None, steps=3):
    """`steps` optimizer steps on hindsight windows, then the checkpoint folder lerobot-train would write."""
    meta = LeRobotDatasetMetadata(REPO, root=root)
    policy = make_policy(config, ds_meta=meta)
    pre, post = make_pre_post_processors(policy.config, dataset_stats=meta.stats)
    windows = InMemoryWindows.from_lerobot(
        REPO,
        root,
        image_keys=[],
        kappa_low=policy.config.kappa_low,
        kappa_high=policy.config.kappa_high,
        window_frames=policy.config.window_frames,
        frame_arrays=frame_arrays,
    )
    optimizer = torch.optim.Adam(policy.get_optim_params(), lr=1e-3)
    policy.train()
    for step in range(steps):
        loss, _ = policy.forward(pre(windows.get_batch(range(step * 8, step * 8 + 8))))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    for thing in (policy, pre, post):
        thing.save_pretrained(out)
    return out


@pytest.fixture(scope="module")
def state_checkpoint(play_root, tmp_path_factory):
    config = PreTrainedConfig.get_choice_class("gcbc")(**SMALL, image_keys=[])
    return _train_and_save(config, play_root, tmp_path_factory.mktemp("goalckpt") / "gcbc")


@pytest.fixture(scope="module")
def pixel_checkpoint(play_root, tmp_path_factory):
    frames = load_play_frames(play_root, [CAMERA], repo_id=REPO)
    encoder = train_encoder(
        frames,
        EncoderSpec(cameras=[CAMERA], image_size=32, embedding_dim=8),
        "action",
        steps=3,
        batch=8,
        log=lambda _: None,
    )
    encoder_dir = save_encoder(encoder, tmp_path_factory.mktemp("goalenc") / "encoder")
    config = PreTrainedConfig.get_choice_class("lmp")(  # the plan's mean: a drawn plan makes any two actions differ
        **SMALL, vision_encoder_path=str(encoder_dir), plan_sampling="mean"
    )
    meta = LeRobotDatasetMetadata(REPO, root=play_root)
    embeddings = load_or_build_embeddings(play_root, meta, load_encoder(encoder_dir))
    return _train_and_save(config, play_root, tmp_path_factory.mktemp("goalckpt") / "lmp_pixels", embeddings)


def _env_path_action(loaded: GoalPolicy, state: np.ndarray, goal_state: np.ndarray) -> np.ndarray:
    """The action for a goal as the playground env hands it over (`observation.robot_state["goal_state"]`)."""
    loaded.policy.reset()
    batch = loaded.preprocessor(
        {
            "observation.state": torch.as_tensor(state)[None],
            ROBOT_STATE: {"goal_state": torch.as_tensor(goal_state)[None]},
        }
    )
    with torch.no_grad():
        return loaded.postprocessor(loaded.policy.select_action(batch))[0].numpy()


def test_goal_policy_drives_the_playground_like_the_envs_own_goal(state_checkpoint):
    policy = GoalPolicy.from_pretrained(state_checkpoint)
    env = PlaygroundEnv(task="open_drawer", cameras=[], image_size=32)
    obs, _ = env.reset(seed=0)
    goal = {"observation.state": obs["robot_state"]["goal_state"]}
    policy.reset(goal=goal)
    first = policy.step({"observation.state": obs["agent_pos"]})
    np.testing.assert_allclose(
        first, _env_path_action(policy, obs["agent_pos"], goal["observation.state"]), rtol=1e-5, atol=1e-6
    )
    policy.reset(goal=goal)
    for _ in range(5):
        action = policy.step({"observation.state": obs["agent_pos"]})
        assert action.shape == (8,) and np.isfinite(action).all()
        obs, *_ = env.step(action)
    env.close()
    start = {"observation.state": obs["agent_pos"]}
    policy.reset(goal={"observation.state": obs["agent_pos"] + 0.5})
    assert not np.allclose(policy.step(start), first)  # the goal reaches the policy


def test_lerobot_predict_action_runs_toward_a_goal_carried_by_the_checkpoint(state_checkpoint, play_root, tmp_path):
    goal = goal_from_dataset(REPO, root=play_root, episode=1, frame=-1, keys=["observation.state"])
    meta = LeRobotDatasetMetadata(REPO, root=play_root)
    goal_file = save_goal_frame(goal, tmp_path / "goal.safetensors")
    loaded = GoalPolicy.from_pretrained(state_checkpoint, dataset_features=meta.features)
    loaded.reset(goal=load_goal_frame(goal_file))
    state = np.asarray(goal["observation.state"]) * 0.9
    expected = loaded.step({"observation.state": state})
    saved = loaded.save(tmp_path / "with_goal")

    # What lerobot-record does with --policy.path=<saved>: its dataset's features only, no goal keys.
    config = PreTrainedConfig.from_pretrained(saved)
    config.pretrained_path = str(saved)
    policy = make_policy(config, ds_meta=meta)
    pre, post = make_pre_post_processors(policy_cfg=config, pretrained_path=str(saved))
    policy.reset()
    pre.reset()  # the record loop resets the processors every episode: the goal stays
    action = predict_action(
        {"observation.state": state.astype(np.float32)},
        policy,
        torch.device("cpu"),
        pre,
        post,
        use_amp=False,
        task="play",
        robot_type="",
    )
    np.testing.assert_allclose(action[0].numpy(), expected, rtol=1e-5, atol=1e-6)


def test_a_pixel_policy_takes_its_goal_from_images_alone(pixel_checkpoint, play_root):
    policy = GoalPolicy.from_pretrained(pixel_checkpoint)
    assert policy.config.uses_vision
    current = goal_from_dataset(REPO, root=play_root, episode=0, frame=3)
    robot_image = (current[CAMERA].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)  # (H, W, 3) uint8
    observation = {"observation.state": current["observation.state"], CAMERA: robot_image}
    actions = []
    for frame in (-1, 5):
        goal = goal_from_dataset(REPO, root=play_root, episode=1, frame=frame, keys=[CAMERA])
        policy.reset(goal=goal)
        actions.append(policy.step(observation))
        assert actions[-1].shape == (8,) and np.isfinite(actions[-1]).all()
    assert not np.allclose(actions[0], actions[1])  # the goal image reaches the policy
    with pytest.raises(ValueError, match=r"the goal lacks \['observation.images.static'\]: a pixel policy"):
        policy.set_goal({"observation.state": current["observation.state"]})
    with pytest.raises(
        ValueError,
        match=r"goal observation.images.static has shape \(3, 64, 64\); this policy's "
        r"camera gives \(3, 32, 32\)",
    ):
        policy.set_goal({CAMERA: torch.zeros(3, 64, 64)})
    with pytest.raises(ValueError, match=r"goal keys \['observation.images.gripper'\] are not observations"):
        policy.set_goal({"observation.images.gripper": torch.zeros(3, 32, 32)})


def test_bad_goals_and_foreign_checkpoints_get_one_line(state_checkpoint, play_root):
    policy = GoalPolicy.from_pretrained(state_checkpoint)
    with pytest.raises(ValueError, match="no goal set"):
        policy.step({"observation.state": np.zeros(STATE_DIM, np.float32)})
    with pytest.raises(
        ValueError,
        match=rf"goal observation.state has shape \(5,\); this policy was trained on "
        rf"\({STATE_DIM},\)",
    ):
        policy.set_goal({"observation.state": np.zeros(5)})
    with pytest.raises(ValueError, match=r"the goal lacks \['observation.state'\]: this gcbc reads its goal from"):
        policy.set_goal({})
    policy.set_goal({"observation.state": np.zeros(STATE_DIM)})
    with pytest.raises(ValueError, match=r"the observation lacks \['observation.state'\]"):
        policy.step({"state": np.zeros(STATE_DIM)})
    features = dict(LeRobotDatasetMetadata(REPO, root=play_root).features)
    features["observation.state"] = {**features["observation.state"], "shape": (5,)}
    features["action"] = {**features["action"], "shape": (2,)}
    with pytest.raises(ValueError, match=rf"trained on features .*\({STATE_DIM},\).*the dataset gives .*\(5,\)"):
        check_dataset_features(policy.config, features)
    with pytest.raises(ValueError, match="the dataset gives"):
        GoalPolicy.from_pretrained(state_checkpoint, dataset_features=features)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        GoalPolicy.from_pretrained(play_root / "no_such_run")


def test_the_goal_command_writes_a_checkpoint_that_carries_a_dataset_frame(state_checkpoint, play_root, tmp_path):
    out = goals_main(
        [
            "--policy",
            str(state_checkpoint),
            "--out",
            str(tmp_path / "with_goal"),
            "--dataset",
            REPO,
            "--root",
            str(play_root),
            "--episode",
            "1",
            "--frame",
            "-1",
        ]
    )
    config = PreTrainedConfig.from_pretrained(out)
    pre, _ = make_pre_post_processors(policy_cfg=config, pretrained_path=str(out))
    carried = goal_step_of(pre).goal
    frame = goal_from_dataset(REPO, root=play_root, episode=1, frame=-1)
    assert sorted(carried) == ["observation.state"]  # the camera this state policy does not read is left out
    torch.testing.assert_close(carried["observation.state"], frame["observation.state"])


def test_lerobot_predict_action_drives_a_pixel_policy_toward_a_saved_goal_image(pixel_checkpoint, play_root, tmp_path):
    loaded = GoalPolicy.from_pretrained(pixel_checkpoint)
    loaded.reset(goal=goal_from_dataset(REPO, root=play_root, episode=1, frame=-1, keys=[CAMERA]))
    current = goal_from_dataset(REPO, root=play_root, episode=0, frame=3)
    state = current["observation.state"].numpy()
    image = (current[CAMERA].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)  # as a robot's camera gives it
    expected = loaded.step({"observation.state": state, CAMERA: image})
    saved = loaded.save(tmp_path / "with_goal")
    config = PreTrainedConfig.from_pretrained(saved)
    config.pretrained_path = str(saved)
    policy = make_policy(config, ds_meta=LeRobotDatasetMetadata(REPO, root=play_root))
    pre, post = make_pre_post_processors(policy_cfg=config, pretrained_path=str(saved))
    policy.reset()
    action = predict_action(
        {"observation.state": state, CAMERA: image},
        policy,
        torch.device("cpu"),
        pre,
        post,
        use_amp=False,
        task="play",
        robot_type="",
    )
    np.testing.assert_allclose(action[0].numpy(), expected, rtol=1e-5, atol=1e-6)


def test_the_goal_step_fills_a_batch_and_leaves_an_observations_own_goal_alone():
    step = GoalObservationStep()
    step.set_goal({"observation.state": torch.ones(3), CAMERA: torch.full((3, 4, 4), 0.5)})
    filled = step.observation({"observation.state": torch.zeros(2, 3), CAMERA: torch.zeros(2, 3, 4, 4)})
    assert torch.equal(filled[ROBOT_STATE]["goal_state"], torch.ones(2, 3))
    assert torch.equal(filled["observation.images.goal_static"], torch.full((2, 3, 4, 4), 0.5))
    own = {"observation.state": torch.zeros(2, 3), ROBOT_STATE: {"goal_state": torch.full((2, 3), 5.0)}}
    assert torch.equal(step.observation(own)[ROBOT_STATE]["goal_state"], torch.full((2, 3), 5.0))
    step.reset()  # LeRobot's record loop resets every episode: the goal stays
    assert torch.equal(
        step.observation({"observation.state": torch.zeros(1, 3)})[ROBOT_STATE]["goal_state"], torch.ones(1, 3)
    )
