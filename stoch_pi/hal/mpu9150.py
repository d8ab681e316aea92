"""The MPU-9150 IMU on I2C through smbus2: identity check, wake, full scales, one 14-byte burst per tick.

Full scales and DLPF are configurable; raw counts are scaled to SI (m/s^2, rad/s, degC). The AK8975
magnetometer (optional) is reached through the I2C bypass; its data are little-endian, 0.3 uT/LSB, corrected
by the fuse-ROM sensitivity values. A missing or wrong chip raises FaultError at start. A burst that fails is
retried once at once; a second failure raises BusError (on a Pi this bus is the servos' bus too). A burst
identical to the last ``FROZEN_SAMPLES`` ones is invalid: a live MPU-9150's low bits are never still, so a
register file that stopped updating (a hung chip, a stuck bus) would otherwise read "level" while the robot falls.
"""

from __future__ import annotations

import math
import struct
import time
from collections.abc import Callable

import numpy as np

from stoch_pi.errors import FaultError
from stoch_pi.hal.bus import retry_once

G = 9.80665
GYRO_RANGES_DPS = {250: (0x00, 131.0), 500: (0x08, 65.5), 1000: (0x10, 32.8), 2000: (0x18, 16.4)}
ACCEL_RANGES_G = {2: (0x00, 16384.0), 4: (0x08, 8192.0), 8: (0x10, 4096.0), 16: (0x18, 2048.0)}
WHO_AM_I, PWR_MGMT_1, SMPLRT_DIV, CONFIG, GYRO_CONFIG, ACCEL_CONFIG = 0x75, 0x6B, 0x19, 0x1A, 0x1B, 0x1C
INT_PIN_CFG, USER_CTRL, ACCEL_XOUT_H, AK8975 = 0x37, 0x6A, 0x3B, 0x0C
FROZEN_SAMPLES = 20  # 0.2 s at 100 Hz


class Mpu9150:
    def __init__(
        self,
        bus,
        address: int = 0x68,
        gyro_dps: int = 500,
        accel_g: int = 4,
        dlpf: int = 3,
        sample_rate_hz: float = 200.0,
        magnetometer: bool = False,
        sleep: Callable[[float], None] = time.sleep,
    ):
        if gyro_dps not in GYRO_RANGES_DPS or accel_g not in ACCEL_RANGES_G or not 0 <= dlpf <= 6:
            raise ValueError("gyro_dps in 250/500/1000/2000, accel_g in 2/4/8/16, dlpf in 0..6")
        self.bus, self.address = bus, address
        try:
            who = bus.read_byte_data(address, WHO_AM_I)
        except OSError as exc:
            raise FaultError(f"no MPU-9150 answering at 0x{address:02x}: {exc}") from None
        if who != 0x68:
            raise FaultError(f"device at 0x{address:02x} says WHO_AM_I=0x{who:02x}, an MPU-9150 says 0x68")
        bus.write_byte_data(address, PWR_MGMT_1, 0x80)  # reset
        sleep(0.1)
        bus.write_byte_data(address, PWR_MGMT_1, 0x01)  # wake, PLL on the X gyro
        base = 8000.0 if dlpf in (0, 7) else 1000.0
        bus.write_byte_data(address, SMPLRT_DIV, max(0, min(255, round(base / sample_rate_hz) - 1)))
        bus.write_byte_data(address, CONFIG, dlpf)
        gyro_bits, self._gyro_lsb = GYRO_RANGES_DPS[gyro_dps]
        accel_bits, self._accel_lsb = ACCEL_RANGES_G[accel_g]
        bus.write_byte_data(address, GYRO_CONFIG, gyro_bits)
        bus.write_byte_data(address, ACCEL_CONFIG, accel_bits)
        self._gyro_scale = math.radians(1.0) / self._gyro_lsb
        self._accel_scale = G / self._accel_lsb
        self.asa = None
        if magnetometer:
            self._enable_magnetometer(sleep)
        self.failures = 0
        self.frozen = 0  # samples refused as frozen
        self._last_raw: list[int] | None = None
        self._same = 0

    def _enable_magnetometer(self, sleep) -> None:
        bus = self.bus
        bus.write_byte_data(self.address, USER_CTRL, 0x00)  # I2C master off
        bus.write_byte_data(self.address, INT_PIN_CFG, 0x02)  # bypass on
        try:
            if bus.read_byte_data(AK8975, 0x00) != 0x48:
                raise FaultError("AK8975 at 0x0c has the wrong WIA")
        except OSError as exc:
            raise FaultError(f"AK8975 not answering at 0x0c through the bypass: {exc}") from None
        bus.write_byte_data(AK8975, 0x0A, 0x0F)  # fuse ROM access
        self.asa = [((a - 128) / 256.0 + 1.0) for a in bus.read_i2c_block_data(AK8975, 0x10, 3)]
        bus.write_byte_data(AK8975, 0x0A, 0x00)
        sleep(0.001)

    def read(self) -> tuple[np.ndarray, np.ndarray, float] | None:
        """(accel m/s^2, gyro rad/s, temperature degC) from one burst, or None if the data are frozen."""
        raw = retry_once(self._burst, "MPU-9150 read", self._count_failure)
        self._same = self._same + 1 if raw == self._last_raw else 0
        self._last_raw = raw
        if self._same >= FROZEN_SAMPLES:
            self.frozen += 1
            return None
        ax, ay, az, t, gx, gy, gz = struct.unpack(">7h", bytes(raw))
        a = self._accel_scale
        w = self._gyro_scale
        return np.array([ax * a, ay * a, az * a]), np.array([gx * w, gy * w, gz * w]), t / 340.0 + 35.0

    def _burst(self) -> list[int]:
        return self.bus.read_i2c_block_data(self.address, ACCEL_XOUT_H, 14)

    def _count_failure(self) -> None:
        self.failures += 1

    def read_magnetometer(self) -> np.ndarray | None:
        """Field in uT in the accelerometer's axes (mx=HY, my=HX, mz=-HZ), or None (not ready / overflow)."""
        if self.asa is None:
            return None
        self.bus.write_byte_data(AK8975, 0x0A, 0x01)
        data = self.bus.read_i2c_block_data(AK8975, 0x02, 8)
        if not data[0] & 0x01 or data[7] & 0x0C:
            return None
        hx, hy, hz = struct.unpack("<3h", bytes(data[1:7]))
        hx, hy, hz = (h * 0.3 * s for h, s in zip((hx, hy, hz), self.asa, strict=True))
        return np.array([hy, hx, -hz])
