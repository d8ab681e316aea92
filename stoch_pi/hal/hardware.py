"""The ``hardware`` backend: PCA9685 servos, an EMS22A encoder chain, an MPU-9150, through the real drivers.

On a Pi the buses are Blinka's ``busio.I2C`` (PCA9685), ``spidev.SpiDev`` on SPI0 CE0, mode 2, 500 kHz
(encoders, daisy-chained in joint order: the first device on the chain is LF_hip) and ``smbus2.SMBus(1)``
(IMU). Tests and the ``emulated`` backend pass emulated buses instead; the code path is the same.

At open, half a second of IMU samples measures the gyro's zero-rate offset (the robot starts limp and still).
read():  one SPI transfer (8 encoders) -> calibration -> joint angles; one 14-byte I2C burst -> gyro offset
         taken out -> Madgwick filter; every RESET_CHECK_S, the PCA9685's MODE1 read back (one byte): a chip
         reset by a brownout is the state's fault ``power``
write(): calibration -> pulse (us, clamped to each servo's safe range) -> counts -> one I2C block write
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable

import numpy as np

from stoch_pi import robot
from stoch_pi.calibration import Calibration, load_calibration
from stoch_pi.errors import InputError
from stoch_pi.hal.base import Backend, Command, ImuSample, State
from stoch_pi.hal.ems22a import EncoderChain
from stoch_pi.hal.imu_filter import MadgwickIMU
from stoch_pi.hal.mpu9150 import Mpu9150
from stoch_pi.hal.pca9685 import ServoBank

log = logging.getLogger("stoch_pi.hardware")
GYRO_BIAS_SAMPLES = 50  # half a second at 100 Hz, before the first tick
RESET_CHECK_S = 0.05  # how often MODE1 is read back: a brownout is found within 0.1 s, at ~1 I2C byte per 5 ticks
GYRO_STILL_DPS = 0.5  # sample spread (std) above which the robot was moving: the datasheet's noise is ~0.05


def measure_gyro_offset(imu: Mpu9150, sleep: Callable[[float], None], rate_hz: float) -> tuple[np.ndarray, str]:
    """The gyro's zero-rate offset (rad/s), averaged over GYRO_BIAS_SAMPLES while the robot is still (it starts
    limp), or why it could not be measured: the heading is the integrated gyro, so an offset of 1 deg/s would turn a
    held heading 1 deg/s (the MPU-9150's may be up to 20)."""
    samples = []
    for _ in range(GYRO_BIAS_SAMPLES):
        sample = imu.read()
        if sample is not None:
            samples.append(sample[1])
        sleep(1.0 / rate_hz)
    if len(samples) < GYRO_BIAS_SAMPLES // 2:
        return np.zeros(3), f"the IMU gave {len(samples)} of {GYRO_BIAS_SAMPLES} samples"
    g = np.array(samples)
    spread = float(np.degrees(g.std(axis=0)).max())
    if spread > GYRO_STILL_DPS:
        return np.zeros(3), f"the gyro's spread was {spread:.1f} deg/s: the robot moved while it was measured"
    return g.mean(axis=0), ""


BUSES = {  # what each bus is, its device, the group that may open it, and how it is turned on
    "i2c": ("I2C (PCA9685, MPU-9150)", "/dev/i2c-1", "i2c", "sudo raspi-config nonint do_i2c 0"),
    "spi": ("SPI (EMS22A encoders)", "/dev/spidev0.0", "spi", "sudo raspi-config nonint do_spi 0"),
}


def open_bus(bus: str, opener: Callable[[], object]):
    """``opener()``, its failures one line that names the device, the cause and the fix: a missing group
    (PermissionError), a bus not enabled (no device node; Blinka's ValueError when it finds no I2C)."""
    what, device, group, enable = BUSES[bus]
    try:
        return opener()
    except PermissionError:
        raise InputError(f"cannot open {device} ({what}): permission denied; add this user to the {group!r} group "
                         f"(sudo usermod -aG {group} $USER, then log in again)") from None  # fmt: skip
    except FileNotFoundError:
        raise InputError(f"{device} does not exist: {what} is not enabled ({enable}, then reboot)") from None
    except ValueError as exc:  # Blinka: "No Hardware I2C on (scl,sda)=..."
        raise InputError(f"cannot open {device} ({what}): {str(exc).splitlines()[0]}; is it enabled? "
                         f"({enable}, then reboot)") from None  # fmt: skip
    except OSError as exc:
        raise InputError(f"cannot open {device} ({what}): {exc.strerror or exc}") from None


def pi_buses():
    """The Raspberry Pi's buses (imported here: a PC has none of these)."""
    try:
        import board
        import busio
        import smbus2
        import spidev
    except (ImportError, NotImplementedError, RuntimeError) as exc:  # Blinka raises the last two off a Pi
        raise InputError(
            f"the hardware backend needs a Raspberry Pi with the pi extra (pip install 'stoch-pi[pi]'): {exc}"
        ) from None
    spi = spidev.SpiDev()
    open_bus("spi", lambda: spi.open(0, 0))
    spi.mode = 2
    spi.max_speed_hz = 500_000
    i2c = open_bus("i2c", lambda: busio.I2C(board.SCL, board.SDA))
    return i2c, spi, open_bus("i2c", lambda: smbus2.SMBus(1))


def gpio_output_enable(pin: int) -> Callable[[bool], None]:
    """The PCA9685's /OE pin on a Pi GPIO (BCM number), through Blinka: high (outputs off) from this moment,
    low only when the servo bank says so. Wired, it is the one cut that still works when the I2C bus is dead."""
    try:
        import board
        import digitalio
    except (ImportError, NotImplementedError, RuntimeError) as exc:
        raise InputError(f"output_enable_gpio needs a Raspberry Pi with the pi extra: {exc}") from None
    name = f"D{pin}"
    if not hasattr(board, name):
        raise InputError(f"output_enable_gpio: this board has no GPIO {pin} ({name})")
    line = digitalio.DigitalInOut(getattr(board, name))
    line.switch_to_output(value=True)

    def enable(on: bool) -> None:
        line.value = not on

    return enable


class HardwareBackend(Backend):
    name = "hardware"
    simulated_clock = False
    drives_robot = True

    def __init__(
        self,
        rate_hz: float = 100.0,
        calibration: str | os.PathLike | Calibration | None = None,
        i2c=None,
        spi=None,
        smbus=None,
        lead_bits: int | None = None,
        output_enable: Callable[[bool], None] | None = None,
        output_enable_gpio: int | None = None,
        time_fn: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        **_,
    ):
        super().__init__(rate_hz)
        self._closed = True
        if calibration is None:
            raise InputError("the hardware backend needs --calibration FILE (make one with: stoch-pi calibrate)")
        self.calibration = calibration if isinstance(calibration, Calibration) else load_calibration(calibration)
        if output_enable is None and output_enable_gpio is not None:
            output_enable = gpio_output_enable(output_enable_gpio)
        if i2c is None or spi is None or smbus is None:
            i2c, spi, smbus = pi_buses()
        self.i2c, self.spi, self.smbus = i2c, spi, smbus
        cal = self.calibration
        self.servos = ServoBank(
            i2c, cal.channels, cal.frequency_hz, cal.reference_clock_hz, output_enable=output_enable
        )
        self._closed = False
        if self.servos.prescale != cal.prescale:  # another driver version rounded PRE_SCALE otherwise
            log.warning("PCA9685 PRE_SCALE reads %d, not %d: pulse widths follow the chip", self.servos.prescale,
                        cal.prescale)  # fmt: skip
            self.calibration = cal.at_prescale(self.servos.prescale)
        self.encoders = EncoderChain(spi, devices=robot.N_JOINTS, lead_bits=lead_bits)
        self.imu_rate_hz = max(rate_hz, 100.0)
        self.imu = Mpu9150(smbus, sample_rate_hz=self.imu_rate_hz, sleep=sleep)
        self.filter = MadgwickIMU()
        self._time = time_fn
        self._t0 = time_fn()
        self._t_prev: float | None = None
        self._q = np.zeros(robot.N_JOINTS)
        self._imu_last = ImuSample(np.array([1.0, 0, 0, 0]), np.zeros(3), np.array([0, 0, 9.80665]), valid=False)
        first = self.imu.read()
        if first is not None:
            self.filter.reset_from_accel(first[0])
        self.gyro_bias, why = measure_gyro_offset(self.imu, sleep, self.imu_rate_hz)
        self.heading_valid = not why  # unmeasured: the samples say the heading is not to be steered by
        if why:
            log.warning("gyro offset not measured (%s): steering open loop", why)
        self._check_every = max(1, round(RESET_CHECK_S * rate_hz))
        self._reads = 0
        self._read_encoders()

    def _read_encoders(self) -> np.ndarray:
        counts, valid = self.encoders.read()
        angles = self.calibration.encoder_angles(counts)
        self._q = np.where(valid, angles, self._q)
        return valid

    def read(self) -> State:
        t = self._time() - self._t0
        dt = self.period if self._t_prev is None else max(t - self._t_prev, 1e-4)
        self._t_prev = t
        valid = self._read_encoders()
        sample = self.imu.read()
        if sample is None:
            imu = ImuSample(self._imu_last.quaternion, self._imu_last.gyro, self._imu_last.accel, valid=False,
                            heading_valid=self.heading_valid)  # fmt: skip
        else:
            accel, gyro, _ = sample
            gyro = gyro - self.gyro_bias
            imu = ImuSample(self.filter.update(gyro, accel, dt), gyro, accel, heading_valid=self.heading_valid)
            self._imu_last = imu
        self._reads += 1
        faults = ()
        if self._reads % self._check_every == 0 and self.servos.was_reset():
            faults = ("PCA9685 reset (MODE1 reads its power-on value: a brownout?); its outputs are off until a "
                      "stand sets it up again",)  # fmt: skip
        return State(t=t, q=self._q.copy(), q_valid=valid, imu=imu, faults=faults)

    def write(self, command: Command) -> None:
        if command.enabled:
            self.servos.write_counts(self.calibration.counts(command.q))
        else:
            self.servos.limp()

    # -------------------------------------------------------- raw access, for the calibration tool only

    def write_pulses(self, pulses_us: np.ndarray, enabled: np.ndarray) -> None:
        """Raw pulse widths per joint, bypassing the joint calibration (only the PWM timing is used)."""
        counts = np.rint(np.asarray(pulses_us, dtype=float) / self.calibration.tick_us).astype(np.int64)
        self.servos.write_counts(counts, np.asarray(enabled, dtype=bool))

    def read_encoder_counts(self) -> tuple[np.ndarray, np.ndarray]:
        """Raw EMS22A counts (0..1023) per joint and their validity."""
        return self.encoders.read()

    def cut(self) -> None:
        """/OE high where wired, then every output off; never raises (ServoBank.cut)."""
        if not self._closed:
            self.servos.cut()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self.servos.cut()
        for bus in (self.spi, self.smbus):
            close = getattr(bus, "close", None)
            if close is not None:
                close()
