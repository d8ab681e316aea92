"""The real drivers (adafruit PCA9685, our EMS22A and MPU-9150 code) against register-level chip emulators."""

import math
import struct

import numpy as np
import pytest

from sim_backend.chips.ems22a import COF, LIN, MAG_DEC, MAG_INC, OCF, EMS22AChip, FakeSpiDev, make_frame
from sim_backend.chips.mpu9150 import FakeSMBus, MPU9150Chip
from sim_backend.chips.pca9685 import AI, FakeI2C, PCA9685Chip
from stoch_pi import robot
from stoch_pi.calibration import Calibration, JointCalibration
from stoch_pi.errors import FaultError, InputError
from stoch_pi.hal.base import Command
from stoch_pi.hal.ems22a import EncoderChain, frame_problem
from stoch_pi.hal.mpu9150 import Mpu9150
from stoch_pi.hal.pca9685 import ServoBank
from tests.conftest import needs_pybullet, stoch_pi


def _calibration(frequency_hz, channels=range(8)):
    joints = {
        name: JointCalibration(channel=ch, zero_us=1500.0, us_per_rad=1000.0 / math.pi * 2, min_us=500.0, max_us=2500.0)
        for name, ch in zip(robot.JOINTS, channels, strict=True)
    }
    return Calibration(joints, frequency_hz=frequency_hz)


def _bank(frequency_hz, channels=range(8)):
    chip = PCA9685Chip()
    bus = FakeI2C({0x40: chip})
    cal = _calibration(frequency_hz, channels)
    return chip, bus, cal, ServoBank(bus, cal.channels, cal.frequency_hz, cal.reference_clock_hz)


# ------------------------------------------------------------------------------------------------ PCA9685


def test_the_driver_init_sequence_leaves_the_chip_awake_with_auto_increment_at_the_prescale():
    chip, _, cal, _ = _bank(50.0)
    assert chip.regs[0xFE] == 121 == cal.prescale  # HARDWARE.md: 50 Hz -> 121
    assert chip.regs[0x00] & AI and chip.running
    assert chip.frequency_hz == pytest.approx(50.03, abs=0.01)


@pytest.mark.parametrize(
    ("hz", "prescale", "counts"),
    [(50.0, 121, (205, 307, 410)), (100.0, 60, (410, 615, 820)), (300.0, 19, (1250, 1875, 2500))],
)
def test_known_pulse_widths_give_the_counts_of_the_table(hz, prescale, counts):
    cal = _calibration(hz)
    assert cal.prescale == prescale
    per_rad = cal.joints["LF_hip"].us_per_rad
    for us, want in zip((1000.0, 1500.0, 2000.0), counts, strict=True):
        q = np.full(8, (us - 1500.0) / per_rad)
        assert cal.counts(q)[0] == want


def test_one_block_write_lands_in_the_right_registers():
    chip, bus, cal, bank = _bank(100.0)
    before = bus.counters.transactions
    q = np.linspace(-0.5, 0.5, 8)
    counts = cal.counts(q)
    bank.write_counts(counts)
    assert bus.counters.transactions - before == 1
    for ch, want in enumerate(counts):
        on, off = struct.unpack("<HH", chip.regs[0x06 + 4 * ch : 0x0A + 4 * ch])
        assert (on, off) == (0, want)
        assert chip.pulse_us(ch) == pytest.approx(want * 1e6 / chip.frequency_hz / 4096)
    assert chip.pulse_us(8) is None  # an unused channel stays off


def test_a_sparse_channel_map_writes_one_span_and_keeps_unused_channels_off():
    channels = [0, 1, 2, 3, 8, 9, 10, 11]
    chip, bus, cal, bank = _bank(100.0, channels)
    before = bus.counters.transactions
    bank.write_counts(cal.counts(np.zeros(8)))
    assert bus.counters.transactions - before == 1
    assert [chip.pulse_us(c) is None for c in (4, 5, 6, 7)] == [True] * 4
    assert chip.pulse_us(9) == pytest.approx(1500.0, abs=2.5)


def test_limp_turns_every_servo_output_fully_off():
    chip, _, cal, bank = _bank(100.0)
    bank.write_counts(cal.counts(np.zeros(8)))
    bank.limp()
    assert all(chip.pulse_us(c) is None for c in range(8))


def test_a_failed_write_is_retried_once_then_a_fault():
    chip, bus, cal, bank = _bank(100.0)
    bus.fail_writes = 1
    bank.write_counts(cal.counts(np.full(8, 0.1)))  # the retry succeeds
    assert chip.pulse_us(0) == pytest.approx(1500 + 0.1 * 2000 / math.pi, abs=2.5)
    bus.fail_writes = 2
    with pytest.raises(FaultError, match="failed twice"):
        bank.write_counts(cal.counts(np.zeros(8)))


def test_the_chip_blocks_prescale_writes_while_awake_and_wraps_the_pointer():
    chip = PCA9685Chip()
    chip.write(bytes([0x00, 0x00]))  # wake, AI off
    chip.write(bytes([0xFE, 50]))
    assert chip.regs[0xFE] == 0x1E and chip.prescale_writes_ignored == 1
    chip.write(bytes([0x00, AI]))
    chip.write(bytes([0x44, 1, 2, 3]))  # 0x44, 0x45, then wraps to 0x00 (MODE1)
    assert chip.regs[0x44] == 1 and chip.regs[0x45] == 2 and chip.regs[0x00] == 3
    with pytest.raises(OSError):
        chip.write(bytes([0x50, 0]))  # reserved: NACK


def test_without_auto_increment_a_multi_byte_write_hits_one_register():
    chip = PCA9685Chip()
    chip.write(bytes([0x00, 0x00]))
    chip.write(bytes([0x06, 1, 2, 3, 4]))
    assert chip.regs[0x06] == 4 and chip.regs[0x07] == 0


# ------------------------------------------------------------------------------------------------- EMS22A


def _chain(counts, mode=2):
    chips = [EMS22AChip(count=c) for c in counts]
    return chips, FakeSpiDev(chain=chips, mode=mode)


@pytest.mark.parametrize("mode", [0, 1, 2, 3])
def test_frames_for_known_angles_decode_exactly_in_every_spi_mode(mode):
    counts = [0, 1, 511, 512, 1023, 100, 700, 333]
    _, spi = _chain(counts, mode)
    enc = EncoderChain(spi)
    got, valid = enc.read()
    assert got.tolist() == counts and valid.all()
    assert enc.nbytes == 18 and spi.counters.transactions == 1


@pytest.mark.parametrize(
    ("flags", "kind"),
    [
        (0, "not_ready"),
        (OCF | COF, "cordic_overflow"),
        (OCF | MAG_INC | MAG_DEC, "magnet_range"),
        (OCF | LIN, "linearity"),
    ],
)
def test_each_invalid_frame_kind_is_rejected_and_counted(flags, kind):
    chips, spi = _chain([10] * 8)
    enc = EncoderChain(spi)
    enc.read()
    chips[3].flags = flags
    chips[3].count = 900
    counts, valid = enc.read()
    assert not valid[3] and valid[[0, 1, 2, 4, 5, 6, 7]].all()
    assert counts[3] == 10  # the last good value is kept
    assert enc.rejected[kind] == 1


def test_parity_errors_and_a_broken_chain_are_rejected():
    chips, spi = _chain([5] * 8)
    chips[0].corrupt_parity = True
    enc = EncoderChain(spi)
    _, valid = enc.read()
    assert not valid[0] and enc.rejected["parity"] == 1
    spi.stuck = 0xFF  # MISO stuck high: every frame fails, dummy bits read 1
    _, valid = enc.read()
    assert not valid.any()
    spi.stuck = 0x00
    _, valid = enc.read()
    assert not valid.any() and enc.rejected["not_ready"] >= 8


def test_frame_layout_and_parity():
    f = make_frame(0x2AA, OCF)
    assert f >> 6 == 0x2AA and frame_problem(f) is None
    assert frame_problem(0xFFFF) is not None and frame_problem(0x0000) == "not_ready"


# ------------------------------------------------------------------------------------------------ MPU-9150


@pytest.mark.parametrize("gyro_dps", [250, 500, 1000, 2000])
@pytest.mark.parametrize("accel_g", [2, 4, 8, 16])
def test_raw_to_si_scaling_is_exact_for_each_full_scale(gyro_dps, accel_g):
    chip = MPU9150Chip()
    bus = FakeSMBus({0x68: chip})
    imu = Mpu9150(bus, gyro_dps=gyro_dps, accel_g=accel_g, sleep=lambda s: None)
    lsb_g = {2: 16384, 4: 8192, 8: 4096, 16: 2048}[accel_g]
    lsb_dps = {250: 131.0, 500: 65.5, 1000: 32.8, 2000: 16.4}[gyro_dps]
    chip.accel = np.array([1000, -2000, 3000]) / lsb_g * 9.80665
    chip.gyro = np.radians(np.array([100, -50, 7]) / lsb_dps)
    accel, gyro, temp = imu.read()
    assert accel == pytest.approx(np.array([1000, -2000, 3000]) / lsb_g * 9.80665, rel=1e-12)
    assert gyro == pytest.approx(np.radians(np.array([100, -50, 7]) / lsb_dps), rel=1e-12)
    assert temp == pytest.approx(30.0, abs=0.01)
    assert bus.counters.transactions >= 7


def test_the_imu_driver_refuses_a_wrong_or_missing_chip():
    with pytest.raises(FaultError, match="no MPU-9150"):
        Mpu9150(FakeSMBus({}), sleep=lambda s: None)
    chip = MPU9150Chip()
    chip.regs[0x75] = 0x71
    with pytest.raises(FaultError, match="WHO_AM_I=0x71"):
        Mpu9150(FakeSMBus({0x68: chip}), sleep=lambda s: None)


def test_an_imu_read_is_retried_once_then_a_bus_error():
    from stoch_pi.errors import BusError

    class Flaky(FakeSMBus):
        fails = 0

        def read_i2c_block_data(self, *args, **kwargs):
            if self.fails:
                self.fails -= 1
                raise OSError(121, "NACK")
            return super().read_i2c_block_data(*args, **kwargs)

    bus = Flaky({0x68: MPU9150Chip()})
    imu = Mpu9150(bus, sleep=lambda s: None)
    bus.fails = 1
    assert imu.read() is not None and imu.failures == 1  # one failure: the retry reads it
    bus.stop_answering = True
    with pytest.raises(BusError, match="failed twice"):
        imu.read()


def test_a_burst_that_never_changes_is_frozen_data():
    from stoch_pi.hal.mpu9150 import FROZEN_SAMPLES

    noisy = MPU9150Chip(noise_lsb=(30.0, 3.0))
    imu = Mpu9150(FakeSMBus({0x68: noisy}), sleep=lambda s: None)
    assert all(imu.read() is not None for _ in range(3 * FROZEN_SAMPLES))  # a live chip's low bits move
    noisy.frozen = True  # the registers hold the last sample: the first frozen read is its first repeat
    samples = [imu.read() for _ in range(FROZEN_SAMPLES)]
    assert all(s is not None for s in samples[:-1]) and samples[-1] is None and imu.frozen == 1


def test_the_magnetometer_through_the_bypass():
    chip = MPU9150Chip()
    bus = FakeSMBus({0x68: chip})
    imu = Mpu9150(bus, magnetometer=True, sleep=lambda s: None)
    mag = imu.read_magnetometer()
    hx, hy, hz = chip.magnetometer.field_ut
    assert mag == pytest.approx([hy, hx, -hz], abs=0.3)  # one LSB is 0.3 uT


def test_the_orientation_filter_converges_to_the_tilt():
    from stoch_pi.hal.imu_filter import MadgwickIMU

    f = MadgwickIMU(gain=0.1)
    tilt = math.radians(20)
    accel = [0.0, 9.80665 * math.sin(tilt), 9.80665 * math.cos(tilt)]  # rolled 20 deg
    for _ in range(3000):
        q = f.update([0, 0, 0], accel, 0.005)
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    assert math.degrees(roll) == pytest.approx(20.0, abs=0.5)


@needs_pybullet
def test_pulse_widths_follow_the_prescale_the_driver_really_wrote(monkeypatch):
    """Drivers before 3.4.14 rounded PRE_SCALE one higher (1525 us on the wire for 1500 at 100 Hz); the backend
    reads the register back and computes counts from it, whatever the driver version did."""
    import adafruit_pca9685

    from sim_backend.emulated import EmulatedBackend

    def old_rounding(self, freq):
        prescale = int(self.reference_clock_speed / 4096.0 / freq + 0.5)  # no "- 1"
        old_mode = self.mode1_reg
        self.mode1_reg = (old_mode & 0x7F) | 0x10
        self.prescale_reg = prescale
        self.mode1_reg = old_mode
        self.mode1_reg = old_mode | 0xA0

    monkeypatch.setattr(adafruit_pca9685.PCA9685, "frequency", property(lambda self: 0.0, old_rounding))
    with EmulatedBackend() as backend:
        cal = backend.hardware.calibration
        from stoch_pi.calibration import prescale_for

        old = prescale_for(cal.frequency_hz, cal.reference_clock_hz) + 1
        assert backend.pca.regs[0xFE] == cal.prescale == old  # the chip has the old rounding, the maths follows
        j = cal.joints["LF_hip"]
        backend.hardware.write(Command(q=np.full(8, (1500.0 - j.zero_us) / j.us_per_rad)))
        true_us = backend.pca.pulse_us(j.channel) * backend.pca.oscillator_hz / cal.reference_clock_hz
        assert true_us == pytest.approx(1500.0, abs=cal.tick_us)


def test_the_output_enable_gpio_starts_high_and_follows_the_servo_bank(monkeypatch):
    """On a Pi, /OE is a GPIO through Blinka's digitalio: here a stand-in module records what the pin does."""
    import sys
    import types

    from stoch_pi.hal.hardware import gpio_output_enable

    values = []

    class Line:
        def __init__(self, pin):
            self.pin = pin

        def switch_to_output(self, value):
            values.append(value)

        @property
        def value(self):
            return values[-1]

        @value.setter
        def value(self, v):
            values.append(v)

    monkeypatch.setitem(sys.modules, "board", types.SimpleNamespace(D17=17))
    monkeypatch.setitem(sys.modules, "digitalio", types.SimpleNamespace(DigitalInOut=Line))
    enable = gpio_output_enable(17)
    assert values == [True]  # high = outputs off, from the first moment
    enable(True)
    enable(False)
    assert values == [True, False, True]
    from stoch_pi.errors import InputError

    with pytest.raises(InputError, match="no GPIO 40"):
        gpio_output_enable(40)


def test_a_bus_that_cannot_be_opened_is_one_line_naming_the_device_the_group_and_the_fix(tmp_path):
    """Through the real smbus2 (the Pi's I2C library): a missing device node (I2C not enabled) and a device the
    user may not open (not in the i2c group; made here as a file with no permissions, opened as nobody where
    the test runs as root) had been a FileNotFoundError or PermissionError traceback."""
    import os

    import smbus2

    from stoch_pi.hal.hardware import open_bus

    with pytest.raises(InputError, match=r"/dev/i2c-1 does not exist: I2C .* is not enabled \(sudo raspi-config"):
        open_bus("i2c", lambda: smbus2.SMBus(str(tmp_path / "i2c-1")))
    locked = tmp_path / "i2c-1"
    locked.write_bytes(b"")
    locked.chmod(0)
    root = os.geteuid() == 0
    try:
        if root:
            os.seteuid(65534)  # nobody: root opens any file
        with pytest.raises(InputError, match=r"/dev/i2c-1 .* permission denied; add this user to the 'i2c' group"):
            open_bus("i2c", lambda: smbus2.SMBus(str(locked)))
    finally:
        if root:
            os.seteuid(0)

    def blinka_without_i2c():  # what Blinka's busio.I2C raises on a Pi whose I2C is off
        raise ValueError("No Hardware I2C on (scl,sda)=(3, 2)\nValid I2C ports: ...")

    with pytest.raises(InputError, match=r"/dev/i2c-1 .*: No Hardware I2C on .*; is it enabled\? \(sudo raspi"):
        open_bus("i2c", blinka_without_i2c)


def test_a_control_rate_the_gaits_are_not_made_for_is_refused():
    """--rate 2 had been accepted: 33.5 deg steps, and the robot fell with no fault."""
    for rate in ("2", "1000", "nan"):
        proc = stoch_pi("run", "--backend", "null", "--seconds", "0.1", "--rate", rate)
        assert proc.returncode == 2 and "50..250" in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
