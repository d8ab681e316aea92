"""Telemetry that survives: streamed as the run goes, readable after a kill -9, flat in memory, capped on disk,
checked before anything moves, and never replacing a previous file with nothing."""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from stoch_pi.control.telemetry import Telemetry, partial_path, read_telemetry
from stoch_pi.soak import rss_mb
from tests.conftest import stoch_pi


def test_a_kill_9_loses_at_most_the_last_two_seconds(tmp_path):
    from sim_backend.lab.kmp.log import load_log

    tel = tmp_path / "run.npz"
    cmd = [sys.executable, "-m", "stoch_pi", "run", "--backend", "null", "--realtime", "--telemetry", str(tel)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        while "mode stand" not in (line := proc.stderr.readline()):  # logged at the first tick
            assert line, "the run never ticked"
        first_tick = time.monotonic()
        time.sleep(3.0)
        alive = time.monotonic() - first_tick
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not tel.exists()  # the run never ended: what there is, is in the stream
    data = read_telemetry(partial_path(tel))
    assert data["t"][-1] >= alive - 2.0, (data["t"][-1], alive)
    assert np.all(np.diff(data["t"]) > 0) and data["q"].shape[1] == 8
    log = load_log(partial_path(tel))  # kmp extract and telemetry plot read it as it is
    assert log.q.shape == data["q"].shape


def test_a_torn_last_row_is_left_out_and_a_leftover_stream_is_kept_at_the_next_start(tmp_path):
    path = tmp_path / "run.npz"
    tel = Telemetry(path, ["trot"], flush_s=60)
    record = _record()
    for k in range(50):
        record.t = 0.01 * k
        tel(record)
    tel.flush()
    with open(partial_path(path), "ab") as f:
        f.write(b"\x00" * 100)  # half a row: the process died mid-write
    assert read_telemetry(partial_path(path))["t"].size == 50
    tel._file.close()  # as a kill -9 would leave it: no close()
    Telemetry(path, ["trot"]).close()  # the next run: nothing recorded, the crashed run's stream kept
    kept = list(tmp_path.glob("run.crashed-*.npz"))
    assert len(kept) == 1 and read_telemetry(kept[0])["t"].size == 50
    assert not path.exists() and not partial_path(path).exists()


def _record():
    """A tick's record as the loop hands it to its observers (the telemetry reads nothing else)."""
    from stoch_pi.control.controller import Mode
    from stoch_pi.control.loop import TickRecord
    from stoch_pi.hal.base import Command, State, level_imu

    state = State(t=0.0, q=np.zeros(8), q_valid=np.ones(8, bool), imu=level_imu())
    return TickRecord(state=state, command=Command(q=np.zeros(8)), mode=Mode.WALK, gait="trot")


def test_the_stream_is_capped_on_disk_and_keeps_the_latest_rows(tmp_path):
    path = tmp_path / "run.npz"
    row_bytes = 8 * 45
    tel = Telemetry(path, ["trot"], capacity=1024, flush_s=60, max_bytes=200 * row_bytes)
    record = _record()
    for k in range(5000):
        record.t = 0.01 * k
        tel(record)
        if k % 50 == 49:
            tel.flush()
            on_disk = sum(p.stat().st_size for p in tmp_path.glob("run.npz.partial*"))
            assert on_disk <= 200 * row_bytes + 2 * 4096, on_disk  # two halves, each with its header
    assert tel.close() == path
    t = read_telemetry(path)["t"]
    assert t[-1] == pytest.approx(49.99) and 100 <= t.size <= 200 and np.all(np.diff(t) > 0)


def test_memory_stays_flat_over_a_long_run(tmp_path):
    """6 simulated minutes at 200 Hz (72 000 ticks): rows kept in memory would have grown ~26 MB."""
    from stoch_pi.control.controller import Controller
    from stoch_pi.control.loop import Runtime
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library
    from stoch_pi.hal.null import NullBackend

    tel = Telemetry(tmp_path / "run.npz", ["trot"])  # lockstep outruns the 1 s writer: it must not lap
    rt = Runtime(NullBackend(rate_hz=200.0), Controller(load_library(default_gait_library()), "trot"), observers=[tel])
    rt.controller.request_mode("walk")
    rt.run(60.0)
    rss0 = rss_mb()  # resident now, not the peak: an earlier test's peak would hide any growth here
    rt.run(300.0)
    grown_mb = rss_mb() - rss0
    tel.flush()
    assert grown_mb < 8, grown_mb
    assert tel.lapped == 0 and read_telemetry(partial_path(tmp_path / "run.npz"))["t"].size == rt.ticks
    tel._stop.set()


def test_a_failed_start_never_replaces_the_previous_file(tmp_path):
    import socket

    previous = tmp_path / "run.npz"
    np.savez(previous, t=np.arange(3.0))
    before = previous.read_bytes()
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        proc = stoch_pi("run", "--backend", "null", "--listen", f"127.0.0.1:{port}", "--telemetry", previous)
    assert proc.returncode == 2 and "cannot listen" in proc.stderr
    assert previous.read_bytes() == before and not partial_path(previous).exists()


@pytest.mark.parametrize("where", ["/proc/x.npz", "DIR"])
def test_a_bad_telemetry_path_is_bad_input_before_anything_moves(tmp_path, where):
    path = tmp_path if where == "DIR" else where
    proc = stoch_pi("run", "--backend", "null", "--seconds", "1", "--telemetry", path, "--json")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "telemetry" in proc.stderr
    assert "mode stand" not in proc.stderr and not proc.stdout


def test_a_completed_run_leaves_one_npz_and_no_stream(tmp_path):
    tel = tmp_path / "run.npz"
    proc = stoch_pi("run", "--backend", "null", "--seconds", "2", "--telemetry", tel, "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.splitlines()[-1])["ticks"] > 150
    data = read_telemetry(tel)
    assert data["t"].size > 150 and int(data["dropped"]) == 0 and not partial_path(tel).exists()


def test_a_conversion_killed_half_way_leaves_no_temp_file_after_the_next_start(tmp_path):
    stale = tmp_path / ".run.npz.abc123.tmp"
    stale.write_bytes(b"")  # what a kill -9 during the final .npz write leaves
    Telemetry(tmp_path / "run.npz", ["trot"]).close()
    assert not stale.exists()


def _recorded(path, rows=50, **kwargs):
    tel = Telemetry(path, ["trot"], flush_s=60, **kwargs)
    record = _record()
    for k in range(rows):
        record.t = 0.01 * k
        tel(record)
    tel.flush()
    return tel


def _disk_full(*args, **kwargs):
    import errno

    raise OSError(errno.ENOSPC, "No space left on device")


def test_a_disk_that_fills_mid_run_keeps_the_rows_so_far_and_close_does_not_raise(tmp_path, monkeypatch, caplog):
    """The stream's writes start failing (the kernel's /dev/full gives ENOSPC), then the conversion at the end
    has no room either: close() had ended the run in a traceback. Now one log line, and the stream stays."""
    path = tmp_path / "run.npz"
    tel = _recorded(path)
    tel._file = open("/dev/full", "wb")  # noqa: SIM115 - from here on, every write finds the disk full
    record = _record()
    for _ in range(20):
        tel(record)
    tel.flush()
    monkeypatch.setattr(np, "savez_compressed", _disk_full)
    assert tel.close() is None and tel.dropped == 20
    assert read_telemetry(partial_path(path))["t"].size == 50 and not path.exists()
    assert any("telemetry kept as" in r.getMessage() for r in caplog.records)


def test_a_leftover_stream_on_a_full_disk_is_renamed_not_a_traceback(tmp_path, monkeypatch):
    path = tmp_path / "run.npz"
    _recorded(path)._file.close()  # killed
    monkeypatch.setattr(np, "savez_compressed", _disk_full)
    Telemetry(path, ["trot"]).close()
    kept = list(tmp_path.glob("run.crashed-*.partial"))
    assert len(kept) == 1 and read_telemetry(kept[0])["t"].size == 50


def test_a_second_run_on_a_live_stream_is_refused_and_the_stream_kept(tmp_path):
    """It had taken the live stream for a crashed run's, converted and deleted it under the first run."""
    path = tmp_path / "run.npz"
    live = _recorded(path)
    with pytest.raises(ValueError, match="a running stoch-pi is writing this telemetry"):
        Telemetry(path, ["trot"])
    assert read_telemetry(partial_path(path))["t"].size == 50 and not list(tmp_path.glob("*.crashed-*"))
    assert live.close() == path and read_telemetry(path)["t"].size == 50


def test_a_dangling_symlink_for_the_stream_is_refused_and_its_target_not_made(tmp_path):
    path = tmp_path / "run.npz"
    partial_path(path).symlink_to(tmp_path / "elsewhere")
    proc = stoch_pi("run", "--backend", "null", "--seconds", "0.1", "--telemetry", path)
    assert proc.returncode == 2 and "symbolic link" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "elsewhere").exists()


def test_a_read_only_file_system_is_one_line(tmp_path):
    """A real read-only mount (a private mount namespace; skipped where one cannot be made)."""
    import shutil

    if shutil.which("unshare") is None:
        pytest.skip("unshare (util-linux) is not installed")
    ro = tmp_path / "ro"
    ro.mkdir()
    probe = subprocess.run(["unshare", "-rm", "true"], capture_output=True)
    if probe.returncode:
        pytest.skip(f"no mount namespace here: {probe.stderr.decode().strip()}")
    run = f"mount -t tmpfs -o ro none {ro} && exec {sys.executable} -m stoch_pi run --backend null --seconds 0.1 " \
          f"--telemetry {ro}/run.npz"  # fmt: skip
    proc = subprocess.run(["unshare", "-rm", "sh", "-c", run], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "Read-only file system" in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
