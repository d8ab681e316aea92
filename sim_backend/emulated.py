"""The ``emulated`` backend: the real ``hardware`` drivers on emulated chips, wired to the simulated robot.

    servo pulse widths (PCA9685 emulator registers) --robot's true mounting--> PyBullet joint targets
    PyBullet joint angles --true mounting--> EMS22A counts;  PyBullet base --> MPU-9150 registers

The emulated robot has a *true mounting* of its own: per joint the pulse at the zero pose, the pulse per
radian (some servos mirrored), the encoder zero and direction, and an oscillator that runs 2.4 % fast, as real
PCA9685s do. The drivers only know the calibration file they are given: with the robot's own calibration
(``calibration/emulated.yaml``, written by ``stoch-pi emulated-calibration --write-calibration``) it walks like
``sim``; with a wrong one it walks wrong, which is what the calibration tool is for.

    stoch-pi emulated-calibration --write-calibration calibration/emulated.yaml
"""

from __future__ import annotations

import math

import numpy as np

from sim_backend.backend import SimBackend
from sim_backend.chips.ems22a import EMS22AChip, FakeSpiDev
from sim_backend.chips.mpu9150 import FakeSMBus, MPU9150Chip
from sim_backend.chips.pca9685 import FakeI2C, PCA9685Chip
from stoch_pi import robot
from stoch_pi.calibration import Calibration, JointCalibration, load_calibration
from stoch_pi.cli import Parser, output_file
from stoch_pi.hal.base import Backend, Command, State
from stoch_pi.hal.hardware import HardwareBackend

OSCILLATOR_HZ = 25_600_000.0  # the emulated chip's oscillator (a real one measured 64.1 Hz for 59.84 set)


def true_mounting(seed: int = 2018) -> Calibration:
    """The emulated robot's hidden build: non-trivial offsets, the right side's servos and encoders mirrored,
    a few percent of scale error per servo, channels 0..7 in joint order."""
    rng = np.random.default_rng(seed)
    joints = {}
    for k, name in enumerate(robot.JOINTS):
        mirrored = name.startswith("R")
        gain = (-1.0 if mirrored else 1.0) * 2000.0 / math.pi * rng.uniform(0.95, 1.05)  # ~636.6 us/rad
        joints[name] = JointCalibration(
            channel=k,
            zero_us=float(np.round(1500.0 + rng.uniform(-120.0, 120.0), 1)),
            us_per_rad=float(np.round(gain, 2)),
            min_us=700.0,
            max_us=2300.0,
            encoder_zero_count=int(rng.integers(0, 1024)),
            encoder_direction=-1 if mirrored else 1,
        )
    return Calibration(
        joints, frequency_hz=100.0, reference_clock_hz=OSCILLATOR_HZ, source=f"true mounting, seed {seed}"
    )


class EmulatedBackend(Backend):
    name = "emulated"
    drives_robot = True

    def __init__(
        self,
        rate_hz: float = 100.0,
        realtime: bool = False,
        calibration=None,
        mounting: Calibration | None = None,
        seed: int = 0,
        mpu: MPU9150Chip | None = None,
        **sim_options,
    ):
        super().__init__(rate_hz)
        self.simulated_clock = not realtime
        self.mounting = mounting or true_mounting()
        self.sim = SimBackend(rate_hz=rate_hz, realtime=realtime, seed=seed, encoder_counts=None, **sim_options)
        self.pca = PCA9685Chip(oscillator_hz=self.mounting.reference_clock_hz)
        # a zero-rate offset within the datasheet's +-20 deg/s: measured at start by the hardware backend
        self.mpu = mpu or MPU9150Chip(noise_lsb=(30.0, 3.0), seed=seed, gyro_offset_dps=(0.4, -0.7, 1.3))
        self.chain = [EMS22AChip() for _ in robot.JOINTS]
        self.i2c = FakeI2C({0x40: self.pca})
        self.smbus = FakeSMBus({0x68: self.mpu})
        self.spi = FakeSpiDev(chain=self.chain, mode=2)
        self._bridge_sensors()
        if calibration is None:
            from stoch_pi.data import emulated_calibration

            calibration = emulated_calibration()
        if not isinstance(calibration, Calibration):
            calibration = load_calibration(calibration)
        self.hardware = HardwareBackend(
            rate_hz, calibration=calibration, i2c=self.i2c, spi=self.spi, smbus=self.smbus,
            time_fn=lambda: self.sim.time, sleep=lambda s: None, output_enable=self.pca.set_output_enable,
        )  # fmt: skip
        self.channels = self.mounting.channels

    def _bridge_sensors(self) -> None:
        q = self.sim.true_joint_angles()
        for chip, count in zip(self.chain, self.mounting.encoder_counts(q), strict=True):
            chip.count = int(count)
        imu = self.sim.imu()
        self.mpu.accel, self.mpu.gyro = imu.accel, imu.gyro

    def read(self) -> State:
        self._bridge_sensors()
        return self.hardware.read()

    def write(self, command: Command) -> None:
        self.hardware.write(command)
        self._step_sim()

    def _step_sim(self) -> None:
        """What the servos do with the pulses on the emulated chip's pins: one control period of physics."""
        pulses = [self.pca.pulse_us(int(ch)) for ch in self.channels]
        on = np.array([p is not None for p in pulses])
        if not on.any():
            self.sim.write(Command(q=self.sim.true_joint_angles(), enabled=False))
            return
        q = self.mounting.angles_from_pulses(np.array([p if p is not None else 0.0 for p in pulses]))
        # a servo without pulses holds nothing: the sim has one enable for all, so approximate it by
        # commanding where that joint already is (it still resists, a little more than a limp servo would)
        if not on.all():
            q = np.where(on, q, self.sim.true_joint_angles())
        self.sim.write(Command(q=q, enabled=True))

    # ------------------------------------------------------------------------- for the calibration tool

    def write_pulses(self, pulses_us: np.ndarray, enabled: np.ndarray) -> None:
        self.hardware.write_pulses(pulses_us, enabled)
        self._step_sim()

    def read_encoder_counts(self) -> tuple[np.ndarray, np.ndarray]:
        self._bridge_sensors()
        return self.hardware.read_encoder_counts()

    def eyes_deg(self) -> np.ndarray:
        """What a person looking at the emulated robot would see: its true joint angles (deg)."""
        return np.degrees(self.sim.true_joint_angles())

    # what only a simulator knows, for the tests and the run summary
    def ground_truth(self):
        return self.sim.ground_truth()

    def feet_in_contact(self) -> np.ndarray:
        return self.sim.feet_in_contact()

    def foot_slip_velocities(self) -> np.ndarray:
        return self.sim.foot_slip_velocities()

    def true_joint_angles(self) -> np.ndarray:
        return self.sim.true_joint_angles()

    @property
    def energy_j(self) -> float:
        return self.sim.energy_j

    def bus_counters(self) -> dict[str, int]:
        return {
            "i2c_transactions": self.i2c.counters.transactions + self.smbus.counters.transactions,
            "i2c_bytes": self.i2c.counters.bytes + self.smbus.counters.bytes,
            "spi_bytes": self.spi.counters.bytes_read,
        }

    def cut(self) -> None:
        self.hardware.cut()

    def after_tick(self) -> None:
        self.sim.after_tick()

    def close(self) -> None:
        hw = getattr(self, "hardware", None)
        if hw is not None:
            hw.close()
        self.sim.close()


def write_calibration(path: str, seed: int) -> None:
    from stoch_pi.calibration import save_calibration
    from stoch_pi.fileio import invoked_command, provenance

    cal = true_mounting(seed)
    save_calibration(cal, path, provenance(invoked_command(), seed, source="the emulated robot's true mounting"))
    print(f"{path}: the emulated robot's own calibration (seed {seed})")


def parser() -> Parser:
    p = Parser(prog="stoch-pi emulated-calibration", description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--write-calibration", type=output_file, required=True, help="write the emulated robot's own calibration here"
    )
    p.add_argument("--seed", type=int, default=2018)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    write_calibration(args.write_calibration, args.seed)
    return 0
