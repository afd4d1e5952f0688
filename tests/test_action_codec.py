"""Relative actions: quaternion helpers against scipy, encode/decode round trips, bad input."""

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from lerobot_lfp.envs.scene import top_down_quat
from lerobot_lfp.policies.common.action_codec import ActionCodec, quat_mul, quat_to_rotvec, rotvec_to_quat


def _wxyz(r: Rotation) -> np.ndarray:
    return r.as_quat()[..., [3, 0, 1, 2]]


def test_quaternion_helpers_match_scipy():
    rng = np.random.default_rng(0)
    a, b = Rotation.random(50, random_state=1), Rotation.random(50, random_state=2)
    got = quat_mul(torch.tensor(_wxyz(a)), torch.tensor(_wxyz(b))).numpy()
    want = _wxyz(a * b)
    assert np.allclose(np.abs((got * want).sum(-1)), 1.0, atol=1e-9)  # same rotation (q or -q)
    rv = rng.normal(size=(50, 3)) * rng.uniform(0, 1, (50, 1))
    np.testing.assert_allclose(quat_to_rotvec(torch.tensor(_wxyz(Rotation.from_rotvec(rv)))).numpy(), rv, atol=1e-9)
    q = rotvec_to_quat(torch.tensor(rv)).numpy()
    assert np.allclose(np.abs((q * _wxyz(Rotation.from_rotvec(rv))).sum(-1)), 1.0, atol=1e-9)
    np.testing.assert_allclose(quat_to_rotvec(torch.tensor([[1.0, 0.0, 0.0, 0.0]])).numpy(), 0.0)


def _poses_and_actions(n: int, seed: int = 0):
    """Current end-effector poses and commands within the controller's per-step reach, as in play."""
    rng = np.random.default_rng(seed)
    yaw = rng.uniform(-1.5, 3.0, n)
    pos = rng.uniform([0.2, -0.4, 0.0], [0.7, 0.4, 0.4], (n, 3))
    ee = np.concatenate([pos, np.stack([top_down_quat(y) for y in yaw])], 1)
    target_yaw = yaw + rng.uniform(-0.3, 0.3, n)
    action = np.concatenate([pos + rng.uniform(-0.045, 0.045, (n, 3)), np.stack([top_down_quat(y) for y in target_yaw]),
                             rng.integers(0, 2, (n, 1))], 1)
    return torch.tensor(ee, dtype=torch.float64), torch.tensor(action, dtype=torch.float64)


@pytest.mark.parametrize("binary", [True, False])
def test_relative_round_trip_gives_the_same_command(binary):
    ee, action = _poses_and_actions(200)
    codec = ActionCodec("relative", binary, 0.05, 0.35, 8)
    continuous, gripper = codec.encode(action, ee)
    assert continuous.shape == (200, 6 if binary else 7) and continuous.abs().max() <= 1.0
    logit = None if gripper is None else gripper[:, None] * 2 - 1  # a confident, correct gripper head
    back = codec.decode(continuous, logit, ee)
    np.testing.assert_allclose(back[:, :3], action[:, :3], atol=1e-9)
    assert np.allclose(np.abs((back[:, 3:7] * action[:, 3:7]).sum(-1)), 1.0, atol=1e-9)
    np.testing.assert_allclose(back[:, 7], action[:, 7], atol=1e-9)


def test_relative_targets_are_offsets_and_the_zero_prediction_holds_still():
    ee, action = _poses_and_actions(20, seed=3)
    codec = ActionCodec("relative", True, 0.05, 0.35, 8)
    continuous, _ = codec.encode(action, ee)
    np.testing.assert_allclose(continuous[:, :3] * 0.05, action[:, :3] - ee[:, :3], atol=1e-9)
    still = codec.decode(torch.zeros(20, 6, dtype=torch.float64), -torch.ones(20, 1, dtype=torch.float64), ee)
    np.testing.assert_allclose(still[:, :7], ee, atol=1e-9)
    assert (still[:, 7] == 0).all()


def test_far_commands_are_clamped_to_the_controllers_reach():
    ee, action = _poses_and_actions(5)
    action[:, 0] += 0.5  # 50 cm away: the controller moves 5 cm a step anyway
    continuous, _ = ActionCodec("relative", True, 0.05, 0.35, 8).encode(action, ee)
    assert (continuous[:, 0] == 1.0).all()


def test_absolute_codec_with_binary_gripper_keeps_the_normalised_pose():
    action = torch.rand(4, 8) * 2 - 1
    codec = ActionCodec("absolute", True, 0.05, 0.35, 8)
    continuous, gripper = codec.encode(action, None)
    assert torch.equal(continuous, action[:, :7]) and torch.equal(gripper, (action[:, 7] > 0).float())
    out = codec.decode(continuous, torch.tensor([[2.0], [-1.0], [0.5], [-3.0]]), None)
    assert out[:, 7].tolist() == [1.0, -1.0, 1.0, -1.0]  # min-max normalised open / closed


def test_bad_codec_input_is_named():
    with pytest.raises(ValueError, match="action_space 'delta' is not"):
        ActionCodec("delta", True, 0.05, 0.35, 8)
    with pytest.raises(ValueError, match="the dataset's action has 6 dims"):
        ActionCodec("relative", True, 0.05, 0.35, 6)
    with pytest.raises(ValueError, match="raw end-effector pose"):
        ActionCodec("relative", True, 0.05, 0.35, 8).encode(torch.zeros(2, 8), None)
