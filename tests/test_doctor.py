"""``stoch-pi doctor`` against the emulated robot: all well, then one fault at a time injected into a chip."""

import pytest

from tests.conftest import needs_pybullet, stoch_pi

pytestmark = needs_pybullet


def test_on_the_emulated_robot_every_check_passes():
    proc = stoch_pi("doctor", "--backend", "emulated")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    for name in ("python", "calibration", "PCA9685 at 0x40", "MPU-9150 at 0x68", "gyro at rest", "encoders",
                 "service unit"):  # fmt: skip
        assert name in proc.stdout
    assert "[FAIL]" not in proc.stdout and "all checks passed" in proc.stdout


def _break_imu(rig):
    rig.mpu.regs[0x75] = 0x71


def _break_encoder(rig):
    rig.chain[5].corrupt_parity = True


def _break_pca(rig):
    rig.i2c.devices.pop(0x40)


@pytest.mark.parametrize(
    ("inject", "check", "says"),
    [
        (_break_imu, "MPU-9150 at 0x68", "WHO_AM_I 0x71"),
        (_break_encoder, "encoders (8 on SPI)", "LH_knee invalid frame"),
        (_break_pca, "PCA9685 at 0x40", "no answer"),
    ],
)
def test_an_injected_fault_is_a_fail_with_advice(inject, check, says):
    from sim_backend.emulated import EmulatedBackend
    from stoch_pi.data import emulated_calibration
    from stoch_pi.doctor import FAIL, all_passed, run_doctor

    with EmulatedBackend() as rig:
        inject(rig)
        checks = run_doctor("emulated", emulated_calibration(), rig=rig)
    failed = [c for c in checks if c.verdict == FAIL]
    assert [c.name for c in failed] == [check] and says in failed[0].detail and failed[0].advice
    assert not all_passed(checks)


def test_a_calibration_for_another_robot_fails_the_encoder_check():
    from stoch_pi.data import shipped_dir

    proc = stoch_pi("doctor", "--backend", "emulated", "--calibration", shipped_dir("calibration") / "template.yaml")
    assert proc.returncode == 1 and "[FAIL] encoders" in proc.stdout and "encoder_zero_count" in proc.stdout


def test_without_a_calibration_the_chips_are_still_probed(tmp_path):
    from stoch_pi.doctor import FAIL, run_doctor

    checks = run_doctor("emulated", tmp_path / "none.yaml")
    by_name = {c.name: c for c in checks}
    assert by_name["calibration"].verdict == FAIL and "does not exist" in by_name["calibration"].detail
    assert by_name["MPU-9150 at 0x68"].verdict == "ok" and by_name["encoders (8 on SPI)"].verdict == "ok"


def test_a_gyro_that_is_not_at_rest_is_a_warning_that_says_what_it_costs():
    """A shaking robot (a gyro noisier than a still one's) cannot have its offset measured: walking would not
    hold its heading. A warning, not a failure: the robot walks, open loop."""
    from sim_backend.emulated import EmulatedBackend
    from stoch_pi.data import emulated_calibration
    from stoch_pi.doctor import WARN, all_passed, run_doctor

    with EmulatedBackend() as rig:
        rig.mpu.noise_lsb = (30.0, 300.0)  # ~2.3 deg/s RMS
        checks = run_doctor("emulated", emulated_calibration(), rig=rig)
    gyro = {c.name: c for c in checks}["gyro at rest"]
    assert gyro.verdict == WARN and "moved while it was measured" in gyro.detail and "open loop" in gyro.advice
    assert all_passed(checks)


def test_the_phone_page_and_the_gamepad_are_reported_as_the_configuration_sets_them(tmp_path):
    from stoch_pi.config import RunOptions
    from stoch_pi.console.tcp import parse_listen
    from stoch_pi.doctor import FAIL, OK, WARN, consoles, web_check

    config = tmp_path / "config.yaml"
    config.write_text("web: 127.0.0.1:8080\ngamepad: auto\n")
    web = next(c for c in consoles(config) if c.name == "phone page")
    assert web.verdict == OK and web.detail == "http://127.0.0.1:8080/"
    pad = next(c for c in consoles(config) if c.name == "gamepad")
    assert pad.verdict in (OK, WARN) and pad.detail  # OK where a known controller is connected
    config.write_text("web: [nope]\n")
    assert consoles(config)[0].verdict == FAIL and "web" in consoles(config)[0].detail
    assert web_check(RunOptions(), parse_listen).detail.startswith("off")
