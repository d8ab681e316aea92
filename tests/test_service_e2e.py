"""End to end: ``stoch-pi run --backend sim --realtime --listen`` as a subprocess, driven over TCP and a pty."""

import json
import os
import pty
import select
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from tests.conftest import needs_pybullet

pytestmark = [needs_pybullet, pytest.mark.sim]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(tmp_path, *extra):
    port = _free_port()
    cmd = [sys.executable, "-m", "stoch_pi", "run", "--backend", "sim", "--realtime", "--mode", "stand",
           "--listen", f"127.0.0.1:{port}", "--telemetry", str(tmp_path / "t.npz"), "--json", *extra]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        try:
            sock = socket.create_connection(("127.0.0.1", port), timeout=1)
            return proc, port, sock, sock.makefile("rwb")
        except OSError:
            if proc.poll() is not None:
                raise AssertionError(proc.stderr.read()) from None
            time.sleep(0.1)
    proc.kill()
    raise AssertionError("the service did not open its console")


def _ask(f, line: str) -> dict:
    f.write(line.encode() + b"\n")
    f.flush()
    return json.loads(f.readline())


def _wait_for(f, key, value, timeout=10.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        status = _ask(f, "status")
        if status.get(key) == value:
            return status
        time.sleep(0.1)
    raise AssertionError(f"{key} never became {value}: {status}")


def test_switch_gaits_while_walking_then_sigterm_rests_and_exits_0_within_2_s(tmp_path):
    proc, _, sock, f = _start(tmp_path)
    try:
        _wait_for(f, "mode", "stand")
        assert _ask(f, "walk")["ok"]
        _wait_for(f, "mode", "walk")
        for gait in ("walk", "trot"):
            reply = _ask(f, f"gait {gait}")
            assert reply["ok"] and reply["gait"] == gait and reply["applied_tick"] > 0
            time.sleep(1.0)
            status = _ask(f, "status")
            assert status["gait"] == gait and status["mode"] == "walk" and status["fault"] is None
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=5)
        elapsed = time.monotonic() - t0
    finally:
        sock.close()
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert elapsed < 2.0, elapsed
    summary = json.loads(out.splitlines()[-1])
    assert summary["mode_at_end"] == "limp" and not summary["fell"]
    with np.load(tmp_path / "t.npz") as z:
        modes = [str(m) for m in z["modes"]]
        seen = {modes[i] for i in z["mode"]}
        assert {"stand", "walk", "rest", "limp"} <= seen  # rest, then limp, before the exit
        assert z["t"].size > 100


def test_a_non_loopback_console_without_a_token_refuses_to_start(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "stoch_pi", "run", "--backend", "null", "--listen", "0.0.0.0:7611", "--seconds", "1"],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert proc.returncode == 2 and "needs --token-file" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.slow  # ~4.5 s: a real-time runtime and a curses console, each in its own process
def test_the_keyboard_console_drives_the_robot_through_a_pty(tmp_path):
    proc, port, sock, f = _start(tmp_path)
    pid, fd = pty.fork()
    if pid == 0:  # the child: the keyboard console on the pty
        os.environ["TERM"] = "xterm"
        os.execv(sys.executable, [sys.executable, "-m", "stoch_pi", "console", f"127.0.0.1:{port}"])
    screen = b""

    def read_for(seconds):
        nonlocal screen
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            ready, _, _ = select.select([fd], [], [], 0.1)
            if ready:
                try:
                    screen += os.read(fd, 65536)
                except OSError:
                    return

    try:
        read_for(2.0)
        assert b"gaits:" in screen
        os.write(fd, b"w")
        _wait_for(f, "mode", "walk")
        os.write(fd, b"2")  # the second gait
        time.sleep(0.5)
        assert _ask(f, "status")["gait"] == _ask(f, "help")["gaits"][1]
        os.write(fd, b"s")
        _wait_for(f, "mode", "stand")
        read_for(0.5)
        assert b"mode stand" in screen
        os.write(fd, b"q")
        _, status = os.waitpid(pid, 0)
        assert os.waitstatus_to_exitcode(status) == 0
    finally:
        sock.close()
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=10)


@pytest.mark.parametrize("sig", [signal.SIGHUP, signal.SIGQUIT, signal.SIGINT])
def test_every_stop_signal_rests_limps_and_keeps_the_telemetry(tmp_path, sig):
    """A dropped ssh session (HUP) or Ctrl-\\ (QUIT) ends a walk as SIGTERM does, never at once."""
    tel = tmp_path / "t.npz"
    cmd = [sys.executable, "-m", "stoch_pi", "run", "--backend", "null", "--realtime", "--telemetry", str(tel),
           "--json"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 20
        while "mode walk" not in (line := proc.stderr.readline()):  # the log says when it walks
            assert line and time.monotonic() < deadline, "the run never walked"
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert json.loads(out.splitlines()[-1])["mode_at_end"] == "limp"
    with np.load(tel) as z:
        modes = [str(m) for m in z["modes"]]
        assert {"walk", "rest", "limp"} <= {modes[i] for i in z["mode"]}
        assert modes[z["mode"][-1]] == "limp"


def test_a_safety_fault_exits_1(tmp_path):
    from stoch_pi.data import shipped_dir

    template = shipped_dir("calibration") / "template.yaml"  # not the emulated robot's: its encoders read nonsense
    args = ["run", "--backend", "emulated", "--calibration", str(template), "--seconds", "1", "--json"]
    proc = subprocess.run(
        [sys.executable, "-m", "stoch_pi", *args],
        capture_output=True,
        text=True,
        timeout=60,
    )
    summary = json.loads(proc.stdout.splitlines()[-1])
    assert proc.returncode == 1 and summary["faults"][0]["kind"] == "sensor", proc.stderr
