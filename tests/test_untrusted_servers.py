"""`lerobot-lfp viz ... --serve` starts rerun's servers on 127.0.0.1 (rerun's own default is every interface), says
so, and a busy port is an error naming it instead of a dead server's pid with exit code 0. The listening addresses
are read from the kernel's socket table, not from what the command prints."""

import os
import signal
import socket
import subprocess
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _listening(port: int) -> set[str]:
    """The local addresses of sockets listening on TCP `port` (IPv4 and IPv6), from /proc/net/tcp{,6}."""
    out = set()
    for table, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        try:
            rows = Path(table).read_text().splitlines()[1:]
        except FileNotFoundError:
            continue
        for row in rows:
            local, state = row.split()[1], row.split()[3]
            address, hex_port = local.split(":")
            if state == "0A" and int(hex_port, 16) == port:  # 0A: LISTEN
                if width == 8:
                    out.add(socket.inet_ntop(socket.AF_INET, bytes.fromhex(address)[::-1]))
                else:
                    words = [bytes.fromhex(address[i : i + 8])[::-1] for i in range(0, 32, 8)]
                    out.add(socket.inet_ntop(socket.AF_INET6, b"".join(words)))
    return out


def _serve(play_root, bin_dir, env, grpc, web, *extra):
    return subprocess.run(
        [
            str(bin_dir / "python"),
            "-m",
            "lerobot_lfp.cli",
            "viz",
            "dataset",
            "--root",
            str(play_root),
            "--serve",
            "--grpc-port",
            str(grpc),
            "--web-port",
            str(web),
            *extra,
        ],
        env={**env, "PYTHONPATH": str(REPO), "PYTHONWARNINGS": "ignore"},
        capture_output=True,
        text=True,
        timeout=300,
    )


def _server_pid(proc) -> int:
    return int(proc.stdout.split("server pid ")[1].split(";")[0])


@pytest.fixture
def served(play_root, bin_dir, subprocess_env):
    grpc, web = _free_port(), _free_port()
    proc = _serve(play_root, bin_dir, subprocess_env, grpc, web)
    assert proc.returncode == 0, proc.stderr[-3000:]
    pid = _server_pid(proc)
    try:
        yield grpc, web, proc
    finally:
        os.killpg(pid, signal.SIGTERM)  # the server's own process group


def test_serve_listens_on_loopback_only(served):
    grpc, web, proc = served
    deadline = time.time() + 20
    while not (_listening(grpc) and _listening(web)) and time.time() < deadline:
        time.sleep(0.2)
    assert _listening(grpc) == {"127.0.0.1"} and _listening(web) == {"127.0.0.1"}, (_listening(grpc), _listening(web))
    assert "listening on 127.0.0.1" in proc.stdout


def test_a_busy_port_is_an_error_naming_it(served, play_root, bin_dir, subprocess_env):
    grpc, web, _ = served
    again = _serve(play_root, bin_dir, subprocess_env, grpc, _free_port())
    lines = again.stderr.strip().splitlines()
    assert again.returncode == 2 and len(lines) == 1, again.stderr[-3000:]
    assert f"--grpc-port {grpc}: 127.0.0.1:{grpc} is already in use" in lines[0]
    assert "server pid" not in again.stdout
    again = _serve(play_root, bin_dir, subprocess_env, _free_port(), web)
    assert again.returncode == 2 and f"--web-port {web}: 127.0.0.1:{web} is already in use" in again.stderr


def test_bind_must_be_an_address(play_root, bin_dir, subprocess_env):
    proc = _serve(play_root, bin_dir, subprocess_env, _free_port(), _free_port(), "--bind", "everywhere")
    assert proc.returncode == 2 and "--bind 'everywhere': expected an IP address" in proc.stderr, proc.stderr[-3000:]


def test_an_address_other_machines_reach_is_warned_about():
    from lerobot_lfp.viz.rerun_sinks import check_bind

    with pytest.warns(UserWarning, match="--bind 0.0.0.0: the rerun servers accept connections from other machines"):
        check_bind("0.0.0.0")
    import warnings

    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        check_bind("127.0.0.1")
    assert not seen  # loopback: nothing to warn about
