"""`lerobot-lfp hub push / pull` with folders as careless users leave them, against the local fake Hub
(tests/fake_hub.py), through the real CLI: a push sends the dataset's or policy's own files and no local paths; a
pull never writes into a folder that holds something else, and `--replace` replaces it whole."""

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

import lerobot_lfp

lerobot_lfp.register()

from conftest import save_untrained_policy  # noqa: E402
from fake_hub import FakeHub  # noqa: E402

from lerobot_lfp.data.collect import collect, play_specs  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
TINY = dict(
    state_hidden_dims=[32], state_embedding_dim=16, rnn_hidden_dim=32, rnn_layers=1, num_mixtures=3, device="cpu"
)
CARD = {"kind": "play", "seed": 3, "command": "test", "description": "Test play."}


@pytest.fixture(scope="module")
def hub():
    with FakeHub(tokens=("fake",)) as h:
        yield h


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> Path:
    """A play dataset with things in its root that are not the dataset's, and a policy trained-as-saved on it."""
    base = tmp_path_factory.mktemp("untrusted_hub")
    collect(
        play_specs(0.1, seed=3, episode_minutes=0.05, cameras=(), image_size=32),
        base / "play",
        "t/play",
        workers=1,
        progress=False,
        card=CARD,
    )
    save_untrained_policy("gcbc", base / "play", "t/play", base / "policy", **TINY)
    return base


def _env(hub, home: Path) -> dict:
    env = dict(os.environ)
    env.update(
        HF_ENDPOINT=hub.endpoint,
        HF_HUB_OFFLINE="0",
        HF_HOME=str(home),
        HF_HUB_DISABLE_PROGRESS_BARS="1",
        HF_LEROBOT_HOME=str(home / "lerobot"),
        MUJOCO_GL="egl",
        HF_HUB_DISABLE_XET="1",
        HF_TOKEN="fake",
        PYTHONPATH=str(REPO),
        PYTHONWARNINGS="ignore",
    )
    return env


def _cli(bin_dir, env, *args) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(bin_dir / "python"), "-m", "lerobot_lfp.cli", *args], env=env, capture_output=True, text=True, timeout=300
    )


def _snapshot(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_a_dataset_push_sends_only_the_dataset_s_files(data, hub, tmp_path, bin_dir):
    root = tmp_path / "play"
    shutil.copytree(data / "play", root)
    (root / ".env").write_text("HF_TOKEN=hf_secret\n")
    (root / "notes.txt").write_text("my notes\n")
    (root / "data" / "scratch.parquet").write_bytes(b"not an episode's file")
    (root / "meta" / "private.json").write_text("{}")
    proc = _cli(bin_dir, _env(hub, tmp_path / "home"), "hub", "push", str(root), "--repo-id", "user/stray")
    assert proc.returncode == 0, proc.stderr[-3000:]
    sent = set(hub.files("dataset", "user/stray")) - {".gitattributes"}
    assert sent == {
        "README.md",
        "meta/info.json",
        "meta/stats.json",
        "meta/tasks.parquet",
        "meta/episodes/chunk-000/file-000.parquet",
        "meta/episodes/chunk-000/file-001.parquet",
        "data/chunk-000/file-000.parquet",
        "data/chunk-000/file-001.parquet",
    }, sent


def test_a_dataset_push_refuses_a_link_out_of_the_folder(data, hub, tmp_path, bin_dir):
    root = tmp_path / "play"
    shutil.copytree(data / "play", root)
    secret = tmp_path / "id_rsa"
    secret.write_text("PRIVATE KEY")
    target = root / "data" / "chunk-000" / "file-001.parquet"
    target.unlink()
    target.symlink_to(secret)
    proc = _cli(bin_dir, _env(hub, tmp_path / "home"), "hub", "push", str(root), "--repo-id", "user/link")
    assert proc.returncode == 2 and "file-001.parquet is a symbolic link" in proc.stderr, proc.stderr[-3000:]
    assert len(proc.stderr.strip().splitlines()) == 1
    assert ("dataset", "user/link") not in hub.repos or "data/chunk-000/file-001.parquet" not in hub.files(
        "dataset", "user/link"
    )


def test_a_policy_push_sends_its_own_files_without_local_paths(data, hub, tmp_path, bin_dir):
    folder = tmp_path / "policy"
    shutil.copytree(data / "policy", folder)
    home = str(Path.home())
    train = {
        "dataset": {"repo_id": "user/play", "root": f"{home}/datasets/play"},
        "output_dir": "outputs/train/run",
        "policy": {"type": "gcbc", "pretrained_path": None},
        "job_name": "run",
        "resume": False,
        "env": {"type": "playground", "note": f"{tmp_path}/somewhere"},
        "steps": 10,
    }
    (folder / "train_config.json").write_text(json.dumps(train))
    (folder / ".env").write_text("HF_TOKEN=hf_secret\n")
    (folder / "notes.md").write_text("mine\n")
    (folder / "optimizer_state.yaml").write_text("x: 1\n")
    proc = _cli(bin_dir, _env(hub, tmp_path / "home"), "hub", "push", str(folder), "--repo-id", "user/policy")
    assert proc.returncode == 0, proc.stderr[-3000:]
    files = hub.files("model", "user/policy")
    steps = [
        s
        for name in ("policy_preprocessor.json", "policy_postprocessor.json")
        for s in json.loads((folder / name).read_text())["steps"]
        if s.get("state_file")
    ]
    assert set(files) - {".gitattributes"} == {
        "README.md",
        "config.json",
        "model.safetensors",
        "policy_preprocessor.json",
        "policy_postprocessor.json",
        "train_config.json",
        *(s["state_file"] for s in steps),
    }
    sent = json.loads(files["train_config.json"])
    assert sent["dataset"] == {"repo_id": "user/play", "root": None} and sent["output_dir"] is None
    assert sent["env"]["note"] is None and sent["steps"] == 10
    assert home.encode() not in files["train_config.json"] and str(tmp_path).encode() not in files["train_config.json"]
    assert files["config.json"] == (folder / "config.json").read_bytes()  # nothing local in it: sent as it is


def test_a_policy_that_loads_a_local_folder_is_not_pushed(data, hub, tmp_path, bin_dir):
    folder = tmp_path / "policy"
    shutil.copytree(data / "policy", folder)
    config = json.loads((folder / "config.json").read_text())
    (folder / "config.json").write_text(json.dumps({**config, "prior_policy_path": str(tmp_path / "prior")}))
    proc = _cli(
        bin_dir,
        _env(hub, tmp_path / "home"),
        "hub",
        "push",
        str(folder),
        "--repo-id",
        "user/prior",
        "--dataset-repo-id",
        "user/play",
    )
    assert proc.returncode == 2 and "config.json names local paths the policy loads (prior_policy_path)" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def test_pull_into_an_existing_dataset_refuses_and_replace_swaps_whole(data, hub, tmp_path, bin_dir):
    env = _env(hub, tmp_path / "home")
    assert _cli(bin_dir, env, "hub", "push", str(data / "play"), "--repo-id", "user/small").returncode == 0
    big = tmp_path / "big"  # another dataset, with more episodes, and a file of the user's
    collect(
        play_specs(0.2, seed=4, episode_minutes=0.05, cameras=(), image_size=32),
        big,
        "t/big",
        workers=1,
        progress=False,
        card=CARD,
    )
    (big / "mine.txt").write_text("keep me\n")
    before = _snapshot(big)
    proc = _cli(bin_dir, env, "hub", "pull", "user/small", "--root", str(big))
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr[-3000:]
    assert f"--root {big} is not empty" in proc.stderr and "--replace" in proc.stderr
    assert _snapshot(big) == before

    proc = _cli(bin_dir, env, "hub", "pull", "user/small", "--root", str(big), "--replace")
    assert proc.returncode == 0 and "replacing what it held" in proc.stdout, proc.stderr[-3000:]
    pulled = {k: v for k, v in _snapshot(big).items() if not k.startswith(".cache/") and k != ".gitattributes"}
    assert pulled == _snapshot(data / "play")  # the old files are gone, none orphaned
    assert json.loads((big / "meta" / "info.json").read_text())["total_episodes"] == 2
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".big")] == []


def test_pull_into_a_file_or_a_user_folder_is_refused(data, hub, tmp_path, bin_dir):
    env = _env(hub, tmp_path / "home")
    assert (
        _cli(
            bin_dir, env, "hub", "push", str(data / "policy"), "--repo-id", "user/pol", "--dataset-repo-id", "user/play"
        ).returncode
        == 0
    )
    afile = tmp_path / "afile"
    afile.write_text("x")
    proc = _cli(bin_dir, env, "hub", "pull", "user/pol", "--root", str(afile))
    assert proc.returncode == 2 and "is a file, expected a folder" in proc.stderr
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "config.json").write_text('{"mine": 1}')
    proc = _cli(bin_dir, env, "hub", "pull", "user/pol", "--root", str(mine))
    assert proc.returncode == 2 and "is not empty (it holds config.json)" in proc.stderr
    assert (mine / "config.json").read_text() == '{"mine": 1}'
