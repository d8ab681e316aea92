"""Calibration maths, apart from any screen: from measured pulses and encoder counts to a JointCalibration.

A joint obeys, for pulse p (us), joint angle q (rad, robot.py signs) and encoder count c (0..1023)::

    q = (p - zero_us) / us_per_rad            c = encoder_zero_count + encoder_direction · q · 1024 / 2pi

Two ways to pin the four numbers down, after the person has put the joint in the zero pose (p0, c0):

* two poses: the person also sets a known reference angle q1 (p1, c1): us_per_rad = (p1 - p0) / q1, and the
  encoder direction is the sign of (c1 - c0) / q1 (checked against the encoder's own scale);
* encoder-assisted: the tool sweeps the pulse around p0 and fits c = a + k·p by least squares. The encoder's
  scale (1024 counts per turn) gives |us_per_rad| = 1024 / (2pi |k|); the person only confirms the direction
  the joint moved for a longer pulse (``servo_positive``), and the encoder direction is sign(k)·sign(us_per_rad).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stoch_pi.calibration import ENCODER_COUNTS, JointCalibration
from stoch_pi.errors import InputError

COUNTS_PER_RAD = ENCODER_COUNTS / (2.0 * math.pi)
MAX_RESIDUAL_COUNTS = 2.0  # a good fit is within quantisation (1 count = 0.35 deg) plus a little
MIN_SWEEP_COUNTS = 20  # the sweep must move the encoder at least this much (7 deg)


def unwrap_counts(counts: np.ndarray) -> np.ndarray:
    """Counts made continuous across the 1023 -> 0 wrap."""
    c = np.asarray(counts, dtype=float)
    steps = np.diff(c)
    steps = (steps + ENCODER_COUNTS / 2) % ENCODER_COUNTS - ENCODER_COUNTS / 2
    return np.concatenate([[c[0]], c[0] + np.cumsum(steps)])


@dataclass
class SweepFit:
    slope: float  # counts per us
    intercept: float
    residual_counts: float  # RMS
    span_counts: float

    def check(self, joint: str) -> None:
        if self.span_counts < MIN_SWEEP_COUNTS:
            raise InputError(
                f"{joint}: the encoder moved only {self.span_counts:.0f} counts over the sweep "
                f"(need {MIN_SWEEP_COUNTS}): is the servo powered and the encoder on this joint?"
            )
        if self.residual_counts > MAX_RESIDUAL_COUNTS:
            raise InputError(
                f"{joint}: the sweep does not fit a line (residual {self.residual_counts:.1f} counts, "
                f"limit {MAX_RESIDUAL_COUNTS}): the joint is blocked, slipping or the encoder misreads"
            )


def fit_sweep(pulses_us: np.ndarray, counts: np.ndarray) -> SweepFit:
    """Least-squares line through (pulse, unwrapped count)."""
    p = np.asarray(pulses_us, dtype=float)
    c = unwrap_counts(counts)
    A = np.column_stack([p, np.ones_like(p)])
    (slope, intercept), *_ = np.linalg.lstsq(A, c, rcond=None)
    residual = float(np.sqrt(np.mean((A @ [slope, intercept] - c) ** 2)))
    return SweepFit(float(slope), float(intercept), residual, float(np.ptp(c)))


def from_sweep(
    channel: int, zero_us: float, zero_count: int, fit: SweepFit, servo_positive: bool, min_us: float, max_us: float
) -> JointCalibration:
    magnitude = COUNTS_PER_RAD / abs(fit.slope)
    gain = magnitude if servo_positive else -magnitude
    direction = int(np.sign(fit.slope) * np.sign(gain))
    return JointCalibration(channel, float(zero_us), float(gain), min_us, max_us, int(zero_count) % 1024, direction)


def from_two_poses(
    channel: int,
    zero_us: float,
    zero_count: int | None,
    ref_us: float,
    ref_count: int | None,
    ref_angle_rad: float,
    min_us: float,
    max_us: float,
    joint: str = "joint",
) -> JointCalibration:
    gain = (ref_us - zero_us) / ref_angle_rad
    if abs(gain) < 50.0:
        raise InputError(f"{joint}: the zero and reference pulses are {abs(ref_us - zero_us):.0f} us apart: too close")
    direction, zc = 1, 0
    if zero_count is not None and ref_count is not None:
        moved = float(unwrap_counts(np.array([zero_count, ref_count]))[1] - zero_count)
        expected = abs(ref_angle_rad) * COUNTS_PER_RAD
        if abs(abs(moved) - expected) > 0.15 * expected:
            raise InputError(
                f"{joint}: the encoder moved {abs(moved):.0f} counts for a {math.degrees(ref_angle_rad):.0f} deg "
                f"move, expected {expected:.0f}: the reference pose was not reached, or the encoder slips"
            )
        direction = int(np.sign(moved) * np.sign(ref_angle_rad))
        zc = int(zero_count)
    return JointCalibration(channel, float(zero_us), float(gain), min_us, max_us, zc, direction)
