"""Leg calibration: joint angle (rad) <-> servo pulse (us) <-> PCA9685 counts, and encoder zero/direction.

File format ``stoch-calibration/1`` (YAML)::

    format: stoch-calibration/1
    pwm:
      frequency_hz: 100            # PCA9685 output frequency (Kondo KRS: period 8-20 ms)
      reference_clock_hz: 25000000 # the chip's oscillator, calibrate it: it is off by several %
    joints:
      LF_hip:
        channel: 0                 # PCA9685 output 0..15, each used once
        zero_us: 1500              # pulse at the zero pose (robot.py)
        us_per_rad: 636.6          # signed: + means a longer pulse moves the joint in its + direction
        min_us: 700                # the servo's safe pulse range; every pulse is clamped into it
        max_us: 2300
        encoder_zero_count: 512    # EMS22A reading (0..1023) at the zero pose
        encoder_direction: 1       # +1 if counts increase with the joint angle, -1 if they decrease
      ...

Pulses are always clamped into [min_us, max_us], and min_us may not be below 500 us: Kondo KRS servos read
50-200 us pulses as commands (limp, parameter set), never as positions.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from stoch_pi import robot
from stoch_pi.errors import field_error
from stoch_pi.fileio import load_yaml
from stoch_pi.validate import known_keys, number, one_of

FORMAT = "stoch-calibration/1"
MIN_SAFE_PULSE_US = 500.0
MAX_PULSE_US = 3000.0
ENCODER_COUNTS = 1024
MIN_REACH_RAD = math.radians(35.0)  # every joint must reach +-35 deg inside its pulse range (shipped gaits: <= 31)
REACH_TOLERANCE_US = 2.0
TOP_KEYS = ("format", "units", "pwm", "joints", "provenance")
PWM_KEYS = ("frequency_hz", "reference_clock_hz")


@dataclass
class JointCalibration:
    channel: int
    zero_us: float
    us_per_rad: float
    min_us: float
    max_us: float
    encoder_zero_count: int = 0
    encoder_direction: int = 1


JOINT_KEYS = tuple(f.name for f in dataclasses.fields(JointCalibration))


@dataclass
class Calibration:
    joints: dict[str, JointCalibration]
    frequency_hz: float = 100.0
    reference_clock_hz: float = 25_000_000.0
    source: str = "<memory>"
    provenance: dict | None = None

    def __post_init__(self) -> None:
        order = [self.joints[j] for j in robot.JOINTS]
        self.channels = np.array([c.channel for c in order])
        self._zero = np.array([c.zero_us for c in order])
        self._gain = np.array([c.us_per_rad for c in order])
        self._lo = np.array([c.min_us for c in order])
        self._hi = np.array([c.max_us for c in order])
        self._enc_zero = np.array([c.encoder_zero_count for c in order])
        self._enc_dir = np.array([c.encoder_direction for c in order], dtype=float)
        self._set_prescale(prescale_for(self.frequency_hz, self.reference_clock_hz))

    def _set_prescale(self, prescale: int) -> None:
        self.prescale = prescale
        self.tick_us = (prescale + 1) * 1e6 / self.reference_clock_hz
        self._per_tick = 1.0 / self.tick_us

    def at_prescale(self, prescale: int) -> Calibration:
        """This calibration on a chip whose PRE_SCALE register reads ``prescale`` (what the driver really
        wrote there; drivers have rounded it differently), so a 1500 us command is 1500 us on the wire."""
        cal = dataclasses.replace(self)
        cal._set_prescale(int(prescale))
        return cal

    # ---------------------------------------------------------------------------- the per-tick maths

    def pulses_us(self, q: np.ndarray) -> np.ndarray:
        """Joint angles -> pulse widths, clamped into each servo's safe range."""
        return np.minimum(np.maximum(self._zero + self._gain * q, self._lo), self._hi)

    def counts(self, q: np.ndarray) -> np.ndarray:
        """Joint angles -> 12-bit PCA9685 OFF counts (ON at 0), in joint order."""
        return np.rint(self.pulses_us(q) * self._per_tick).astype(np.int64)

    def angles_from_pulses(self, pulses_us: np.ndarray) -> np.ndarray:
        """The inverse map (used by the emulated robot, and to check a calibration)."""
        return (np.asarray(pulses_us, dtype=float) - self._zero) / self._gain

    def encoder_angles(self, counts: np.ndarray) -> np.ndarray:
        """EMS22A counts (0..1023) -> joint angles, the difference from the zero unwrapped into (-pi, pi]."""
        d = (np.asarray(counts) - self._enc_zero) % ENCODER_COUNTS
        d = np.where(d > ENCODER_COUNTS // 2, d - ENCODER_COUNTS, d)
        return self._enc_dir * d * (2.0 * math.pi / ENCODER_COUNTS)

    def encoder_counts(self, q: np.ndarray) -> np.ndarray:
        """Joint angles -> the counts an encoder mounted this way reads (the emulator's direction)."""
        steps = np.rint(np.asarray(q) * self._enc_dir * ENCODER_COUNTS / (2.0 * math.pi)).astype(np.int64)
        return (self._enc_zero + steps) % ENCODER_COUNTS


def prescale_for(frequency_hz: float, reference_clock_hz: float = 25_000_000.0) -> int:
    """PRE_SCALE for an output frequency, rounded as the adafruit driver does."""
    return int(reference_clock_hz / 4096.0 / frequency_hz + 0.5) - 1


# ----------------------------------------------------------------------------------------------- file


def check_reach(cal: Calibration, q: np.ndarray, what: str) -> None:
    """Refuse poses whose pulses the servo's safe range would clamp: a clamped joint does not go where the gait
    needs it, and the robot walks badly with no fault (a swapped or narrowed range). ``q``: (..., 8) angles."""
    pulses = cal._zero + cal._gain * np.asarray(q, dtype=float).reshape(-1, robot.N_JOINTS)
    outside = ~((pulses >= cal._lo - REACH_TOLERANCE_US) & (pulses <= cal._hi + REACH_TOLERANCE_US))
    if outside.any():
        j = int(np.flatnonzero(outside.any(axis=0))[0])
        name, jc = robot.JOINTS[j], cal.joints[robot.JOINTS[j]]
        need = pulses[:, j].min(), pulses[:, j].max()
        raise field_error(
            cal.source,
            f"joints.{name}.min_us/max_us",
            f"{what} needs {need[0]:.0f}..{need[1]:.0f} us on {name}; "
            f"the safe range is {jc.min_us:g}..{jc.max_us:g} us",
        )


def load_calibration(path: str | os.PathLike) -> Calibration:
    """Load and validate; every problem is one InputError naming the file, the joint and the field."""
    src = str(path)
    data = load_yaml(path, "calibration")
    if data.get("format") != FORMAT:
        raise field_error(src, "format", f"expected {FORMAT!r}, got {data.get('format')!r}")
    known_keys(src, "", data, TOP_KEYS)
    pwm = data.get("pwm")
    if not isinstance(pwm, dict):
        raise field_error(src, "pwm", "expected a mapping with frequency_hz and reference_clock_hz")
    known_keys(src, "pwm", pwm, PWM_KEYS)
    freq = number(src, "pwm.frequency_hz", pwm.get("frequency_hz"), 24.0, 1526.0)
    ref = number(src, "pwm.reference_clock_hz", pwm.get("reference_clock_hz", 25e6), 20e6, 30e6)
    joints_raw = data.get("joints")
    if not isinstance(joints_raw, dict):
        raise field_error(src, "joints", "expected a mapping of joint name to its calibration")
    unknown = sorted(set(map(str, joints_raw)) - set(robot.JOINTS))
    if unknown:
        raise field_error(src, "joints", f"unknown joint(s) {', '.join(unknown)}; known: {', '.join(robot.JOINTS)}")
    missing = [j for j in robot.JOINTS if j not in joints_raw]
    if missing:
        raise field_error(src, "joints", f"missing joint(s) {', '.join(missing)}")
    period_us = 1e6 / freq
    joints = {}
    seen: dict[int, str] = {}
    for name in robot.JOINTS:
        raw = joints_raw[name]
        where = f"joints.{name}"
        if not isinstance(raw, dict):
            raise field_error(src, where, "expected a mapping with channel, zero_us, us_per_rad, min_us, max_us")
        known_keys(src, where, raw, JOINT_KEYS)
        channel = number(src, f"{where}.channel", raw.get("channel"), 0, 15, integer=True)
        if channel in seen:
            raise field_error(src, f"{where}.channel", f"channel {channel} is already used by {seen[channel]}")
        seen[channel] = name
        top = min(MAX_PULSE_US, period_us - 100.0)
        lo = number(src, f"{where}.min_us", raw.get("min_us"), MIN_SAFE_PULSE_US, top)
        hi = number(src, f"{where}.max_us", raw.get("max_us"), MIN_SAFE_PULSE_US, top)
        if lo >= hi:
            raise field_error(src, f"{where}.min_us", f"must be below max_us ({hi:g}), got {lo:g}")
        zero = number(src, f"{where}.zero_us", raw.get("zero_us"), lo, hi)
        if "us_per_rad" not in raw:
            raise field_error(src, f"{where}.us_per_rad", "missing: the signed pulse change per radian (direction)")
        gain = number(src, f"{where}.us_per_rad", raw.get("us_per_rad"), -5000.0, 5000.0)
        if abs(gain) < 50.0:
            raise field_error(src, f"{where}.us_per_rad", f"|us_per_rad| must be at least 50, got {gain:g}")
        enc_zero = number(
            src, f"{where}.encoder_zero_count", raw.get("encoder_zero_count", 0), 0, ENCODER_COUNTS - 1, integer=True
        )
        enc_dir = one_of(src, f"{where}.encoder_direction", raw.get("encoder_direction", 1), (1, -1))
        joints[name] = JointCalibration(channel, zero, gain, lo, hi, enc_zero, enc_dir)
    cal = Calibration(joints, freq, ref, source=src, provenance=data.get("provenance"))
    reach = np.outer([-1.0, 1.0], np.minimum(MIN_REACH_RAD, robot.UPPER_LIMITS))
    check_reach(cal, reach, f"reaching +-{math.degrees(MIN_REACH_RAD):.0f} deg")
    return cal


def calibration_to_dict(cal: Calibration, provenance: dict | None = None) -> dict[str, Any]:
    joints = {}
    for name in robot.JOINTS:
        j = cal.joints[name]
        joints[name] = {
            "channel": int(j.channel),
            "zero_us": round(float(j.zero_us), 2),
            "us_per_rad": round(float(j.us_per_rad), 3),
            "min_us": round(float(j.min_us), 1),
            "max_us": round(float(j.max_us), 1),
            "encoder_zero_count": int(j.encoder_zero_count),
            "encoder_direction": int(j.encoder_direction),
        }
    out: dict[str, Any] = {
        "format": FORMAT,
        "units": {"pulses": "us", "angles": "rad (robot.py zero pose and signs)"},
        "pwm": {"frequency_hz": float(cal.frequency_hz), "reference_clock_hz": float(cal.reference_clock_hz)},
        "joints": joints,
    }
    if provenance is not None:
        out["provenance"] = provenance
    return out


def save_calibration(cal: Calibration, path: str | os.PathLike, provenance: dict | None = None) -> None:
    """Write atomically; the previous file, if any, is kept as ``<name>.bak``."""
    from stoch_pi.fileio import dump_yaml, write_atomic

    header = f"# stoch-pi calibration ({FORMAT}); check it with: stoch-pi calibrate --check FILE\n"
    write_atomic(path, dump_yaml(calibration_to_dict(cal, provenance)), header=header, backup=True)
