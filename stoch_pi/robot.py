"""The Stoch robot: joint order, limits, leg geometry and the polar end-point kinematics.

Every leg is a planar serial 2R chain (thigh, shank) moving in its sagittal plane. Seen from the robot's
left side, x forward, z up, origin at the hip axis::

                 hip  (o)----------> x (forward)
                       \\ theta1 = hip angle + HIP_ZERO, from the downward vertical, + = forward
                  l1    \\
                         (o) knee
                        / kappa = knee angle + KNEE_ZERO: flexion between thigh and shank, + = more bent
                  l2   /
                      *  foot          r = |hip->foot|, alpha = angle from the downward vertical, + = forward
                      z (down is -z)

    knee = l1 (sin theta1, -cos theta1);  foot = knee + l2 (sin(theta1 - kappa), -cos(theta1 - kappa))

With l1 = l2 = l the polar end point has a closed form: r = 2 l cos(kappa/2), alpha = theta1 - kappa/2.
The knee points forward (it sits ahead of the hip-foot line), the same on all four legs.

The joint angles that servos, encoders and gait files speak are measured from the *zero pose*: the foot
straight below the hip at r = ZERO_POSE_R (the middle of the learned action space). Positive hip swings the
foot forward; positive knee bends the leg (shortens r).

Numbers: the paper's hardware table (two 120 mm segments, hip -45..45 deg, knee -70..70 deg, 461 deg/s,
32 kg·cm = 3.14 N·m) and its action space (r in [15, 24] cm, alpha in [-30, 30] deg). ZERO_POSE_R is our choice.
r = 24 cm is the straight leg, a singularity: the knee limit (-70 deg) stops 1.3 deg short of it.
"""

from __future__ import annotations

import math

import numpy as np

LEGS: tuple[str, ...] = ("LF", "RF", "LH", "RH")
JOINTS: tuple[str, ...] = tuple(f"{leg}_{j}" for leg in LEGS for j in ("hip", "knee"))
N_JOINTS = len(JOINTS)

SEGMENT_M = 0.120
"""Thigh and shank length (paper, Table: leg segment length 120 mm)."""

HIP_LIMIT_RAD = math.radians(45.0)
KNEE_LIMIT_RAD = math.radians(70.0)
MAX_JOINT_SPEED_RAD_S = math.radians(461.0)
MAX_JOINT_TORQUE_NM = 32.0 * 9.80665 / 100.0  # 32 kg·cm

R_RANGE_M = (0.15, 0.24)
ALPHA_RANGE_RAD = (math.radians(-30.0), math.radians(30.0))

ZERO_POSE_R = 0.195
KNEE_ZERO = 2.0 * math.acos(ZERO_POSE_R / (2.0 * SEGMENT_M))
"""Knee flexion (rad) at the zero pose."""
HIP_ZERO = KNEE_ZERO / 2.0
"""Thigh angle from the vertical (rad) at the zero pose, which puts the foot straight below the hip."""

LOWER_LIMITS = np.array([-HIP_LIMIT_RAD, -KNEE_LIMIT_RAD] * len(LEGS))
UPPER_LIMITS = -LOWER_LIMITS
IS_HIP = np.array([j.endswith("_hip") for j in JOINTS])


def joint_index(name: str) -> int:
    """Index of a joint in the joint vector; ValueError names the known joints."""
    try:
        return JOINTS.index(name)
    except ValueError:
        raise ValueError(f"unknown joint {name!r}; known: {', '.join(JOINTS)}") from None


def leg_columns(leg: str) -> tuple[int, int]:
    """The (hip, knee) columns of one leg in the joint vector."""
    i = LEGS.index(leg)
    return 2 * i, 2 * i + 1


def polar_to_joints(r, alpha):
    """Inverse kinematics: foot polar end point (m, rad) -> (hip, knee) joint angles (rad).

    Works elementwise on arrays. Raises ValueError if a point is out of the leg's reach (0 < r <= 2 l).
    The result may lie outside the joint limits: check it with :func:`within_limits`.
    """
    r = np.asarray(r, dtype=float)
    alpha = np.asarray(alpha, dtype=float)
    ratio = r / (2.0 * SEGMENT_M)
    if np.any(~np.isfinite(ratio)) or np.any(ratio <= 0.0) or np.any(ratio > 1.0 + 1e-12):
        raise ValueError(f"foot radius out of reach: r must be in (0, {2 * SEGMENT_M}] m")
    kappa = 2.0 * np.arccos(np.minimum(ratio, 1.0))
    theta1 = alpha + kappa / 2.0
    return theta1 - HIP_ZERO, kappa - KNEE_ZERO


def joints_to_polar(hip, knee):
    """Forward kinematics: (hip, knee) joint angles (rad) -> foot polar end point (r m, alpha rad)."""
    kappa = np.asarray(knee, dtype=float) + KNEE_ZERO
    theta1 = np.asarray(hip, dtype=float) + HIP_ZERO
    return 2.0 * SEGMENT_M * np.cos(kappa / 2.0), theta1 - kappa / 2.0


def joints_to_foot_xz(hip, knee):
    """Forward kinematics to the foot position (x forward, z up) in the hip frame, in metres."""
    r, alpha = joints_to_polar(hip, knee)
    return r * np.sin(alpha), -r * np.cos(alpha)


def within_limits(q, margin: float = 0.0) -> np.ndarray:
    """True where a joint vector (..., 8) lies inside the joint limits shrunk by ``margin`` radians."""
    q = np.asarray(q, dtype=float)
    return np.all((q >= LOWER_LIMITS + margin) & (q <= UPPER_LIMITS - margin), axis=-1)


PLAUSIBLE_MARGIN_RAD = math.radians(15.0)
"""How far past a joint limit a *reading* may lie (the servo overshoots, the leg is pushed) and still be a
measurement: beyond it the mechanics cannot be, so the encoder or its calibration is wrong (a zero off by half a
turn reads 180 deg)."""


PLAUSIBLE_BOUND_RAD = UPPER_LIMITS + PLAUSIBLE_MARGIN_RAD  # the limits are symmetric about the zero pose


def plausible(q: np.ndarray) -> np.ndarray:
    """Per joint: True where a measured angle is one the leg can physically have (NaN is not)."""
    return np.abs(q) <= PLAUSIBLE_BOUND_RAD


def clip_to_limits(q: np.ndarray) -> np.ndarray:
    """The joint vector clipped into the joint limits."""
    return np.clip(q, LOWER_LIMITS, UPPER_LIMITS)
