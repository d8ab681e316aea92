"""One contract over every registered backend (as gpiozero runs one suite over every pin factory): what the
loop relies on, checked on each world the same way. And the registry's clear refusals."""

import subprocess
import sys

import numpy as np
import pytest

from stoch_pi.hal.base import Command
from stoch_pi.hal.registry import available_backends, open_backend
from tests.conftest import HAVE_PYBULLET, HAVE_SIM_DISTRIBUTION, needs_sim_distribution

# what each backend needs to open on a PC; the hardware backend is reached over emulated chips (it is what
# ``emulated`` drives), and on its own it must refuse cleanly (no Pi here)
OPENABLE = {"null": True, "sim": HAVE_PYBULLET, "emulated": HAVE_PYBULLET}


def test_every_registered_backend_is_covered_here():
    simulated = {"sim", "emulated"} if HAVE_SIM_DISTRIBUTION else set()  # registered by stoch-pi-sim
    assert set(available_backends()) == {"null", "hardware", *simulated}


@pytest.mark.parametrize("name", [n for n, ok in OPENABLE.items() if ok])
def test_the_backend_contract(name):
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library

    backend = open_backend(name, rate_hz=100.0)
    with backend:
        state = backend.read()
        assert state.q.shape == (8,) and state.q_valid.shape == (8,) and state.q_valid.dtype == bool
        assert np.linalg.norm(state.imu.quaternion) == pytest.approx(1.0, abs=1e-6)
        assert backend.period == pytest.approx(0.01)
        rt = Runtime(backend, Controller(load_library(default_gait_library()), "trot"))
        rt.request_mode(Mode.WALK)
        rt.run(2.0)
        assert rt.safety.faults == [] and rt.controller.mode is Mode.WALK
        backend.cut()  # never raises, needs no read
        backend.cut()
        backend.write(Command(q=np.zeros(8), enabled=False))
    backend.close()  # twice is fine


def test_the_hardware_backend_off_a_pi_is_one_clear_line():
    from stoch_pi.data import emulated_calibration

    args = ["run", "--backend", "hardware", "--calibration", str(emulated_calibration()), "--seconds", "1"]
    proc = subprocess.run(
        [sys.executable, "-m", "stoch_pi", *args],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    why = proc.stderr.strip().splitlines()[-1]  # without the pi extra, or with it (Blinka) on a machine with no SPI
    assert "needs a Raspberry Pi with the pi extra" in why or "/dev/spidev0.0 does not exist" in why, why


BLOCKED = "import sys; sys.modules[{mod!r}] = None; from stoch_pi.cli import main; sys.exit(main({argv!r}))"


@needs_sim_distribution
@pytest.mark.parametrize(
    ("missing", "argv", "expect"),
    [
        ("pybullet", ["run", "--backend", "emulated", "--seconds", "1"], "backend 'emulated' cannot load"),
        ("pybullet", ["run", "--backend", "sim", "--seconds", "1"], "backend 'sim' cannot load"),
    ],
)
def test_a_missing_extra_is_one_clear_line(tmp_path, missing, argv, expect):
    proc = subprocess.run([sys.executable, "-c", BLOCKED.format(mod=missing, argv=argv)], capture_output=True,
                          text=True, timeout=60, cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert expect in proc.stderr.strip().splitlines()[-1] and not (tmp_path / "x.yaml").exists()


def test_bench_without_the_servo_driver_skips_that_figure():
    from stoch_pi.bench import bench_servo_writes

    code = "import sys; sys.modules['adafruit_pca9685'] = None; from stoch_pi.bench import bench_servo_writes; " \
           "print(bench_servo_writes(1, 10))"  # fmt: skip
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and "skipped: needs the pi extra" in proc.stdout, proc.stderr
    assert bench_servo_writes(1, 10)["servo_block_i2c_transactions"] == 1  # with the driver: measured


@needs_sim_distribution
def test_the_calibration_tool_finds_its_rig_through_the_registry():
    """calibrate --backend emulated without pybullet: the registry's one line, not an import traceback."""
    code = (
        "import sys; sys.modules['pybullet'] = None\n"
        "from stoch_pi.calibration_tool.tool import open_rig\nfrom stoch_pi.calibration import load_calibration\n"
        "from stoch_pi.data import shipped_dir\nfrom stoch_pi.errors import InputError\n"
        "try:\n    open_rig('emulated', load_calibration(shipped_dir('calibration') / 'template.yaml'), None)\n"
        "except InputError as exc:\n    print(exc)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and "backend 'emulated' cannot load" in proc.stdout, proc.stderr
