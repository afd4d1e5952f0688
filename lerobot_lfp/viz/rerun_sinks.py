"""Where a rerun recording goes: an .rrd file (headless), a spawned native viewer, or a served web viewer.

Several at once are fine (rerun tees the stream). Serving starts `rerun --serve-web` as its own process, so the
viewer keeps the data after this command exits. Servers listen on 127.0.0.1 unless `bind` names another address
(rerun's own default is every interface); a port that is taken is an error naming it.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import time
from pathlib import Path

DEFAULT_GRPC_PORT = 9876
DEFAULT_WEB_PORT = 9090
DEFAULT_BIND = "127.0.0.1"  # this machine only; `--bind 0.0.0.0` opens the servers to the network


def rerun_executable() -> str:
    """The `rerun` viewer binary that ships with rerun-sdk in this environment."""
    here = Path(sys.executable).parent / "rerun"
    found = str(here) if here.exists() else shutil.which("rerun")
    if found is None:
        raise FileNotFoundError("the `rerun` viewer binary was not found next to python or on PATH; "
                                "install rerun-sdk (it ships the viewer)")
    return found


def check_port_free(bind: str, port: int, flag: str) -> None:
    """A clear error naming `port` when something already listens there: rerun's server would exit, and the data
    logged to that port would go to whichever server holds it."""
    import socket

    with socket.socket(socket.AF_INET6 if ":" in bind else socket.AF_INET) as s:
        try:
            s.bind((bind, port))
        except OSError as e:
            raise ValueError(f"{flag} {port}: {bind}:{port} is already in use ({e.strerror}); stop what listens "
                             f"there or pass another {flag}") from None


def check_bind(bind: str) -> str:
    """`bind` must be an IP address; a warning when it is not loopback (the recording is readable from the
    network)."""
    import ipaddress
    import warnings

    try:
        address = ipaddress.ip_address(bind)
    except ValueError:
        raise ValueError(f"--bind {bind!r}: expected an IP address such as 127.0.0.1 or 0.0.0.0") from None
    if not address.is_loopback:
        warnings.warn(f"--bind {bind}: the rerun servers accept connections from other machines; anyone who can "
                      "reach this one can read the recording", stacklevel=2)
    return bind


def _connect_host(bind: str) -> str:
    """Where this machine reaches a server bound to `bind` (an any-address bind is reachable on loopback)."""
    return "127.0.0.1" if bind in ("0.0.0.0", "::") else (f"[{bind}]" if ":" in bind else bind)


def _start_server(args: list[str], bind: str, grpc_port: int, what: str, wait_s: float) -> subprocess.Popen:
    """Start a `rerun` process listening on `grpc_port` and wait until that port is its, not another's.

    Its stderr goes to an unlinked temporary file, not a pipe: a pipe nobody reads would block the server once full,
    and one closed after the start would make its next log line fail. On a failed start the last line is shown."""
    import os
    import signal
    import socket
    import tempfile

    with tempfile.TemporaryFile() as log:
        proc = subprocess.Popen([rerun_executable(), *args, "--bind", bind], stdout=subprocess.DEVNULL, stderr=log,
                                start_new_session=True)
        deadline = time.monotonic() + wait_s
        host = _connect_host(bind).strip("[]")
        while time.monotonic() < deadline:
            if proc.poll() is not None:
                log.seek(0)
                err = log.read().decode(errors="replace").strip().splitlines()
                raise ValueError(f"`{what}` on {bind}:{grpc_port} exited with code {proc.returncode}"
                                 + (f": {err[-1].strip()}" if err else ""))
            with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
                if s.connect_ex((host, grpc_port)) == 0 and proc.poll() is None:
                    return proc
            time.sleep(0.1)
        os.killpg(proc.pid, signal.SIGKILL)  # its own group: the `rerun` script and the viewer binary it runs
        proc.wait()
    raise ValueError(f"`{what}` did not open {bind}:{grpc_port} within {wait_s} s")


def serve_web_viewer(grpc_port: int = DEFAULT_GRPC_PORT, web_port: int = DEFAULT_WEB_PORT, bind: str = DEFAULT_BIND,
                     wait_s: float = 15.0) -> tuple[subprocess.Popen, str]:
    """Start `rerun --serve-web` (a gRPC server plus a web viewer) on `bind`; returns (process, gRPC url to log
    to). A busy port is an error naming it, before anything starts."""
    check_port_free(bind, grpc_port, "--grpc-port")
    check_port_free(bind, web_port, "--web-port")
    proc = _start_server(["--serve-web", "--port", str(grpc_port), "--web-viewer-port", str(web_port)], bind,
                         grpc_port, "rerun --serve-web", wait_s)
    return proc, f"rerun+http://{_connect_host(bind)}:{grpc_port}/proxy"


def spawn_viewer(grpc_port: int = DEFAULT_GRPC_PORT, bind: str = DEFAULT_BIND, wait_s: float = 15.0) -> str:
    """Start a native rerun viewer whose gRPC server listens on `bind` (rerun's own `spawn` listens on every
    interface); returns the gRPC url to log to."""
    check_port_free(bind, grpc_port, "--grpc-port")
    _start_server(["--port", str(grpc_port)], bind, grpc_port, "rerun", wait_s)
    return f"rerun+http://{_connect_host(bind)}:{grpc_port}/proxy"


def open_recording(application_id: str, save: str | Path | None = None, spawn: bool = False, serve: bool = False,
                   grpc_port: int = DEFAULT_GRPC_PORT, web_port: int = DEFAULT_WEB_PORT, bind: str = DEFAULT_BIND):
    """A `rerun.RecordingStream` writing to every requested sink; at least one is required."""
    import rerun as rr

    if not (save or spawn or serve):
        raise ValueError("nothing to record to: pass --save FILE.rrd, --spawn or --serve")
    if save is not None and Path(save).suffix != ".rrd":
        raise ValueError(f"--save {save}: the recording file must end in .rrd")
    if spawn or serve:
        check_bind(bind)
    rec = rr.RecordingStream(application_id)
    sinks = []
    if spawn:
        sinks.append(rr.GrpcSink(spawn_viewer(grpc_port, bind)))
    if serve:
        proc, url = serve_web_viewer(grpc_port + 1 if spawn else grpc_port, web_port, bind)  # spawn's has grpc_port
        print(f"rerun web viewer: http://{_connect_host(bind)}:{web_port}/?url={url} (listening on {bind}; server "
              f"pid {proc.pid}; stop it with `kill -- -{proc.pid}`)")  # its own group: the script runs the binary
        sinks.append(rr.GrpcSink(url))
    if save is not None:
        Path(save).parent.mkdir(parents=True, exist_ok=True)
        sinks.append(rr.FileSink(str(save)))
    rec.set_sinks(*sinks)
    return rec


def close_recording(rec) -> None:
    """Flush everything to the sinks (the .rrd file is complete after this)."""
    rec.flush()
    rec.disconnect()
