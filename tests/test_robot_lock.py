"""One runtime per robot: a second run, calibrate or doctor on the robot (emulated included) is refused before
it opens anything, naming the holder; the first runtime never notices. The console's port is bound before the
backend opens."""

import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from stoch_pi.robot_lock import LOCK_NAME, lock_dir, robot_lock
from tests.conftest import needs_pybullet, stoch_pi


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ask(f, line: str) -> dict:
    f.write(line.encode() + b"\n")
    f.flush()
    return json.loads(f.readline())


@pytest.fixture
def holder():
    """``stoch-pi run --backend emulated`` standing, with its console: the runtime that has the robot."""
    port = _free_port()
    cmd = [sys.executable, "-m", "stoch_pi", "run", "--backend", "emulated", "--realtime", "--mode", "stand",
           "--listen", f"127.0.0.1:{port}"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 30
    while True:
        try:
            sock = socket.create_connection(("127.0.0.1", port), timeout=2)
            break
        except OSError:
            if proc.poll() is not None or time.monotonic() > deadline:
                proc.kill()
                raise AssertionError(proc.stderr.read()) from None
            time.sleep(0.1)
    f = sock.makefile("rwb")
    yield proc, f, port
    sock.close()
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=10)


@needs_pybullet
def test_a_second_runtime_for_the_robot_is_refused_and_the_first_never_notices(holder, tmp_path):
    proc, f, port = holder
    deadline = time.monotonic() + 10
    while _ask(f, "status")["pose_move"] and time.monotonic() < deadline:
        time.sleep(0.1)
    before = _ask(f, "status")
    attempts = [
        ("run", "--backend", "emulated", "--seconds", "1"),
        ("run", "--backend", "emulated", "--seconds", "1", "--listen", f"127.0.0.1:{port}"),
        ("doctor", "--backend", "emulated"),
        ("calibrate", "--backend", "emulated", "--out", tmp_path / "cal.yaml"),
    ]
    for args in attempts:
        refused = stoch_pi(*args)
        assert refused.returncode == 2, (args, refused.stderr)
        assert len(refused.stderr.strip().splitlines()) == 1 and f"PID {proc.pid}" in refused.stderr, refused.stderr
        assert "stoch-pi run --backend emulated" in refused.stderr and "Traceback" not in refused.stderr
    assert not (tmp_path / "cal.yaml").exists()
    after = _ask(f, "status")
    assert after["faults"] == [] and after["mode"] == "stand" and after["loop"]["ticks"] > before["loop"]["ticks"]
    assert stoch_pi("run", "--backend", "sim", "--seconds", "0.2").returncode == 0  # simulations are not the robot


def test_the_lock_goes_with_its_holder_however_it_ends():
    """kill -9 leaves no stale lock: the kernel drops a flock with its holder."""
    code = "from stoch_pi.robot_lock import robot_lock\nwith robot_lock('test'):\n    print('held', flush=True)\n" \
           "    import time; time.sleep(60)\n"  # fmt: skip
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "held"
        with pytest.raises(ValueError, match=f"in use by PID {proc.pid}"), robot_lock("test"):
            pass
    finally:
        proc.kill()
        proc.wait()
    with robot_lock("test"):
        assert f"PID {os.getpid()}" in (lock_dir() / LOCK_NAME).read_text()


def test_the_lock_file_is_shared_by_every_user(tmp_path):
    """Made by the service's user, opened by an ssh session's: writable by all, never followed as a link."""
    with robot_lock("test"):
        path = lock_dir() / LOCK_NAME
        assert path.stat().st_mode & 0o777 == 0o666 and f"PID {os.getpid()}" in path.read_text()
    assert path.read_text() == ""
    path.unlink()
    path.symlink_to(tmp_path / "elsewhere")
    with pytest.raises(ValueError, match="lock file"), robot_lock("test"):
        pass
    assert not (tmp_path / "elsewhere").exists()


def test_the_console_port_is_bound_before_the_backend_opens(tmp_path):
    """A port already in use is refused before the hardware backend is opened (its open resets the chips): the
    error is the port's, not the missing Pi's."""
    from stoch_pi.data import emulated_calibration

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen(1)
        port = busy.getsockname()[1]
        proc = stoch_pi("run", "--backend", "hardware", "--calibration", emulated_calibration(), "--seconds", "1",
                        "--listen", f"127.0.0.1:{port}")  # fmt: skip
    assert proc.returncode == 2 and f"cannot listen on 127.0.0.1:{port}" in proc.stderr, proc.stderr
