"""The training side of scene goals (`docs/scene-goals.md`): delayed hindsight goals from the sampler, the goal's
hand entries swapped while training, and the lights' change in the goal - state input, on real play."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import lerobot_lfp

lerobot_lfp.register()

from lerobot.configs.policies import PreTrainedConfig  # noqa: E402
from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: E402
from lerobot.policies.factory import make_policy, make_pre_post_processors  # noqa: E402

from lerobot_lfp.data.scene_changes import object_thresholds, still_frames  # noqa: E402
from lerobot_lfp.data.windows import InMemoryWindows  # noqa: E402
from lerobot_lfp.envs.scene import STATE_INDEX, STATE_NAMES  # noqa: E402

STATE_KEY = "observation.state"
COLUMNS, THRESHOLDS = object_thresholds(STATE_NAMES)
SMALL = dict(device="cpu", policy_mlp_dims=[32, 32])


def stream(n: int = 300) -> np.ndarray:
    """A still scene in which the block slides over frames 50..69 and the red light toggles at frame 150."""
    s = np.zeros((n, len(STATE_NAMES)), dtype=np.float32)
    s[:, STATE_INDEX["block_qw"]] = 1.0
    s[50:70, STATE_INDEX["block_x"]] = np.linspace(0.0025, 0.05, 20)
    s[70:, STATE_INDEX["block_x"]] = 0.05
    s[150:, STATE_INDEX["light_red"]] = 1.0
    s[:, 0] = np.linspace(0.2, 0.6, n)  # the hand moves all the time: not a change of the scene
    return s


def test_still_frames_count_the_frames_before_the_next_object_motion():
    still = still_frames(stream(), [0], [300], COLUMNS, THRESHOLDS)
    assert still[0] == 49 and still[48] == 1 and still[49] == 0 and still[68] == 0  # the slide: 49 -> 50 .. 68 -> 69
    assert still[69] == 149 - 69 and still[149] == 0  # the toggle: frame 149 -> 150
    assert still[150] == 149 and still[299] == 0  # to the episode's last frame
    two = still_frames(np.concatenate([stream(), stream()]), [0, 300], [300, 600], COLUMNS, THRESHOLDS)
    assert np.array_equal(two[:300], still) and np.array_equal(two[300:], still)


@pytest.fixture(scope="module")
def play_root(tmp_path_factory):
    from lerobot_lfp.data.collect import collect, play_specs

    root = tmp_path_factory.mktemp("scene_goals") / "play"
    collect(play_specs(0.5, seed=1, episode_minutes=0.25, cameras=(), image_size=32), root, "t/play", workers=1,
            progress=False)
    return root


def test_delayed_goals_show_the_windows_scene_with_the_hand_moved_on(play_root):
    """goal_delay_frames: the window's last step (padding) holds a frame up to that many after its end, in the same
    episode, with no object moved in between; the other steps are the window's own; share 0 leaves every goal at the
    window's end; both draws (hashed items and a generator's batch) do it."""
    ds = InMemoryWindows.from_lerobot("t/play", play_root, kappa_low=17, kappa_high=64, window_frames=65, seed=2,
                                      window_sampling="scene_change", goal_delay_frames=60)
    plain = InMemoryWindows.from_lerobot("t/play", play_root, kappa_low=17, kappa_high=64, window_frames=65, seed=2,
                                         window_sampling="scene_change")
    state = ds.state.numpy()
    still = still_frames(state, ds.episode_from.numpy(), ds.episode_to.numpy(), COLUMNS, THRESHOLDS)
    for batch, same in ((ds.get_batch(np.arange(len(ds))), plain.get_batch(np.arange(len(ds)))),
                        (ds.sample_batch(2000, torch.Generator().manual_seed(0)), None)):
        kappa, first, delay = batch["window_length"], batch["index"], batch["goal_delay"]
        end = first + kappa - 1
        assert (delay >= 0).all() and (delay <= 60).all() and (delay <= torch.from_numpy(still)[end]).all()
        assert (delay > 0).float().mean() > 0.3  # play pauses and wanders between changes
        torch.testing.assert_close(batch[STATE_KEY][:, -1], ds.state[end + delay])
        torch.testing.assert_close(batch[STATE_KEY][:, -2], ds.state[end])  # padding repeats the window's end
        scene = COLUMNS[:7]  # the block: unchanged between the window's end and its goal
        np.testing.assert_allclose(state[(end + delay).numpy()][:, scene], state[end.numpy()][:, scene], atol=0.02)
        moved = (batch[STATE_KEY][:, -1, :3] - batch[STATE_KEY][:, -2, :3]).norm(dim=-1)
        assert float(moved[delay > 10].mean()) > 0.01  # the hand has moved on by then
        if same is not None:  # the same windows as without delays, only the goal differs
            torch.testing.assert_close(batch[STATE_KEY][:, :-1], same[STATE_KEY][:, :-1])
    item = ds[7]
    torch.testing.assert_close(item[STATE_KEY], ds.get_batch([7])[STATE_KEY][0])
    none = InMemoryWindows.from_lerobot("t/play", play_root, kappa_low=17, kappa_high=64, window_frames=65,
                                        goal_delay_frames=60, goal_delay_share=0.0)
    assert (none.get_batch(np.arange(len(none)))["goal_delay"] == 0).all()
    with pytest.raises(ValueError, match="must be padding"):
        InMemoryWindows.from_lerobot("t/play", play_root, kappa_low=17, kappa_high=64, goal_delay_frames=60)
    with pytest.raises(ValueError, match="goal_delay_share must be in"):
        InMemoryWindows.from_lerobot("t/play", play_root, kappa_low=17, kappa_high=64, window_frames=65,
                                     goal_delay_frames=60, goal_delay_share=2.0)


def _policy(play_root, kind: str = "lmp", **fields):
    cfg = PreTrainedConfig.get_choice_class(kind)(**{**SMALL, "kappa_high": 64, **fields})
    ds = LeRobotDataset("t/play", root=play_root)
    return make_policy(cfg, ds_meta=ds.meta), ds


def _batch(policy, ds, play_root, n: int = 64, **window_fields):
    windows = InMemoryWindows.from_lerobot("t/play", play_root, kappa_low=17, kappa_high=64, window_frames=65,
                                           seed=3, window_sampling="scene_change", **window_fields)
    pre, _ = make_pre_post_processors(policy.config, dataset_stats=ds.meta.stats)
    raw = windows.get_batch(np.arange(n))
    return {**pre(raw), **({"goal_delay": raw["goal_delay"]} if "goal_delay" in raw else {})}


@pytest.mark.parametrize("kind", ["gcbc", "lmp"])
def test_the_policy_reads_a_delayed_goal_from_the_windows_last_step(kind, play_root):
    """With goal_delay_frames the goal is the window's last (padded) step; without, frame kappa - 1, so the same
    batch scores differently under the two once goals are delayed, and alike when none is."""
    torch.manual_seed(0)
    reading, ds = _policy(play_root, kind, goal_delay_frames=60)
    plain, _ = _policy(play_root, kind)
    plain.load_state_dict(reading.state_dict())
    reading.eval()
    plain.eval()
    delayed = _batch(reading, ds, play_root, goal_delay_frames=60)
    undelayed = _batch(reading, ds, play_root)
    torch.testing.assert_close(reading.window_outputs(undelayed, plan="proposal")["action_loss"],
                               plain.window_outputs(undelayed, plan="proposal")["action_loss"])
    moved = delayed["goal_delay"] > 0
    a = reading.window_outputs(delayed, plan="proposal")["action_loss"]
    b = plain.window_outputs(delayed, plan="proposal")["action_loss"]
    assert not torch.allclose(a[moved], b[moved]) and torch.allclose(a[~moved], b[~moved])


def test_goal_hand_swap_replaces_the_goals_hand_while_training_only(play_root):
    """goal_hand_swap_share=1: the goal's hand parts are another window's, so moving this goal's hand changes
    nothing in training, while the block still does; in eval mode the hand is the goal's own."""
    torch.manual_seed(0)
    policy, ds = _policy(play_root, "gcbc", goal_hand_swap_share=1.0)
    assert policy.goal_hand.sum() == sum(n.startswith(("ee_", "gripper_width", "joint")) for n in STATE_NAMES)
    batch = _batch(policy, ds, play_root, n=16)
    kappa = (~batch["action_is_pad"]).sum(1)
    hand = [STATE_INDEX[n] for n in ("ee_x", "ee_z", "gripper_width", "joint3_pos")]

    def loss(index, training: bool):
        b = {k: v.clone() if isinstance(v, torch.Tensor) else v for k, v in batch.items()}
        if index is not None:
            cols = torch.tensor(index)[None, :]
            b[STATE_KEY][torch.arange(16)[:, None], (kappa - 1)[:, None], cols] += 2.0
            b[STATE_KEY][:, -1:, :][:, 0, index] += 2.0
        policy.train(training)
        torch.manual_seed(5)
        return policy.window_outputs(b)["action_loss"]

    torch.testing.assert_close(loss(hand, True), loss(None, True))
    assert not torch.allclose(loss([STATE_INDEX["block_x"]], True), loss(None, True))
    assert not torch.allclose(loss(hand, False), loss(None, False))
    with pytest.raises(ValueError, match="goal_hand_swap_share must be in"):
        _policy(play_root, "gcbc", goal_hand_swap_share=1.5)
    with pytest.raises(ValueError, match=r"goal_hand_names \['wrist_'\] match none"):
        _policy(play_root, "gcbc", goal_hand_swap_share=0.5, goal_hand_names=["wrist_"])


def test_goal_lights_change_gives_a_toggle_as_one_unit_and_shows_the_lights(play_root):
    """goal_lights="change": the lights are no longer hidden (goal_ignore's default is empty) and their goal - state
    entries are the toggle's sign; "shown" shows them standardised; bad settings are refused."""
    torch.manual_seed(0)
    policy, ds = _policy(play_root, "lmp", goal_lights="change")
    assert policy.config.goal_ignore == [] and policy.goal_keep is None
    batch = _batch(policy, ds, play_root, n=8)
    policy.train()
    policy.window_outputs(batch)  # fits difference_scale
    red = STATE_INDEX["light_red"]
    difference = torch.zeros(2, len(STATE_NAMES))
    difference[0, red], difference[1, red] = 2.3, -2.3  # a toggle on and off in normalised units
    out = policy._difference(difference)
    assert out[0, red] == 1.0 and out[1, red] == -1.0 and out[:, STATE_INDEX["block_x"]].abs().sum() == 0
    shown, _ = _policy(play_root, "lmp", goal_lights="shown")
    assert shown.config.goal_ignore == [] and shown.light_change is None
    assert _policy(play_root, "lmp")[0].config.goal_ignore == ["light_"]
    with pytest.raises(ValueError, match="goal_lights 'bright' is not one of"):
        _policy(play_root, "lmp", goal_lights="bright")
    with pytest.raises(ValueError, match="hides them"):
        _policy(play_root, "lmp", goal_lights="change", goal_ignore=["light_"])
    with pytest.raises(ValueError, match="which mtbc has not"):
        _policy(play_root, "mtbc", goal_lights="shown", goal_ignore=[])


def test_compound_windows_reach_to_the_second_scene_change(play_root):
    """changes=2: the horizon runs to the end of the change after the first one (the stream's slide ends at 69, its
    toggle at 150); compound_window_share of the windows reach there, so they are longer; bad settings are refused."""
    from lerobot_lfp.data.scene_changes import scene_change_horizons

    h2 = scene_change_horizons(stream(), [0], [300], COLUMNS, THRESHOLDS, low=16, cap=200, changes=2)
    assert h2[0] == 150 and h2[54] == 200  # from 54 the first change is the toggle, and no second follows it
    with pytest.raises(ValueError, match="changes must be >= 1"):
        scene_change_horizons(stream(), [0], [300], COLUMNS, THRESHOLDS, low=16, cap=200, changes=0)
    kw = dict(kappa_low=17, kappa_high=200, seed=4, window_sampling="scene_change")
    single = InMemoryWindows.from_lerobot("t/play", play_root, **kw)
    double = InMemoryWindows.from_lerobot("t/play", play_root, compound_window_share=1.0, **kw)
    g = torch.Generator
    assert (double.sample_batch(3000, g().manual_seed(0))["window_length"].float().mean()
            > single.sample_batch(3000, g().manual_seed(0))["window_length"].float().mean() + 10)
    with pytest.raises(ValueError, match="not 'scene_change'"):
        InMemoryWindows.from_lerobot("t/play", play_root, kappa_low=17, kappa_high=200, compound_window_share=0.5)
    with pytest.raises(ValueError, match="compound_window_share must be in"):
        _policy(play_root, "lmp", compound_window_share=2.0)
