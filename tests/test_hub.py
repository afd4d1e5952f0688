"""`lerobot-lfp hub push / pull` against a local fake Hub (tests/fake_hub.py): lossless round trips of a play
dataset, a demo dataset with video and a policy; `lerobot-train` and `lerobot-eval` reading what was pushed;
interrupted transfers (SIGKILL mid-request) that a rerun completes; clear errors."""

import json
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import torch

import lerobot_lfp

lerobot_lfp.register()

from conftest import eval_videos  # noqa: E402
from fake_hub import FakeHub  # noqa: E402
from lerobot.configs.policies import PreTrainedConfig  # noqa: E402
from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: E402
from lerobot.policies.factory import make_policy, make_pre_post_processors  # noqa: E402

from lerobot_lfp.cli import main as cli_main  # noqa: E402
from lerobot_lfp.data.collect import collect, demo_specs  # noqa: E402

TINY = dict(state_hidden_dims=[32], state_embedding_dim=16, rnn_hidden_dim=32, rnn_layers=1, num_mixtures=3,
            device="cpu")
CARD = {"kind": "play", "seed": 1, "command": "test", "description": "Test play."}


@pytest.fixture(scope="module")
def data(tmp_path_factory, small_play):
    """The shared half minute of play (copied: these tests write caches into it) with a card, two camera demos, an
    untrained gcbc and an eval_info.json for its card."""
    from lerobot_lfp.data.cards import write_dataset_card

    base = tmp_path_factory.mktemp("hub")
    shutil.copytree(small_play, base / "play")
    ds = LeRobotDataset("t/play", root=base / "play")
    write_dataset_card(base / "play", "t/play", {**CARD, "episodes": ds.num_episodes, "frames": ds.num_frames,
                                                 "cameras": [], "image_size": 32})
    collect(demo_specs(["push_red_button"], 2, seed=0, cameras=("static",), image_size=32), base / "demos",
            "t/demos", workers=1, progress=False, card={**CARD, "kind": "demos", "description": "Test demos."})
    cfg = PreTrainedConfig.get_choice_class("gcbc")(**TINY)
    ds = LeRobotDataset("t/play", root=base / "play")
    policy = make_policy(cfg, ds_meta=ds.meta)
    pre, post = make_pre_post_processors(policy.config, dataset_stats=ds.meta.stats)
    for thing in (policy, pre, post):
        thing.save_pretrained(base / "policy")
    (base / "eval_info.json").write_text(json.dumps(
        {"overall": {"pc_success": 37.5, "n_episodes": 8}, "per_group": {"push_red_button": {"pc_success": 50.0,
                                                                                            "n_episodes": 4}}}))
    return base


@pytest.fixture(scope="module")
def hub():
    with FakeHub(tokens=("fake",)) as h:
        yield h


def _env(hub, home: Path, token: str | None = "fake") -> dict:
    env = dict(os.environ)
    # HF_HUB_DISABLE_XET: huggingface-hub 1.x uploads through Xet whenever hf_xet is installed (as lerobot 0.6
    # brings it), whatever the repo says; the fake Hub speaks LFS only (0.35 asks the repo and uses LFS there).
    env.update(HF_ENDPOINT=hub.endpoint, HF_HUB_OFFLINE="0", HF_HOME=str(home), HF_HUB_DISABLE_PROGRESS_BARS="1",
               HF_LEROBOT_HOME=str(home / "lerobot"), MUJOCO_GL="egl", HF_HUB_DISABLE_XET="1")
    env.pop("HF_TOKEN", None)
    if token:
        env["HF_TOKEN"] = token
    env["PYTHONPATH"] = str(Path(__file__).resolve().parents[1])
    return env


def _cli(bin_dir, *args) -> list[str]:
    return [str(bin_dir / "python"), "-m", "lerobot_lfp.cli", *args]


def _run(cmd, env, ok=True):
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    if ok:
        assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def _tree(root: Path) -> dict[str, bytes]:
    """Every file under root except huggingface_hub's download bookkeeping, the repo's .gitattributes and an
    older version's derived cache."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and not {".cache", ".lfp_cache"} & set(p.parts) and p.name != ".gitattributes"}


def _assert_same_dataset(a: Path, b: Path) -> None:
    assert _tree(a) == _tree(b)
    da = LeRobotDataset("x/a", root=a, video_backend="pyav")
    db = LeRobotDataset("x/b", root=b, video_backend="pyav")
    assert len(da) == len(db) > 0
    for i in range(len(da)):
        fa, fb = da[i], db[i]
        for k, v in fa.items():
            if isinstance(v, torch.Tensor):
                torch.testing.assert_close(v, fb[k], rtol=0, atol=0)
            else:
                assert v == fb[k], k


def test_dataset_round_trip_with_tag_card_and_video(data, hub, tmp_path, bin_dir):
    from lerobot_lfp.data.windows import InMemoryWindows

    env = _env(hub, tmp_path / "home")
    # A dataset that has been trained on: its decoded frames are cached outside it, and a cache an older version
    # left inside the root is not uploaded.
    InMemoryWindows.from_lerobot("t/demos", data / "demos", image_keys=["static"], kappa_low=4, kappa_high=8)
    (data / "demos" / ".lfp_cache").mkdir(exist_ok=True)
    (data / "demos" / ".lfp_cache" / "observation.images.static.npy").write_bytes(b"derived")
    for name in ("play", "demos"):
        out = _run(_cli(bin_dir, "hub", "push", str(data / name), "--repo-id", f"user/{name}"), env).stdout
        assert f"to user/{name}, tagged v3.0" in out
        repo = hub.repos[("dataset", f"user/{name}")]
        assert repo.tags["v3.0"] == repo.branches["main"]
        card = hub.files("dataset", f"user/{name}")["README.md"].decode()
        assert "lerobot_lfp" in card and f"# t/{name}" in card  # the datasets_cards/ template, not LeRobot's
        _run(_cli(bin_dir, "hub", "pull", f"user/{name}", "--root", str(tmp_path / name)), env)
        assert not [f for f in hub.files("dataset", f"user/{name}") if ".lfp_cache" in f or f.endswith(".npy")]
        _assert_same_dataset(data / name, tmp_path / name)
    assert any(p.endswith(".mp4") for p in _tree(tmp_path / "demos"))
    shutil.rmtree(data / "demos" / ".lfp_cache")


def test_lerobot_train_reads_a_pushed_dataset(data, hub, tmp_path, bin_dir):
    env = _env(hub, tmp_path / "home")
    _run(_cli(bin_dir, "hub", "push", str(data / "play"), "--repo-id", "user/train_play"), env)
    out = tmp_path / "run"
    _run([str(bin_dir / "lerobot-train"), "--policy.type=gcbc", "--dataset.repo_id=user/train_play",
          "--steps=2", "--batch_size=2", "--num_workers=0", "--save_freq=2", f"--output_dir={out}",
          "--wandb.enable=false", "--policy.rnn_hidden_dim=16", "--policy.rnn_layers=1",
          "--policy.state_hidden_dims=[16]", "--policy.num_mixtures=2", "--policy.device=cpu"], env)
    assert (out / "checkpoints" / "last" / "pretrained_model" / "model.safetensors").is_file()
    # 0.4.4 downloads into $HF_LEROBOT_HOME/user/train_play, 0.6 into a revision-keyed snapshot under .../hub.
    original = (data / "play" / "meta" / "info.json").read_bytes()
    downloaded = [p for p in (tmp_path / "home" / "lerobot").rglob("info.json") if p.parent.name == "meta"]
    assert downloaded and all(p.read_bytes() == original for p in downloaded), downloaded


def test_policy_round_trip_card_and_lerobot_eval(data, hub, tmp_path, bin_dir):
    env = _env(hub, tmp_path / "home")
    out = _run(_cli(bin_dir, "hub", "push", str(data / "policy"), "--repo-id", "user/gcbc",
                    "--dataset-repo-id", "user/play", "--eval-info", str(data / "eval_info.json")), env).stdout
    assert "pushed gcbc policy" in out
    card = hub.files("model", "user/gcbc")["README.md"].decode()
    assert "gcbc" in card and "user/play" in card and "37.5% success over 8 episodes" in card
    assert "| push_red_button | 50.0% | 4 |" in card
    _run(_cli(bin_dir, "hub", "pull", "user/gcbc", "--root", str(tmp_path / "pulled")), env)
    pulled = _tree(tmp_path / "pulled")
    assert {k: v for k, v in pulled.items() if k != "README.md"} == _tree(data / "policy")

    from lerobot.policies.factory import get_policy_class

    ds = LeRobotDataset("t/play", root=data / "play")
    frame, goal = ds[3], ds[30]
    obs = {"observation.state": frame["observation.state"][None],
           "observation.robot_state": {"goal_state": goal["observation.state"][None]}, "task": ["play"]}
    actions = []
    for path in (data / "policy", tmp_path / "pulled"):
        policy = get_policy_class("gcbc").from_pretrained(str(path))
        pre, post = make_pre_post_processors(policy.config, pretrained_path=str(path))
        policy.reset()
        torch.manual_seed(5)
        actions.append(torch.stack([post(policy.select_action(pre(dict(obs)))) for _ in range(4)]))
    torch.testing.assert_close(actions[0], actions[1], rtol=0, atol=0)

    proc = _run([str(bin_dir / "lerobot-eval"), "--policy.path=user/gcbc", "--env.type=playground",
                 "--env.task=push_red_button", "--env.cameras=[]", "--env.episode_length=5", "--eval.n_episodes=1",
                 "--eval.batch_size=1", f"--output_dir={tmp_path / 'eval'}", "--policy.device=cpu"], env)
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 1, proc.stdout[-2000:]
    assert eval_videos(tmp_path / "eval") == [5]  # the Hub's policy acted on each of the episode's 5 steps

    rrd = tmp_path / "hub_policy.rrd"  # viz rollout takes a Hub id too
    out = _run(_cli(bin_dir, "viz", "rollout", "--policy.path=user/gcbc", "--task", "push_red_button",
                    "--max-steps", "3", "--render-size", "0", "--save", str(rrd)), env).stdout
    assert "after 3 steps" in out and rrd.stat().st_size > 0


def _kill_when_stalled(cmd, env, stall, hub, ready=lambda: True) -> None:
    """Run cmd until it hangs on the stalled request and everything else it sent is done, then SIGKILL it."""
    # huggingface_hub resumes a download whose read times out (HF_HUB_DOWNLOAD_TIMEOUT, 10 s by default), and the
    # resumed request is not stalled, so on a slow machine the "interrupted" pull finished. Measured: with a 1 s
    # timeout this test fails every time. The stalled request must outlive the wait below.
    env = {**env, "HF_HUB_DOWNLOAD_TIMEOUT": "600", "HF_HUB_ETAG_TIMEOUT": "600"}
    child = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        assert stall.stalled.wait(60), "the client never reached the stalled request"
        deadline, seen, quiet_since = time.time() + 60, len(hub.requests), time.time()
        while time.time() < deadline:  # the other parallel transfers finish, and nothing new starts for 1 s
            if len(hub.requests) != seen or hub.in_flight > 1 or not ready():
                seen, quiet_since = len(hub.requests), time.time()
            elif time.time() - quiet_since > 1.0:
                break
            time.sleep(0.05)
        child.send_signal(signal.SIGKILL)
        child.wait(30)
    finally:
        stall.release.set()
        hub.stall = None


def test_killed_push_and_pull_complete_on_rerun(data, hub, tmp_path, bin_dir):
    env = _env(hub, tmp_path / "home")
    push = _cli(bin_dir, "hub", "push", str(data / "demos"), "--repo-id", "user/interrupted")
    _kill_when_stalled(push, env, hub.stall_next("PUT", "/lfs/upload/dataset/user/interrupted/*", nth=2), hub)
    repo = hub.repos[("dataset", "user/interrupted")]
    assert list(hub.files("dataset", "user/interrupted")) == [".gitattributes"]  # nothing committed
    assert "v3.0" not in repo.tags
    stored_before = set(repo.lfs)
    start = len(hub.requests)
    _run(push, env)
    resent = {p.rsplit("/", 1)[1] for m, p in hub.requests[start:] if m == "PUT"}
    assert resent and not resent & stored_before  # objects that reached the Hub were not sent again
    assert repo.tags["v3.0"] == repo.branches["main"]

    pull = _cli(bin_dir, "hub", "pull", "user/interrupted", "--root", str(tmp_path / "pulled"))
    bookkeeping = tmp_path / "pulled" / ".cache" / "huggingface" / "download"
    _kill_when_stalled(pull, env, hub.stall_next("GET", "/datasets/user/interrupted/resolve/*.parquet", nth=3), hub,
                       ready=lambda: any(bookkeeping.rglob("*.metadata")))
    # Stall a parquet file: the pull fetches .gitattributes too, which _tree leaves out, so stalling that one
    # (parallel downloads come in any order) left every compared file finished (a CI failure under 0.6.1).
    have = {p for p in _tree(tmp_path / "pulled") if (bookkeeping / f"{p}.metadata").is_file()}
    assert have and have != set(_tree(data / "demos"))  # stopped part-way
    start = len(hub.requests)
    _run(pull, env)
    fetched = {p.split("/resolve/", 1)[1].split("/", 1)[1] for m, p in hub.requests[start:]
               if m == "GET" and "/resolve/" in p}
    assert fetched and not fetched & have  # finished files were kept, not downloaded again
    _assert_same_dataset(data / "demos", tmp_path / "pulled")


def test_clear_errors(data, hub, tmp_path, bin_dir, capsys):
    env = _env(hub, tmp_path / "home")
    proc = _run(_cli(bin_dir, "hub", "pull", "user/missing", "--root", str(tmp_path / "x")), env, ok=False)
    assert proc.returncode == 2 and "no dataset or model repo named user/missing" in proc.stderr
    proc = _run(_cli(bin_dir, "hub", "push", str(data / "play"), "--repo-id", "user/p"), _env(hub, tmp_path / "h2",
                                                                                              token=None), ok=False)
    assert proc.returncode == 2 and "no Hugging Face token" in proc.stderr
    proc = _run(_cli(bin_dir, "hub", "push", str(data / "play"), "--repo-id", "user/p"),
                _env(hub, tmp_path / "h3", token="wrong"), ok=False)
    assert proc.returncode == 2 and "HTTP 401" in proc.stderr and "token" in proc.stderr

    old = tmp_path / "old"
    (old / "meta").mkdir(parents=True)
    info = json.loads((data / "play" / "meta" / "info.json").read_text())
    (old / "meta" / "info.json").write_text(json.dumps({**info, "codebase_version": "v2.1"}))
    assert cli_main(["hub", "push", str(old), "--repo-id", "user/old"]) == 2
    assert "is a LeRobotDataset 'v2.1', expected 'v3.0'" in capsys.readouterr().err
    assert cli_main(["hub", "push", str(tmp_path), "--repo-id", "user/x"]) == 2
    assert "neither a LeRobotDataset root (meta/info.json) nor a policy folder" in capsys.readouterr().err
    assert cli_main(["hub", "push", str(data / "play"), "--repo-id", "nouser"]) == 2
    assert "repo id 'nouser' must look like USER/NAME" in capsys.readouterr().err

    # A dataset repo without LeRobot's version tag (e.g. pushed by other tools) is refused on pull.
    hub.create_repo("dataset", "user/untagged", private=False)
    proc = _run(_cli(bin_dir, "hub", "pull", "user/untagged", "--root", str(tmp_path / "u")), env, ok=False)
    assert proc.returncode == 2 and "has no v3.0 tag (tags: none)" in proc.stderr
    assert np.all([not (tmp_path / d).exists() for d in ("x", "u")])
