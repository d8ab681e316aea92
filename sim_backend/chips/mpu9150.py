"""A register model of the MPU-9150 (MPU-6050 core + AK8975 magnetometer) behind a fake ``smbus2.SMBus``.

Modelled (HARDWARE.md §3): WHO_AM_I 0x68; PWR_MGMT_1 reset value 0x40 (asleep), 0x80 resets, SLEEP freezes the
data registers; SMPLRT_DIV, CONFIG (DLPF), GYRO_CONFIG and ACCEL_CONFIG full scales; the 14-byte big-endian
burst at 0x3B (ax, ay, az, T, gx, gy, gz) from one sampling instant; the I2C bypass (USER_CTRL b5 clear,
INT_PIN_CFG b1 set) that makes the AK8975 answer at 0x0C: WIA 0x48, single measurement, DRDY, little-endian
data at 0.3 uT/LSB, fuse-ROM sensitivity adjustment. The physical values (body-frame specific force, angular
rate, field) are set by whoever drives the emulator (the simulated robot). ``noise_lsb`` adds the chip's white
noise (the datasheet's ~4 mg and ~0.05 deg/s RMS are ~30 and ~3 LSB at the driver's full scales): a live chip's
low bits never stand still, which is how the driver tells a frozen one. ``frozen`` stops the data registers from
updating, as a hung chip does. Not modelled: the FIFO, interrupts,
DMP, self-test, filter dynamics (the DLPF setting is stored, not applied).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

import numpy as np

from sim_backend.chips.pca9685 import BusCounters, _nack

G = 9.80665
WHO_AM_I, PWR_MGMT_1, SMPLRT_DIV, CONFIG, GYRO_CONFIG, ACCEL_CONFIG = 0x75, 0x6B, 0x19, 0x1A, 0x1B, 0x1C
INT_PIN_CFG, USER_CTRL, ACCEL_XOUT_H = 0x37, 0x6A, 0x3B
GYRO_LSB_PER_DPS = (131.0, 65.5, 32.8, 16.4)
ACCEL_LSB_PER_G = (16384.0, 8192.0, 4096.0, 2048.0)


def _i16(x: float) -> int:
    return max(-32768, min(32767, round(x)))


class MPU9150Chip:
    def __init__(self, address: int = 0x68, noise_lsb: tuple[float, float] = (0.0, 0.0), seed: int = 0,
                 gyro_offset_dps: tuple[float, float, float] = (0.0, 0.0, 0.0)):  # fmt: skip
        self.address = address
        self.noise_lsb = noise_lsb  # (accel, gyro) RMS, LSB
        self.gyro_offset_dps = np.asarray(gyro_offset_dps, dtype=float)  # zero-rate output: a real chip's is not 0
        self.frozen = False
        self._rng = np.random.default_rng(seed)
        self.regs = bytearray(128)
        self._reset()
        self.accel = np.array([0.0, 0.0, G])  # m/s^2, specific force, body frame
        self.gyro = np.zeros(3)  # rad/s
        self.temperature_c = 30.0
        self.pointer = 0
        self.magnetometer = AK8975Chip()

    def _reset(self) -> None:
        self.regs[:] = bytes(128)
        self.regs[WHO_AM_I] = 0x68
        self.regs[PWR_MGMT_1] = 0x40

    @property
    def asleep(self) -> bool:
        return bool(self.regs[PWR_MGMT_1] & 0x40)

    @property
    def bypass(self) -> bool:
        return bool(self.regs[INT_PIN_CFG] & 0x02) and not self.regs[USER_CTRL] & 0x20

    def gyro_scale(self) -> float:
        return GYRO_LSB_PER_DPS[(self.regs[GYRO_CONFIG] >> 3) & 3]

    def accel_scale(self) -> float:
        return ACCEL_LSB_PER_G[(self.regs[ACCEL_CONFIG] >> 3) & 3]

    def sample(self) -> None:
        """Latch the physical values into the data registers (one sampling instant)."""
        if self.asleep or self.frozen:
            return
        na, ng = self.noise_lsb
        a_noise = self._rng.normal(0.0, na, 3) if na else np.zeros(3)
        g_noise = self._rng.normal(0.0, ng, 3) if ng else np.zeros(3)
        a = [_i16(v / G * self.accel_scale() + n) for v, n in zip(self.accel, a_noise, strict=True)]
        rate_dps = np.degrees(self.gyro) + self.gyro_offset_dps
        w = [_i16(v * self.gyro_scale() + n) for v, n in zip(rate_dps, g_noise, strict=True)]
        t = _i16((self.temperature_c - 35.0) * 340.0)
        self.regs[ACCEL_XOUT_H : ACCEL_XOUT_H + 14] = struct.pack(">7h", *a, t, *w)

    def write(self, data: bytes) -> None:
        if not data:
            return
        self.pointer = data[0]
        for byte in data[1:]:
            if self.pointer == PWR_MGMT_1 and byte & 0x80:
                self._reset()
            elif self.pointer != WHO_AM_I:
                self.regs[self.pointer] = byte
            self.pointer = (self.pointer + 1) & 0x7F

    def read(self, n: int) -> bytes:
        if self.pointer == ACCEL_XOUT_H:
            self.sample()
        out = bytes(self.regs[(self.pointer + i) & 0x7F] for i in range(n))
        self.pointer = (self.pointer + n) & 0x7F
        return out


class AK8975Chip:
    """The magnetometer inside the MPU-9150 (answers only through the bypass)."""

    def __init__(self):
        self.regs = bytearray(0x13)
        self.regs[0x00] = 0x48
        self.asa = (0x90, 0x88, 0x80)  # fuse-ROM adjustment values
        self.field_ut = np.array([20.0, 5.0, -40.0])  # in the AK8975's own axes
        self.pointer = 0

    def write(self, data: bytes) -> None:
        if not data:
            return
        self.pointer = data[0]
        for byte in data[1:]:
            if self.pointer == 0x0A:
                self.regs[0x0A] = byte
                if byte == 0x01:  # single measurement: done at once here (the chip takes ~7-9 ms)
                    raw = [
                        max(-4096, min(4095, round(v / 0.3 / ((a - 128) / 256 + 1))))
                        for v, a in zip(self.field_ut, self.asa, strict=True)
                    ]
                    self.regs[0x03:0x09] = struct.pack("<3h", *raw)
                    self.regs[0x02] = 0x01
                    self.regs[0x09] = 0x00
            self.pointer += 1

    def read(self, n: int) -> bytes:
        out = bytearray()
        for i in range(n):
            reg = self.pointer + i
            if 0x10 <= reg <= 0x12:
                out.append(self.asa[reg - 0x10] if self.regs[0x0A] == 0x0F else 0)
            else:
                out.append(self.regs[reg] if reg < len(self.regs) else 0)
        if self.pointer <= 0x09 < self.pointer + n:  # reading ST2 ends the measurement
            self.regs[0x02] = 0x00
            self.regs[0x0A] = 0x00
        self.pointer += n
        return bytes(out)


@dataclass
class FakeSMBus:
    """The subset of ``smbus2.SMBus`` the IMU driver uses. ``stop_answering`` makes every call NACK."""

    devices: dict[int, object] = field(default_factory=dict)
    counters: BusCounters = field(default_factory=BusCounters)
    stop_answering: bool = False
    closed: bool = False

    def _device(self, address: int):
        if self.stop_answering:
            raise _nack()
        dev = self.devices.get(address)
        if dev is None and address == 0x0C:
            imu = next((d for d in self.devices.values() if isinstance(d, MPU9150Chip) and d.bypass), None)
            dev = imu.magnetometer if imu is not None else None
        if dev is None:
            raise _nack()
        return dev

    def write_byte_data(self, i2c_addr: int, register: int, value: int, force=None) -> None:
        self.counters.transactions += 1
        self.counters.bytes_written += 3
        self._device(i2c_addr).write(bytes([register, value]))

    def read_byte_data(self, i2c_addr: int, register: int, force=None) -> int:
        return self.read_i2c_block_data(i2c_addr, register, 1)[0]

    def read_i2c_block_data(self, i2c_addr: int, register: int, length: int, force=None) -> list[int]:
        if length > 32:
            raise ValueError("Desired block length over 32 bytes")
        self.counters.transactions += 1
        self.counters.bytes_written += 2
        self.counters.bytes_read += length + 1
        dev = self._device(i2c_addr)
        dev.write(bytes([register]))
        return list(dev.read(length))

    def write_i2c_block_data(self, i2c_addr: int, register: int, data, force=None) -> None:
        if len(data) > 32:
            raise ValueError("Data length cannot exceed 32 bytes")
        self.counters.transactions += 1
        self.counters.bytes_written += len(data) + 2
        self._device(i2c_addr).write(bytes([register, *data]))

    def close(self) -> None:
        self.closed = True

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
