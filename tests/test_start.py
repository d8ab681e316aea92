"""How a run starts: the start mode by backend, the console's deadman by default, the start-up refusals, and the
limp start after a run that ended on a fault (the service's restart rule)."""

import math

import numpy as np
import pytest
import yaml

from stoch_pi.config import RunOptions
from stoch_pi.control.telemetry import read_telemetry
from stoch_pi.data import emulated_calibration
from tests.conftest import needs_pybullet, stoch_pi


def test_a_real_robot_stands_by_default_and_a_listening_console_has_a_deadman():
    """``run --backend hardware`` walked the moment it started, and a console that quit left it walking."""
    assert RunOptions(backend="hardware").start_mode() == "stand"
    assert RunOptions(backend="sim").start_mode() == "walk"
    assert RunOptions(backend="hardware", mode="walk").start_mode() == "walk"
    assert RunOptions(listen="127.0.0.1:7600").console_deadman_s() == 2.0
    assert RunOptions(listen="127.0.0.1:7600", deadman_s=0.0).console_deadman_s() is None
    assert RunOptions(listen="127.0.0.1:7600", deadman_s=0.5).console_deadman_s() == 0.5


def test_the_run_logs_its_console_deadman(tmp_path):
    proc = stoch_pi("run", "--backend", "null", "--seconds", "0.2", "--listen", "127.0.0.1:0")
    assert proc.returncode == 0 and "(deadman 2 s)" in proc.stderr, proc.stderr
    proc = stoch_pi("run", "--backend", "null", "--seconds", "0.2", "--listen", "127.0.0.1:0", "--deadman", "0")
    assert proc.returncode == 0 and "(deadman off)" in proc.stderr, proc.stderr


def _tilted(deg):
    half = math.radians(deg) / 2
    from stoch_pi.hal.base import ImuSample

    return ImuSample(quaternion=np.array([math.cos(half), math.sin(half), 0, 0]), gyro=np.zeros(3), accel=np.zeros(3))


@pytest.mark.parametrize("mode", ["walk", "stand", "rest"])
def test_the_start_mode_is_refused_like_a_console_command_while_the_robot_is_tilted(synthetic_library, mode):
    """37 deg of tilt (under the 40 deg fault, over its 35 deg clearing level): a console ``walk`` is refused;
    the start's ``walk`` had powered the servos for 17 ticks before the robot toppled."""
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.hal.null import NullBackend
    from stoch_pi.run import _start

    backend = NullBackend(rate_hz=100.0)
    backend._imu = _tilted(37)
    rt = Runtime(backend, Controller(synthetic_library, "trot"))
    powered = []
    rt.observers.append(lambda record: powered.append(record.command.enabled))
    _start(rt, mode)
    rt.run(1.0)
    assert not any(powered) and rt.controller.mode is Mode.LIMP
    backend._imu = _tilted(0)  # upright: the same start is accepted
    rt2 = Runtime(backend, Controller(synthetic_library, "trot"))
    _start(rt2, mode)
    rt2.run(0.5)
    assert backend.enabled


def _knee_encoder_off(tmp_path):
    """The emulated robot's calibration with the LF knee's encoder zero 42 deg off (glued on crooked)."""
    data = yaml.safe_load(emulated_calibration().read_text())
    knee = data["joints"]["LF_knee"]
    knee["encoder_zero_count"] = (knee["encoder_zero_count"] + 120) % 1024
    bad = tmp_path / "crooked.yaml"
    bad.write_text(yaml.safe_dump(data))
    return bad


@needs_pybullet
def test_after_a_fault_exit_the_next_start_is_limp_until_an_operator_command(tmp_path, monkeypatch):
    """A run that ends on a fault leaves a marker in the state directory; the restarted service then comes up
    limp, not in its configured stand (Restart=on-failure had stood the robot up unattended, 3 times a minute)."""
    monkeypatch.setenv("STATE_DIRECTORY", str(tmp_path / "state"))
    (tmp_path / "state").mkdir()
    first = stoch_pi("run", "--backend", "emulated", "--calibration", _knee_encoder_off(tmp_path), "--seconds", "4",
                     "--json")  # fmt: skip
    assert first.returncode == 1 and (tmp_path / "state" / "fault-exit").exists(), first.stderr[-2000:]
    tel = tmp_path / "second.npz"
    second = stoch_pi("run", "--backend", "emulated", "--mode", "stand", "--seconds", "1", "--telemetry", tel)
    assert "the last run ended on a fault" in second.stderr and "starting limp" in second.stderr
    assert not read_telemetry(tel)["enabled"].any()
    assert (tmp_path / "state" / "fault-exit").exists()  # nobody has said otherwise yet


def test_the_marker_is_cleared_once_an_operator_powers_the_robot(tmp_path, synthetic_library):
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.hal.null import NullBackend
    from stoch_pi.run import FaultMarker

    (tmp_path / FaultMarker.NAME).write_text("bus: PCA9685 write failed twice\n")
    marker = FaultMarker(str(tmp_path))
    assert marker.pending and "PCA9685" in marker.reason()
    rt = Runtime(NullBackend(rate_hz=100.0), Controller(synthetic_library, "trot"), observers=[marker])
    rt.run(0.5)
    assert (tmp_path / FaultMarker.NAME).exists()
    rt.request_mode(Mode.STAND)  # what the console's `stand` does
    rt.run(0.5)
    assert not marker.pending and not (tmp_path / FaultMarker.NAME).exists()


@pytest.mark.parametrize(("result", "marked"), [("watchdog", True), ("signal", True), ("exit-code", True),
                                                ("success", False)])  # fmt: skip
def test_the_unit_marks_every_unclean_end_for_a_limp_restart(tmp_path, result, marked):
    """What the run cannot record itself (the watchdog's kill, a crash) the unit's ExecStopPost does: its shell
    line, as systemd would run it ($$ is systemd's escape for $), with the variables systemd gives it."""
    import re
    import subprocess

    from stoch_pi.data import shipped_dir

    unit = (shipped_dir("systemd") / "stoch-pi.service").read_text()
    line = re.search(r"^ExecStopPost=/bin/sh -c '(.*)'$", unit, re.M).group(1).replace("$$", "$")
    env = {"SERVICE_RESULT": result, "EXIT_CODE": "killed", "EXIT_STATUS": "ABRT", "STATE_DIRECTORY": str(tmp_path)}
    subprocess.run(["/bin/sh", "-c", line], env=env, check=True)
    marker = tmp_path / "fault-exit"
    assert marker.exists() == marked
    if marked:
        assert f"service {result} (killed ABRT)" in marker.read_text()
        marker.write_text("tilt: body tilted 70 deg\n")  # the run's own reason is kept, not overwritten
        subprocess.run(["/bin/sh", "-c", line], env=env, check=True)
        assert marker.read_text() == "tilt: body tilted 70 deg\n"


LAB_AND_SIMULATOR = ("sim_backend", "scipy", "matplotlib", "pybullet", "gymnasium", "torch")


@pytest.mark.parametrize("backend", ["null", "hardware"])
def test_what_the_robot_runs_loads_neither_the_simulator_nor_the_lab(backend):
    """``stoch-pi run`` on the robot: building the command line had imported sim_backend.lab.learn (and with it the
    simulator's modules). The hardware run ends at once off a Pi, after the imports it makes on one."""
    import subprocess
    import sys

    args = ["run", "--backend", backend, "--seconds", "0.1"]
    if backend == "hardware":
        args += ["--calibration", str(emulated_calibration())]
    code = (f"import sys\nfrom stoch_pi.cli import main\ncode = main({args!r})\n"
            f"print(sorted(m for m in sys.modules if m.split('.')[0] in {LAB_AND_SIMULATOR!r}))\n")  # fmt: skip
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.stdout.strip().splitlines()[-1] == "[]", proc.stdout + proc.stderr
