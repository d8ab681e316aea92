"""Orientation from gyro + accelerometer: Madgwick's IMU filter, in plain Python floats.

Why our own: the update is ~30 float operations; with numpy each of them is a ~1 us call on 4-vectors (the
``ahrs`` package's Madgwick costs tens of us here, a millisecond on a Pi 3B), in plain floats the whole
step is a few us here. The equations are Madgwick's (see HARDWARE.md §3): q' = ½ q⊗(0, ω) - β ∇f/|∇f|, with f
the mismatch between the measured and the predicted direction of gravity. Quaternion (w, x, y, z), body to
world; gyro in rad/s; the accelerometer in any unit (it is normalised).
"""

from __future__ import annotations

import math

import numpy as np


class MadgwickIMU:
    def __init__(self, gain: float = 0.033):
        self.gain = gain
        self.q = [1.0, 0.0, 0.0, 0.0]

    def reset_from_accel(self, accel) -> None:
        """Start level with gravity (roll and pitch from the accelerometer, yaw 0)."""
        ax, ay, az = (float(v) for v in accel)
        roll = math.atan2(ay, az)
        pitch = math.atan2(-ax, math.hypot(ay, az))
        cr, sr, cp, sp = math.cos(roll / 2), math.sin(roll / 2), math.cos(pitch / 2), math.sin(pitch / 2)
        self.q = [cr * cp, sr * cp, cr * sp, -sr * sp]

    def update(self, gyro, accel, dt: float) -> np.ndarray:
        gx, gy, gz = (float(v) for v in gyro)
        ax, ay, az = (float(v) for v in accel)
        qw, qx, qy, qz = self.q
        dw = 0.5 * (-qx * gx - qy * gy - qz * gz)
        dx = 0.5 * (qw * gx + qy * gz - qz * gy)
        dy = 0.5 * (qw * gy - qx * gz + qz * gx)
        dz = 0.5 * (qw * gz + qx * gy - qy * gx)
        norm = math.sqrt(ax * ax + ay * ay + az * az)
        if norm > 0.0:
            ax, ay, az = ax / norm, ay / norm, az / norm
            f1 = 2.0 * (qx * qz - qw * qy) - ax
            f2 = 2.0 * (qw * qx + qy * qz) - ay
            f3 = 2.0 * (0.5 - qx * qx - qy * qy) - az
            sw = -2.0 * qy * f1 + 2.0 * qx * f2
            sx = 2.0 * qz * f1 + 2.0 * qw * f2 - 4.0 * qx * f3
            sy = -2.0 * qw * f1 + 2.0 * qz * f2 - 4.0 * qy * f3
            sz = 2.0 * qx * f1 + 2.0 * qy * f2
            sn = math.sqrt(sw * sw + sx * sx + sy * sy + sz * sz)
            if sn > 0.0:
                b = self.gain / sn
                dw, dx, dy, dz = dw - b * sw, dx - b * sx, dy - b * sy, dz - b * sz
        qw, qx, qy, qz = qw + dw * dt, qx + dx * dt, qy + dy * dt, qz + dz * dt
        n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        self.q = [qw / n, qx / n, qy / n, qz / n]
        return np.array(self.q)
