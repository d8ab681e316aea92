"""Calibration: the file check, the maths, and the interactive session recovering a hidden calibration."""

import math
import os
import pty
import re
import select
import sys
import time

import numpy as np
import pytest
import yaml

from stoch_pi import robot
from stoch_pi.calibration import load_calibration, save_calibration
from stoch_pi.calibration_tool.fit import fit_sweep, from_sweep, unwrap_counts
from stoch_pi.data import shipped_dir
from stoch_pi.errors import InputError
from tests.calibration_person import Person, read
from tests.conftest import needs_pybullet, stoch_pi

ZERO_TOL_US = 6.0  # about 0.5 deg
SCALE_TOL = 0.03
ENCODER_TOL_COUNTS = 2


@pytest.mark.parametrize("name", ["template.yaml", "emulated.yaml"])
def test_check_accepts_the_shipped_files(name):
    proc = stoch_pi("calibrate", "--check", shipped_dir("calibration") / name)
    assert proc.returncode == 0, proc.stderr
    assert "LF_hip" in proc.stdout and "prescale" in proc.stdout


BREAKAGES = {
    "format": (lambda d: d.update(format="stoch-calibration/0"), "format"),
    "missing joint": (lambda d: d["joints"].pop("RH_knee"), "missing joint"),
    "unknown joint": (lambda d: d["joints"].update(tail={}), "unknown joint"),
    "duplicate channel": (lambda d: d["joints"]["LF_knee"].update(channel=0), "already used by LF_hip"),
    "channel range": (lambda d: d["joints"]["LF_knee"].update(channel=16), "0..15"),
    "short pulse": (lambda d: d["joints"]["LH_hip"].update(min_us=150), "min_us"),
    "zero outside range": (lambda d: d["joints"]["LH_hip"].update(zero_us=2400), "zero_us"),
    "no direction": (lambda d: d["joints"]["RF_hip"].pop("us_per_rad"), "us_per_rad: missing"),
    "tiny gain": (lambda d: d["joints"]["RF_hip"].update(us_per_rad=3), "at least 50"),
    "encoder direction": (lambda d: d["joints"]["RF_hip"].update(encoder_direction=0), "one of 1, -1"),
    "encoder direction float": (lambda d: d["joints"]["RF_hip"].update(encoder_direction=1.0), "one of 1, -1"),
    "narrow pulse range": (lambda d: d["joints"]["LH_knee"].update(min_us=1480, max_us=1520), "safe range"),
    "encoder zero": (lambda d: d["joints"]["RF_hip"].update(encoder_zero_count=1024), "0..1023"),
    "frequency": (lambda d: d["pwm"].update(frequency_hz=5000), "pwm.frequency_hz"),
    "min above max": (lambda d: d["joints"]["LF_hip"].update(min_us=2000, max_us=1000), "below max_us"),
    # a misspelled key is refused with the nearest valid one (it had fallen back to the default silently)
    "misspelled direction": (lambda d: d["joints"]["RF_knee"].update(encoder_directon=-1),
                             "joints.RF_knee.encoder_directon: unknown key; did you mean 'encoder_direction'"),
    "misspelled zero": (lambda d: d["joints"]["LF_hip"].update(encoder_zero_cnt=3),
                        "did you mean 'encoder_zero_count'"),
    "misspelled clock": (lambda d: d["pwm"].update(refrence_clock_hz=25e6),
                         "pwm.refrence_clock_hz: unknown key; did you mean 'reference_clock_hz'"),
    "extra top-level key": (lambda d: d.update(notes="hip re-glued"), "notes: unknown key; known: format"),
}  # fmt: skip


@pytest.mark.parametrize("kind", list(BREAKAGES))
def test_check_rejects_each_kind_of_broken_file(tmp_path, kind):
    data = yaml.safe_load((shipped_dir("calibration") / "template.yaml").read_text())
    edit, match = BREAKAGES[kind]
    edit(data)
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data))
    proc = stoch_pi("calibrate", "--check", bad)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and str(bad) in proc.stderr
    with pytest.raises(InputError, match=match):
        load_calibration(bad)


TEXT_BREAKAGES = {  # what a YAML round trip cannot express
    "duplicate us_per_rad": (  # the same value with the other sign, as a careless edit leaves it
        lambda t: re.sub(r"( +)us_per_rad: (\S+)\n", r"\g<0>\1us_per_rad: -\2\n", t, count=1),
        "duplicate key 'us_per_rad'",
    ),
    "duplicate joint block": (
        lambda t: t.replace("joints:\n", "joints:\n  LF_hip: {channel: 0}\n", 1),
        "duplicate key 'LF_hip'",
    ),
    "alias": (lambda t: t.replace("channel: 1\n", "channel: &c 1\n", 1) + "x: *c\n", "aliases"),
    "not UTF-8": (lambda t: t.replace("# ", "# \udcff", 1), "not UTF-8"),
}


@pytest.mark.parametrize("kind", list(TEXT_BREAKAGES))
def test_check_rejects_what_yaml_would_silently_accept(tmp_path, kind):
    text = (shipped_dir("calibration") / "emulated.yaml").read_text()
    edit, match = TEXT_BREAKAGES[kind]
    bad = tmp_path / "bad.yaml"
    bad.write_bytes(edit(text).encode("utf-8", "surrogateescape"))
    proc = stoch_pi("calibrate", "--check", bad)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and match in proc.stderr


def test_saving_is_atomic_and_keeps_the_previous_file(tmp_path):
    cal = load_calibration(shipped_dir("calibration") / "template.yaml")
    out = tmp_path / "c.yaml"
    save_calibration(cal, out, {"command": "test"})
    save_calibration(cal, out, {"command": "test again"})
    assert (tmp_path / "c.yaml.bak").exists() and "test again" in out.read_text()
    assert load_calibration(out).counts(np.zeros(8)).tolist() == cal.counts(np.zeros(8)).tolist()


def test_the_sweep_fit_recovers_scale_and_direction_across_the_encoder_wrap():
    pulses = np.linspace(1380, 1620, 9)
    truth_gain, truth_dir = -650.0, 1  # a mirrored servo
    q = (pulses - 1500) / truth_gain
    counts = np.rint(1010 + truth_dir * q * 1024 / (2 * math.pi)) % 1024  # crosses 1023 -> 0
    fit = fit_sweep(pulses, counts)
    fit.check("X")
    cal = from_sweep(3, 1500, 1010, fit, servo_positive=False, min_us=700, max_us=2300)
    assert cal.us_per_rad == pytest.approx(truth_gain, rel=0.01) and cal.encoder_direction == truth_dir
    assert unwrap_counts(np.array([1020, 5])).tolist() == [1020, 1029]


def test_a_bad_sweep_is_refused():
    fit = fit_sweep(np.linspace(1400, 1600, 9), np.array([500, 530, 510, 560, 520, 600, 540, 650, 530]))
    with pytest.raises(InputError, match="does not fit a line"):
        fit.check("LF_hip")
    flat = fit_sweep(np.linspace(1400, 1600, 9), np.full(9, 500))
    with pytest.raises(InputError, match="moved only"):
        flat.check("LF_hip")


# ------------------------------------------------------------------ the session against a hidden robot


def _hidden(tmp_path):
    """A hidden true calibration: offsets, mirrored (reversed) joints, a few % of scale error."""
    from sim_backend.emulated import true_mounting

    truth = true_mounting(seed=7)
    path = tmp_path / "hidden.yaml"
    save_calibration(truth, path)
    return truth, path


def _assert_recovered(cal, truth, start):
    k = truth.reference_clock_hz / start.reference_clock_hz  # the file speaks in its own clock's microseconds
    for name in robot.JOINTS:
        a, b = truth.joints[name], cal.joints[name]
        assert b.zero_us == pytest.approx(a.zero_us * k, abs=ZERO_TOL_US), name
        assert b.us_per_rad == pytest.approx(a.us_per_rad * k, rel=SCALE_TOL), name
        assert abs((b.encoder_zero_count - a.encoder_zero_count + 512) % 1024 - 512) <= ENCODER_TOL_COUNTS, name
        assert b.encoder_direction == a.encoder_direction and b.channel == a.channel, name


@needs_pybullet
@pytest.mark.sim
def test_the_two_pose_session_recovers_a_hidden_calibration_and_walks_as_well(tmp_path):
    from sim_backend.emulated import EmulatedBackend
    from stoch_pi.calibration_tool.session import Session

    truth, _ = _hidden(tmp_path)
    start = load_calibration(shipped_dir("calibration") / "template.yaml")
    with EmulatedBackend(calibration=start, mounting=truth, on_stand=True) as rig:
        s = Session(rig, start_us=[start.joints[j].zero_us for j in robot.JOINTS], channels=start.channels)

        def wait(seconds):
            for _ in range(round(seconds / 0.02)):
                s.tick(0.02)

        person = Person(lambda keys: ([s.handle_key(k) for k in keys], wait(0.05)), s.lines, wait)
        while s.step != "done":
            person.calibrate_joint(s.kind, auto=False)
    cal = s.calibration(start.frequency_hz, start.reference_clock_hz)
    _assert_recovered(cal, truth, start)
    # the hidden robot walks on the tool's calibration as well as on its own
    measured, own = _walk(truth, cal), _walk(truth, truth)
    assert not measured["fell"] and measured["faults"] == []
    # "as well": at least 80 % of the distance (the trot has a fast and a slow regime, and which one it falls
    # into depends on small details of the start: here the measured calibration lands in the fast one)
    assert measured["distance_m"] >= 0.8 * own["distance_m"], (measured, own)


def _walk(mounting, calibration, seconds=10.5):
    from sim_backend.emulated import EmulatedBackend
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.control.odometry import TruthTracker
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library

    with EmulatedBackend(calibration=calibration, mounting=mounting) as backend:
        truth = TruthTracker(backend)
        rt = Runtime(backend, Controller(load_library(default_gait_library()), "trot"),
                     observers=[lambda *_: truth.after_tick()])  # fmt: skip
        rt.controller.request_mode(Mode.WALK)
        rt.run(seconds)
        return {"fell": truth.fell, "faults": rt.safety.status(), "distance_m": truth.distance()}


PTY_PACE = 16  # the emulated robot at 16x real time: the session's slews and settles, and the person, go faster


@needs_pybullet
@pytest.mark.sim
@pytest.mark.slow  # ~6 s: a whole session at a person's pace (the default run has the two-pose one, in-process)
def test_the_encoder_assisted_session_through_a_pty_recovers_it_and_reports_the_residual(tmp_path):
    import pyte

    truth, hidden = _hidden(tmp_path)
    out = tmp_path / "auto.yaml"
    screen = pyte.Screen(100, 30)
    stream = pyte.ByteStream(screen)
    pid, fd = pty.fork()
    if pid == 0:
        os.environ.update(TERM="xterm", LINES="30", COLUMNS="100")
        args = ["calibrate", "--backend", "emulated", "--auto", "--out", str(out), "--emulated-mounting", str(hidden)]
        os.execv(sys.executable, [sys.executable, "-m", "stoch_pi", *args, "--pace", str(PTY_PACE)])
    output = b""

    def pump(seconds):
        """Read the terminal for ``seconds``; False once the tool has closed it (exited)."""
        nonlocal output
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            ready, _, _ = select.select([fd], [], [], 0.05)
            if ready:
                try:
                    data = os.read(fd, 65536)
                except OSError:
                    return False
                if not data:
                    return False
                output += data
                stream.feed(data)
        return True

    def clock():
        """The emulated robot's time on the screen (None on a screen caught half drawn)."""
        t = read(screen.display, r"emulated robot at\s+(\d+\.\d+) s")
        return None if t is None else float(t)

    def wait(robot_seconds, within=30.0):
        """Wait ``robot_seconds`` of the robot's time as the screen shows it: a busy machine slows the robot
        (the tool steps at most 40 ms of it a frame), so a wait in our time would look at the robot too soon."""
        start, end = clock(), time.monotonic() + within
        while pump(0.01):  # until the tool exits (after q)
            now = clock()
            start = now if start is None else start
            if now is not None and now >= start + robot_seconds:
                return
            assert time.monotonic() < end, f"the robot's clock stood still for {within} s: {screen.display}"

    def press(keys):
        os.write(fd, keys.replace("\n", "\r").encode())
        wait(0.05)

    person = Person(press, lambda: list(screen.display), wait)
    try:

        def shown(text, within=10.0):  # as a person waits for the screen to change (a busy machine is slow)
            end = time.monotonic() + within
            while not any(text in line for line in screen.display) and time.monotonic() < end:
                pump(0.05)
            return any(text in line for line in screen.display)

        for name in robot.JOINTS:
            assert shown(f": {name}"), screen.display
            person.calibrate_joint(name.split("_")[1], auto=True)
        assert shown("all joints done"), screen.display
        press("q")
        end = time.monotonic() + 10.0
        while pump(0.1) and time.monotonic() < end:
            pass
        _, status = os.waitpid(pid, 0)
    except BaseException:
        os.kill(pid, 9)
        raise
    assert os.waitstatus_to_exitcode(status) == 0, output[-2000:]
    assert b"encoder fit residual" in output
    start = load_calibration(shipped_dir("calibration") / "template.yaml")
    cal = load_calibration(out)
    _assert_recovered(cal, truth, start)
    residuals = yaml.safe_load(out.read_text())["provenance"]["fit_residual_counts"]
    assert set(residuals) == set(robot.JOINTS) and max(residuals.values()) < 2.0


def test_the_backup_never_leaves_the_target_missing(tmp_path, monkeypatch):
    """Every rename on the way keeps the calibration file in place: a crash at any step leaves it readable."""
    from stoch_pi.fileio import write_atomic

    target = tmp_path / "robot.yaml"
    target.write_text("old\n")
    real_replace = os.replace
    seen = []

    def checking_replace(src, dst):
        seen.append(target.exists())
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", checking_replace)
    write_atomic(target, "new\n", backup=True)
    assert seen and all(seen) and target.read_text() == "new\n"
    assert (tmp_path / "robot.yaml.bak").read_text() == "old\n"


def test_saves_killed_midway_leave_nothing_behind_the_next_save(tmp_path):
    """SIGKILL at random moments of a calibration save, 20 times (the issue counted 162 stray temporary and
    backup files after 150): the next save clears what they left, and the file is whole throughout."""
    import signal
    import subprocess
    import sys
    import time

    from stoch_pi.calibration import save_calibration

    out = tmp_path / "robot.yaml"
    cal = load_calibration(shipped_dir("calibration") / "emulated.yaml")
    save_calibration(cal, out)
    code = ("import sys\nfrom stoch_pi.calibration import load_calibration, save_calibration\n"
            f"cal = load_calibration({str(shipped_dir('calibration') / 'emulated.yaml')!r})\n"
            "print('ready', flush=True)\nwhile True:\n    save_calibration(cal, sys.argv[1])\n")  # fmt: skip
    rng = np.random.default_rng(0)
    for _ in range(20):
        proc = subprocess.Popen([sys.executable, "-c", code, str(out)], stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(float(rng.uniform(0.0, 0.05)))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        load_calibration(out)  # never half a file
    save_calibration(cal, out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["robot.yaml", "robot.yaml.bak"]


def test_a_backup_that_is_already_the_file_leaves_no_link_behind(tmp_path):
    """A save killed between its backup and its rename leaves robot.yaml and robot.yaml.bak one file (two links):
    the next backup's rename onto it then does nothing, and its temporary link had stayed."""
    import os

    from stoch_pi.calibration import save_calibration

    out = tmp_path / "robot.yaml"
    cal = load_calibration(shipped_dir("calibration") / "emulated.yaml")
    save_calibration(cal, out)
    (tmp_path / "robot.yaml.bak").unlink(missing_ok=True)
    os.link(out, tmp_path / "robot.yaml.bak")  # as the killed save left them
    save_calibration(cal, out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["robot.yaml", "robot.yaml.bak"]
