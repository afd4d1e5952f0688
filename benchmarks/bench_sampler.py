"""Window loading speed: LeRobot's own delta_timestamps windows vs lerobot_lfp's InMemoryWindows.

    .venv/bin/python benchmarks/bench_sampler.py [--data-dir outputs/bench_sampler] [--state-minutes 60]
        [--image-minutes 5] [--image-size 128] [--seconds 8] [--out results/sampler/bench.json]

Datasets are made with `lerobot-lfp collect play` when missing (60 min state-only: ~1 min; 5 min with two
128 px cameras: ~1.5 min on this 2-core machine). Each case runs in its own Python process so that its
peak RSS (VmHWM) is its own; DataLoader workers' peak is reported separately (RUSAGE_CHILDREN).

(a) LeRobot: `LeRobotDataset(delta_timestamps={state, action[, cameras]: [i / fps for i in range(kappa_high)]})`
    through a DataLoader (batch 64, num_workers 0 and 2) with LeRobot's `EpisodeAwareSampler(shuffle=True,
    drop_n_last_frames=kappa_high - 1)`, exactly what `lerobot-train` builds.
(b) InMemoryWindows: `sample_batch(64)` (the training loop's path) and `__getitem__` through the same
    DataLoader set-up (batch 64, num_workers 0 and 2, shuffle=True).
Writes `results/sampler/bench.json` and `results/sampler/README.md`.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

REPO = Path(__file__).resolve().parents[1]
BATCH = 64
KAPPA_LOW, KAPPA_HIGH = 16, 32
CAMS = ["observation.images.static", "observation.images.gripper"]


# ----------------------------------------------------------------------------------------------------
# Measurement helpers (run inside the case processes)
# ----------------------------------------------------------------------------------------------------
def _proc_status() -> dict[str, float]:
    """MiB from /proc/self/status: peak RSS (VmHWM), and the current RSS split anonymous / file-backed."""
    out = {}
    for line in Path("/proc/self/status").read_text().splitlines():
        key, _, val = line.partition(":")
        if key in ("VmHWM", "VmRSS", "RssAnon", "RssFile"):
            out[key] = round(int(val.split()[0]) / 1024, 1)
    return out


def _children_peak_mib() -> float:
    return round(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024, 1)


def _time_loader(make_iter, seconds: float, min_batches: int = 1) -> dict:
    """Windows/s of an iterator of batches: the first batch (start-up, workers) timed on its own."""
    t0 = time.perf_counter()
    it = make_iter()
    next(it)
    first = time.perf_counter() - t0
    n, t1 = 0, time.perf_counter()
    while n < min_batches or time.perf_counter() - t1 < seconds:
        try:
            next(it)
        except StopIteration:
            it = make_iter()
            continue
        n += 1
    dt = time.perf_counter() - t1
    del it
    return {"windows_per_s": round(n * BATCH / dt, 1), "batches": n, "seconds": round(dt, 2),
            "first_batch_s": round(first, 2)}


def _configs(workers_list: list[int]) -> list[tuple[int, int | None]]:
    """(num_workers, torch threads) to time: workers first, then num_workers=0 again with one torch thread:
    DataLoader workers run with torch.set_num_threads(1), while the main process's default intra-op threads
    make LeRobot's per-frame video path ~10x slower on this busy 2-core machine."""
    out = [(w, None) for w in sorted(workers_list, reverse=True)]
    return out + [(0, 1)] if 0 in workers_list else out


def _config_key(prefix: str, workers: int, threads: int | None) -> str:
    return f"{prefix}_workers{workers}" + (f"_threads{threads}" if threads else "")


class _torch_threads:
    def __init__(self, n: int | None):
        self.n = n

    def __enter__(self):
        import torch

        self.old = torch.get_num_threads()
        if self.n:
            torch.set_num_threads(self.n)

    def __exit__(self, *exc):
        import torch

        torch.set_num_threads(self.old)


def _dataloader(dataset, sampler, workers: int):
    from torch.utils.data import DataLoader

    return DataLoader(dataset, batch_size=BATCH, sampler=sampler, num_workers=workers,
                      persistent_workers=False, drop_last=True)


def case_lerobot(root: str, repo_id: str, cams: bool, seconds: float, workers_list: list[int]) -> dict:
    import torch
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.datasets.sampler import EpisodeAwareSampler

    t0 = time.perf_counter()
    meta_ds = LeRobotDataset(repo_id, root=root, video_backend="pyav")
    fps = meta_ds.fps
    deltas = [i / fps for i in range(KAPPA_HIGH)]
    keys = ["observation.state", "action"] + (CAMS if cams else [])
    ds = LeRobotDataset(repo_id, root=root, video_backend="pyav", delta_timestamps={k: deltas for k in keys})
    init_s = time.perf_counter() - t0
    eps = ds.meta.episodes
    out = {"init_s": round(init_s, 2), "frames": ds.num_frames, "rss_after_init": _proc_status(),
           "torch_threads": torch.get_num_threads()}
    # Workers first: LeRobot warns that decoding video in the main process before forking workers can crash.
    for w, threads in _configs(workers_list):
        torch.manual_seed(0)
        sampler = EpisodeAwareSampler(eps["dataset_from_index"], eps["dataset_to_index"],
                                      drop_n_last_frames=KAPPA_HIGH - 1, shuffle=True)
        with _torch_threads(threads):
            out[_config_key("dataloader", w, threads)] = _time_loader(
                lambda s=sampler, w=w: iter(_dataloader(ds, s, w)), seconds)
    out["rss_end"] = _proc_status()
    out["children_peak_rss_mib"] = _children_peak_mib()
    return out


def case_fast(root: str, repo_id: str, cams: bool, seconds: float, workers_list: list[int],
              rebuild_cache: bool) -> dict:
    import lerobot.datasets.lerobot_dataset  # noqa: F401  (imported by from_lerobot: not part of the data's cost)
    import torch

    from lerobot_lfp.data.cache_home import dataset_cache_dir
    from lerobot_lfp.data.windows import InMemoryWindows

    cache = dataset_cache_dir(root)
    out: dict = {"rss_after_import": _proc_status()}
    image_keys = CAMS if cams else None
    if cams and rebuild_cache:
        shutil.rmtree(cache, ignore_errors=True)
    t0 = time.perf_counter()
    ds = InMemoryWindows.from_lerobot(repo_id, root, image_keys=image_keys, kappa_low=KAPPA_LOW,
                                      kappa_high=KAPPA_HIGH, seed=0)
    out["from_lerobot_s"] = round(time.perf_counter() - t0, 2)
    out["parquet_read_s"] = round(ds.load_seconds, 3)
    if cams:
        out["image_cache_build_s"] = round(ds.image_cache_seconds, 2)
        t0 = time.perf_counter()
        ds = InMemoryWindows.from_lerobot(repo_id, root, image_keys=image_keys, kappa_low=KAPPA_LOW,
                                          kappa_high=KAPPA_HIGH, seed=0)
        out["from_lerobot_cached_s"] = round(time.perf_counter() - t0, 2)
        out["image_cache_reuse_s"] = round(ds.image_cache_seconds, 3)
        out["memmap_files_bytes"] = sum(p.stat().st_size for p in cache.glob("*.npy"))
    out["frames"] = ds.num_frames
    out["episodes"] = ds.num_episodes
    out["nbytes"] = ds.nbytes()
    out["rss_after_load"] = _proc_status()

    g = torch.Generator().manual_seed(0)
    out["sample_batch"] = _time_loader(lambda: iter(lambda: ds.sample_batch(BATCH, g), None), seconds)
    if cams:
        out["sample_batch_uint8"] = _time_loader(
            lambda: iter(lambda: ds.sample_batch(BATCH, g, image_dtype=torch.uint8), None), seconds)
        for name, dtype in (("sample_batch_reuse", torch.float32), ("sample_batch_uint8_reuse", torch.uint8)):
            prev = [ds.sample_batch(BATCH, g, image_dtype=dtype)]

            def step(dtype=dtype, prev=prev):
                prev[0] = ds.sample_batch(BATCH, g, image_dtype=dtype, out=prev[0])
                return prev[0]

            out[name] = _time_loader(lambda step=step: iter(step, None), seconds)
        out["sample_batch_state_only"] = _time_loader(
            lambda: iter(lambda: ds.sample_batch(BATCH, g, with_images=False), None), seconds)
    for w, threads in _configs(workers_list):
        sampler = torch.utils.data.RandomSampler(ds, generator=torch.Generator().manual_seed(0))
        with _torch_threads(threads):
            out[_config_key("getitem_dataloader", w, threads)] = _time_loader(
                lambda s=sampler, w=w: iter(_dataloader(ds, s, w)), seconds)
    out["rss_end"] = _proc_status()
    out["children_peak_rss_mib"] = _children_peak_mib()
    return out


def case_load(root: str, repo_id: str) -> dict:
    """How to read every frame's state and action: pyarrow on the parquet files vs LeRobot's hf_dataset."""
    import numpy as np
    import torch
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata

    from lerobot_lfp.data.frames import read_frames

    meta = LeRobotDatasetMetadata(repo_id, root=root)
    t0 = time.perf_counter()
    state, action, _ = read_frames(Path(root), meta)
    pa_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    lr = LeRobotDataset(repo_id, root=root, video_backend="pyav")
    init_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    s2 = torch.stack(list(lr.hf_dataset["observation.state"]))
    a2 = torch.stack(list(lr.hf_dataset["action"]))
    hf_s = time.perf_counter() - t0
    same = bool(np.array_equal(state, s2.numpy()) and np.array_equal(action, a2.numpy()))
    return {"frames": len(state), "pyarrow_s": round(pa_s, 3), "lerobot_init_s": round(init_s, 2),
            "hf_dataset_torch_columns_s": round(hf_s, 2), "identical": same}


# ----------------------------------------------------------------------------------------------------
# Driver
# ----------------------------------------------------------------------------------------------------
def _run_case(name: str, **kw) -> dict:
    cmd = [sys.executable, __file__, "--case", json.dumps({"name": name, **kw})]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO)
    if proc.returncode != 0:
        raise RuntimeError(f"case {name} failed:\n{proc.stderr[-4000:]}")
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    res["process_wall_s"] = round(time.perf_counter() - t0, 1)
    print(f"  {name} {kw.get('root', '')}: {res['process_wall_s']} s", flush=True)
    return res


def _ensure_dataset(root: Path, repo_id: str, minutes: float, image_size: int | None) -> dict:
    if (root / "meta" / "info.json").is_file():
        info = json.loads((root / "meta" / "info.json").read_text())
        return {"generated": False, "frames": info["total_frames"], "episodes": info["total_episodes"]}
    cams = ["--no-images"] if image_size is None else ["--image-size", str(image_size)]
    cmd = [str(Path(sys.executable).parent / "lerobot-lfp"), "collect", "play", "--minutes", str(minutes),
           "--root", str(root), "--repo-id", repo_id, "--no-progress", *cams]
    print("  generating:", " ".join(cmd), flush=True)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    info = json.loads((root / "meta" / "info.json").read_text())
    return {"generated": True, "generate_s": round(time.perf_counter() - t0, 1), "frames": info["total_frames"],
            "episodes": info["total_episodes"], "command": " ".join(cmd[1:])}


def _dir_bytes(path: Path, skip: str = ".lfp_cache") -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file() and skip not in p.parts)


def _best(res: dict, prefix: str) -> float:
    return max(v["windows_per_s"] for k, v in res.items() if k.startswith(prefix + "_workers"))


def _best_lerobot(res: dict) -> float:
    return _best(res, "dataloader")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data-dir", type=Path, default=REPO / "outputs" / "bench_sampler")
    p.add_argument("--state-minutes", type=float, default=60)
    p.add_argument("--image-minutes", type=float, default=5)
    p.add_argument("--image-size", type=int, default=128)
    p.add_argument("--seconds", type=float, default=8.0, help="timed seconds per measurement (after 1 batch)")
    p.add_argument("--workers", default="0,2", help="DataLoader num_workers to time, comma-separated")
    p.add_argument("--out", type=Path, default=REPO / "results" / "sampler" / "bench.json")
    p.add_argument("--render-only", action="store_true", help="rewrite README.md from an existing --out JSON")
    p.add_argument("--case", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.render_only:
        (args.out.parent / "README.md").write_text(render_readme(json.loads(args.out.read_text())))
        return

    if args.case:  # child process: one measurement, JSON on the last stdout line
        spec = json.loads(args.case)
        name = spec.pop("name")
        fn = {"lerobot": case_lerobot, "fast": case_fast, "load": case_load}[name]
        print(json.dumps(fn(**spec)))
        return

    t_start = time.perf_counter()
    workers = [int(w) for w in args.workers.split(",")]
    sm, im = args.state_minutes, args.image_minutes
    state_root = args.data_dir / f"play_{sm:g}min"
    image_root = args.data_dir / f"play_{im:g}min_img{args.image_size}"
    state_repo, image_repo = f"local/play_{sm:g}min", f"local/play_{im:g}min_img{args.image_size}"
    print("datasets", flush=True)
    datasets = {
        "state": {"root": str(state_root), "minutes": sm,
                  **_ensure_dataset(state_root, state_repo, sm, None)},
        "images": {"root": str(image_root), "minutes": im, "image_size": args.image_size,
                   **_ensure_dataset(image_root, image_repo, im, args.image_size)},
    }
    datasets["state"]["bytes_on_disk"] = _dir_bytes(state_root)
    datasets["images"]["bytes_on_disk"] = _dir_bytes(image_root)

    load_before = os.getloadavg()
    print("cases", flush=True)
    res: dict = {}
    res["load_methods"] = _run_case("load", root=str(image_root), repo_id=image_repo)
    res["state_fast"] = _run_case("fast", root=str(state_root), repo_id=state_repo, cams=False,
                                  seconds=args.seconds / 2, workers_list=workers, rebuild_cache=False)
    res["state_lerobot"] = _run_case("lerobot", root=str(state_root), repo_id=state_repo, cams=False,
                                     seconds=args.seconds, workers_list=workers)
    res["images_fast"] = _run_case("fast", root=str(image_root), repo_id=image_repo, cams=True,
                                   seconds=args.seconds / 2, workers_list=workers, rebuild_cache=True)
    res["images_lerobot"] = _run_case("lerobot", root=str(image_root), repo_id=image_repo, cams=True,
                                      seconds=args.seconds * 2, workers_list=workers)

    lr_state, lr_img = _best_lerobot(res["state_lerobot"]), _best_lerobot(res["images_lerobot"])
    sf, imf = res["state_fast"], res["images_fast"]
    speedups = {
        "lerobot_best_state_windows_per_s": lr_state,
        "lerobot_best_images_windows_per_s": lr_img,
        "state_sample_batch_vs_best_lerobot": round(sf["sample_batch"]["windows_per_s"] / lr_state, 1),
        "state_getitem_dataloader_vs_best_lerobot": round(_best(sf, "getitem_dataloader") / lr_state, 1),
        "images_sample_batch_vs_best_lerobot": round(imf["sample_batch"]["windows_per_s"] / lr_img, 1),
        "images_sample_batch_reuse_vs_best_lerobot": round(imf["sample_batch_reuse"]["windows_per_s"] / lr_img, 1),
        "images_sample_batch_uint8_vs_best_lerobot": round(imf["sample_batch_uint8"]["windows_per_s"] / lr_img, 1),
        "images_sample_batch_uint8_reuse_vs_best_lerobot": round(
            imf["sample_batch_uint8_reuse"]["windows_per_s"] / lr_img, 1),
        "images_getitem_dataloader_vs_best_lerobot": round(_best(imf, "getitem_dataloader") / lr_img, 1),
    }
    import lerobot
    import torch

    result = {
        "command": "python " + " ".join([str(Path(sys.argv[0]).relative_to(REPO))
                                         if Path(sys.argv[0]).is_absolute() else sys.argv[0], *sys.argv[1:]]),
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
                    "torch": torch.__version__, "lerobot": lerobot.__version__,
                    "mem_total_gib": round(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30, 1),
                    "loadavg_before": [round(x, 2) for x in load_before],
                    "loadavg_after": [round(x, 2) for x in os.getloadavg()]},
        "settings": {"batch_size": BATCH, "kappa_low": KAPPA_LOW, "kappa_high": KAPPA_HIGH, "workers": workers,
                     "seconds": args.seconds},
        "datasets": datasets,
        "results": res,
        "speedups": speedups,
        "memory_model": memory_model(args.image_size, res),
        "total_s": round(time.perf_counter() - t_start, 1),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    (args.out.parent / "README.md").write_text(render_readme(result))
    print(json.dumps({"speedups": speedups, "total_s": result["total_s"]}, indent=2))


def memory_model(image_size: int, res: dict) -> dict:
    state_dim, action_dim = 30, 8
    ram_per_frame = (state_dim + action_dim) * 4 + 8  # float32 state + action, int64 task index
    img_per_frame = len(CAMS) * image_size * image_size * 3
    budget = 24 * 2**30
    fps = 30
    return {
        "ram_bytes_per_frame": ram_per_frame,
        "memmap_bytes_per_frame": img_per_frame,
        "frames_per_24GiB_state_only": budget // ram_per_frame,
        "hours_per_24GiB_state_only": round(budget / ram_per_frame / fps / 3600, 0),
        "frames_per_24GiB_page_cache_images": budget // (img_per_frame + ram_per_frame),
        "hours_per_24GiB_page_cache_images": round(budget / (img_per_frame + ram_per_frame) / fps / 3600, 2),
        "float32_image_batch_bytes": BATCH * KAPPA_HIGH * len(CAMS) * 3 * image_size * image_size * 4,
        "uint8_image_batch_bytes": BATCH * KAPPA_HIGH * len(CAMS) * 3 * image_size * image_size,
    }


def _rel(path: str) -> str:
    try:
        return str(Path(path).relative_to(REPO))
    except ValueError:
        return path


def _w(x: dict) -> str:
    return f"{x['windows_per_s']:,.0f}"


def render_readme(r: dict) -> str:
    res, ds, mm = r["results"], r["datasets"], r["memory_model"]
    sf, sl, imf, iml = res["state_fast"], res["state_lerobot"], res["images_fast"], res["images_lerobot"]
    ws = r["settings"]["workers"]
    mib = 2**20
    load_peak = sf["rss_after_load"]["VmHWM"] - sf["rss_after_import"]["VmHWM"]
    load_res = sf["rss_after_load"]["VmRSS"] - sf["rss_after_import"]["VmRSS"]
    lines = [
        "# Hindsight-window sampler: LeRobot's windows vs `InMemoryWindows`",
        "",
        "Measured by",
        "",
        "```",
        f".venv/bin/{r['command']}",
        "```",
        "",
        f"on this machine ({r['machine']['cpus']} CPUs, {r['machine']['mem_total_gib']} GiB, torch "
        f"{r['machine']['torch']}, lerobot {r['machine']['lerobot']}; load average "
        f"{r['machine']['loadavg_before'][0]} before / {r['machine']['loadavg_after'][0]} after: the machine is "
        f"shared with other jobs, so numbers move by tens of percent between runs, up to 2x for the camera rows). "
        f"Whole run: {r['total_s']:.0f} s. Windows: kappa ~ U{{{r['settings']['kappa_low']}.."
        f"{r['settings']['kappa_high']}}}, padded to {r['settings']['kappa_high']} steps; batches of "
        f"{r['settings']['batch_size']}. Raw numbers: `bench.json`.",
        "",
        f"Datasets (`lerobot-lfp collect play`): **state-only** {ds['state']['minutes']:g} min = "
        f"{ds['state']['frames']:,} frames in {ds['state']['episodes']} episodes "
        f"({ds['state']['bytes_on_disk'] / mib:.1f} MiB on disk); **images** {ds['images']['minutes']:g} min = "
        f"{ds['images']['frames']:,} frames, 2 cameras x {ds['images']['image_size']} px AV1 "
        f"({ds['images']['bytes_on_disk'] / mib:.1f} MiB on disk). Made, when missing, by",
        "",
        "```",
        f"lerobot-lfp collect play --minutes {ds['state']['minutes']:g} --root {_rel(ds['state']['root'])} --no-images",
        f"lerobot-lfp collect play --minutes {ds['images']['minutes']:g} --root {_rel(ds['images']['root'])} "
        f"--image-size {ds['images']['image_size']}",
        "```",
        "",
        "(~1 min and ~1.5 min here).",
        "",
        "## Windows per second",
        "",
        "| loader | state-only | 2 x 128 px cameras |",
        "|---|---:|---:|",
    ]
    cfgs = _configs(ws)

    def cfg_name(w, threads):
        return f"num_workers={w}" + (", torch.set_num_threads(1)" if threads else "")

    for w, th in cfgs:
        k = _config_key("dataloader", w, th)
        lines.append(f"| LeRobot `delta_timestamps` + `EpisodeAwareSampler`, DataLoader {cfg_name(w, th)} | "
                     f"{_w(sl[k])} | {_w(iml[k])} |")
    lines.append(f"| **`InMemoryWindows.sample_batch(64)`** (float32 images) | **{_w(sf['sample_batch'])}** | "
                 f"**{_w(imf['sample_batch'])}** |")
    lines.append(f"| `sample_batch(64, out=previous_batch)` (reuses the image tensors) | | "
                 f"{_w(imf['sample_batch_reuse'])} |")
    lines.append(f"| `sample_batch(64, image_dtype=torch.uint8)` | | {_w(imf['sample_batch_uint8'])} |")
    lines.append(f"| `sample_batch(64, image_dtype=torch.uint8, out=previous_batch)` | | "
                 f"{_w(imf['sample_batch_uint8_reuse'])} |")
    lines.append(f"| `sample_batch(64, with_images=False)` | | {_w(imf['sample_batch_state_only'])} |")
    for w, th in cfgs:
        k = _config_key("getitem_dataloader", w, th)
        lines.append(f"| `InMemoryWindows.__getitem__`, DataLoader {cfg_name(w, th)} | {_w(sf[k])} | {_w(imf[k])} |")
    sp = r["speedups"]
    lines += [
        "",
        f"Speed-up over the best LeRobot row ({sp['lerobot_best_state_windows_per_s']:,.0f} and "
        f"{sp['lerobot_best_images_windows_per_s']:,.0f} windows/s): state-only "
        f"**{sp['state_sample_batch_vs_best_lerobot']:,.0f}x** with `sample_batch` (target >= 100x) and "
        f"{sp['state_getitem_dataloader_vs_best_lerobot']:,.0f}x with `__getitem__` + DataLoader; with cameras "
        f"{sp['images_sample_batch_vs_best_lerobot']:,.1f}x (float32), "
        f"{sp['images_sample_batch_reuse_vs_best_lerobot']:,.1f}x (float32, `out=`), "
        f"{sp['images_sample_batch_uint8_vs_best_lerobot']:,.1f}x (uint8), "
        f"{sp['images_sample_batch_uint8_reuse_vs_best_lerobot']:,.1f}x (uint8, `out=`) and "
        f"{sp['images_getitem_dataloader_vs_best_lerobot']:,.1f}x (`__getitem__` + DataLoader).",
        "",
        "With cameras, `sample_batch` is bound by memory traffic, not by lookup: a float32 batch of 64 windows "
        f"x 32 steps x 2 cameras is {mm['float32_image_batch_bytes'] / mib:,.0f} MiB "
        f"({mm['uint8_image_batch_bytes'] / mib:,.0f} MiB as uint8: convert on the accelerator), and a fresh "
        "tensor of that size costs about as much in page faults as filling it, hence `out=`. "
        "`__getitem__` + DataLoader pays the collate copy on top. LeRobot with num_workers=0 and torch's default "
        "threads is slow for a reason that is not LeRobot's: on this shared 2-core machine torch's intra-op "
        "threads thrash (DataLoader workers run with one thread), hence the one-thread row.",
        "",
        "## One-off costs",
        "",
        "| step | seconds |",
        "|---|---:|",
        f"| `InMemoryWindows.from_lerobot`, state-only {ds['state']['frames']:,} frames (LeRobot already imported) "
        f"| {sf['from_lerobot_s']} |",
        f"| of which reading state + action from the parquet files (pyarrow) | {sf['parquet_read_s']} |",
        f"| image cache build: decode both cameras once ({ds['images']['frames']:,} frames each, PyAV) "
        f"| {imf['image_cache_build_s']} |",
        f"| `from_lerobot` again with the cache present (validated, memory-mapped) | {imf['from_lerobot_cached_s']} |",
        f"| LeRobot: `LeRobotDataset(delta_timestamps=...)`, state-only | {sl['init_s']} |",
    ]
    lm = res["load_methods"]
    lines += [
        "",
        f"Reading all state + action ({lm['frames']:,} frames): pyarrow on the parquet files {lm['pyarrow_s']} s vs "
        f"`torch.stack(LeRobotDataset.hf_dataset[key])` {lm['hf_dataset_torch_columns_s']} s (identical values: "
        f"{lm['identical']}); so `InMemoryWindows` reads the parquet files directly.",
        "",
        "## Memory",
        "",
        "| | state-only | images |",
        "|---|---:|---:|",
        f"| frames | {sf['frames']:,} | {imf['frames']:,} |",
        f"| state + action tensors in RAM | {sf['nbytes']['ram'] / mib:.1f} MiB | "
        f"{imf['nbytes']['ram'] / mib:.1f} MiB |",
        f"| image memmap on disk (`lerobot-lfp cache`) | - | {imf['memmap_files_bytes'] / mib:,.0f} MiB |",
        f"| peak RSS of the process (VmHWM) | {sf['rss_end']['VmHWM']:,.0f} MiB | {imf['rss_end']['VmHWM']:,.0f} MiB |",
        f"| of which after `import torch, lerobot` | {sf['rss_after_import']['VmHWM']:,.0f} MiB | "
        f"{imf['rss_after_import']['VmHWM']:,.0f} MiB |",
        f"| RSS added by `from_lerobot` (peak during load, then resident) | "
        f"{sf['rss_after_load']['VmHWM'] - sf['rss_after_import']['VmHWM']:,.0f} / "
        f"{sf['rss_after_load']['VmRSS'] - sf['rss_after_import']['VmRSS']:,.0f} MiB | "
        f"{imf['rss_after_load']['VmHWM'] - imf['rss_after_import']['VmHWM']:,.0f} / "
        f"{imf['rss_after_load']['VmRSS'] - imf['rss_after_import']['VmRSS']:,.0f} MiB |",
        f"| RSS at the end: anonymous / file-backed (memmap pages) | {sf['rss_end']['RssAnon']:,.0f} / "
        f"{sf['rss_end']['RssFile']:,.0f} MiB | {imf['rss_end']['RssAnon']:,.0f} / "
        f"{imf['rss_end']['RssFile']:,.0f} MiB |",
        f"| peak RSS of one DataLoader worker | {sf['children_peak_rss_mib']:,.0f} MiB | "
        f"{imf['children_peak_rss_mib']:,.0f} MiB |",
        f"| LeRobot loader: peak RSS (VmHWM) | {sl['rss_end']['VmHWM']:,.0f} MiB | "
        f"{iml['rss_end']['VmHWM']:,.0f} MiB |",
        "",
        "How it grows with the dataset:",
        "",
        f"* **State and action** live in RAM as float32: (30 + 8) x 4 bytes + an int64 task index = "
        f"**{mm['ram_bytes_per_frame']} bytes per frame** (one hour at 30 fps: "
        f"{mm['ram_bytes_per_frame'] * 108000 / mib:.1f} MiB). 24 GiB would hold "
        f"{mm['frames_per_24GiB_state_only'] / 1e6:,.0f} M frames "
        f"(~{mm['hours_per_24GiB_state_only']:,.0f} h of play), "
        "so for state-only data the limit is never the sampler: it is whatever the model and the process around it "
        "use. Loading also holds the Arrow table, numpy copies and the metadata for a moment: measured "
        f"+{load_peak:,.0f} MiB at peak and +{load_res:,.0f} MiB resident after `from_lerobot` for these "
        f"{sf['frames']:,} frames (Arrow's allocator is asked to give the table's pages back).",
        f"* **Cameras** live in a uint8 memmap on disk: 2 x 128 x 128 x 3 = **{mm['memmap_bytes_per_frame']:,} bytes "
        f"per frame** (5 min: {mm['memmap_bytes_per_frame'] * 9000 / 2**30:.2f} GiB; one hour: "
        f"{mm['memmap_bytes_per_frame'] * 108000 / 2**30:.1f} GiB). Its pages are file-backed page cache, shared "
        "by DataLoader workers and reclaimable, not process memory: it fits in the page cache of a 24 GiB machine "
        f"up to ~{mm['frames_per_24GiB_page_cache_images'] / 1e3:,.0f} k frames (~"
        f"{mm['hours_per_24GiB_page_cache_images']:.1f} h of play at 128 px, less what training itself uses). "
        "Beyond that, windows are still read as one contiguous slice per camera (~1.2 MB for kappa = 24) but "
        "from disk, so throughput becomes the disk's random-read rate; the disk must also hold the cache.",
        "* A batch itself: float32 image windows cost "
        f"{mm['float32_image_batch_bytes'] / mib:,.0f} MiB per batch of 64 (x 32 steps x 2 cameras at 128 px).",
        "",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
