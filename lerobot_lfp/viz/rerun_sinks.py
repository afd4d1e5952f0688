"""Where a rerun recording goes: an .rrd file (headless), a spawned native viewer, or a served web viewer.

Several at once are fine (rerun tees the stream). Serving starts `rerun --serve-web` as its own process, so the
viewer keeps the data after this command exits and a browser can open it from another machine.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import time
from pathlib import Path

DEFAULT_GRPC_PORT = 9876
DEFAULT_WEB_PORT = 9090


def rerun_executable() -> str:
    """The `rerun` viewer binary that ships with rerun-sdk in this environment."""
    here = Path(sys.executable).parent / "rerun"
    found = str(here) if here.exists() else shutil.which("rerun")
    if found is None:
        raise FileNotFoundError("the `rerun` viewer binary was not found next to python or on PATH; "
                                "install rerun-sdk (it ships the viewer)")
    return found


def serve_web_viewer(grpc_port: int = DEFAULT_GRPC_PORT, web_port: int = DEFAULT_WEB_PORT,
                     wait_s: float = 15.0) -> tuple[subprocess.Popen, str]:
    """Start `rerun --serve-web` (a gRPC server plus a web viewer); returns (process, gRPC url to log to)."""
    import socket

    proc = subprocess.Popen([rerun_executable(), "--serve-web", "--port", str(grpc_port), "--web-viewer-port",
                             str(web_port)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"`rerun --serve-web` exited with code {proc.returncode}; is port {grpc_port} or "
                               f"{web_port} already in use?")
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", grpc_port)) == 0:
                return proc, f"rerun+http://127.0.0.1:{grpc_port}/proxy"
        time.sleep(0.1)
    proc.kill()
    raise RuntimeError(f"`rerun --serve-web` did not open port {grpc_port} within {wait_s} s")


def open_recording(application_id: str, save: str | Path | None = None, spawn: bool = False, serve: bool = False,
                   grpc_port: int = DEFAULT_GRPC_PORT, web_port: int = DEFAULT_WEB_PORT):
    """A `rerun.RecordingStream` writing to every requested sink; at least one is required."""
    import rerun as rr

    if not (save or spawn or serve):
        raise ValueError("nothing to record to: pass --save FILE.rrd, --spawn or --serve")
    if save is not None and Path(save).suffix != ".rrd":
        raise ValueError(f"--save {save}: the recording file must end in .rrd")
    rec = rr.RecordingStream(application_id)
    sinks = []
    if save is not None:
        Path(save).parent.mkdir(parents=True, exist_ok=True)
        sinks.append(rr.FileSink(str(save)))
    if spawn:
        rec.spawn(port=grpc_port, connect=False)
        sinks.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{grpc_port}/proxy"))
    if serve:
        proc, url = serve_web_viewer(grpc_port + 1 if spawn else grpc_port, web_port)  # spawn's viewer has grpc_port
        print(f"rerun web viewer: http://127.0.0.1:{web_port}/?url={url} (server pid {proc.pid}; stop it with "
              f"`kill -- -{proc.pid}`)")  # its own process group: the `rerun` script runs the viewer binary
        sinks.append(rr.GrpcSink(url))
    rec.set_sinks(*sinks)
    return rec


def close_recording(rec) -> None:
    """Flush everything to the sinks (the .rrd file is complete after this)."""
    rec.flush()
    rec.disconnect()
