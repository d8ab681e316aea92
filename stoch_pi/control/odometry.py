"""What a backend's ground truth says about a run: distance along the start heading, yaw drift, falls.

Only backends that know the truth (simulation) have one; on the robot these figures are absent.
"""

from __future__ import annotations

import math

import numpy as np

FALL_UP_Z = math.cos(math.radians(30.0))  # the body's up axis more than 30 deg from vertical
FALL_HEIGHT_M = 0.10  # base centre below 10 cm: the belly is on the ground


class TruthTracker:
    def __init__(self, backend):
        self.backend = backend
        gt = backend.ground_truth()
        self._start = gt.position.copy()
        self.start_xy = self._start[:2].copy()
        self._heading = np.array([math.cos(gt.yaw), math.sin(gt.yaw)])
        self._yaw_prev = gt.yaw
        self.yaw_unwrapped = 0.0
        self.t = 0.0
        self.fell_at: float | None = None
        self.min_height = float(gt.position[2])
        self.last = gt

    def after_tick(self) -> None:
        self.t += self.backend.period
        gt = self.last = self.backend.ground_truth()
        self.yaw_unwrapped += (gt.yaw - self._yaw_prev + math.pi) % (2 * math.pi) - math.pi
        self._yaw_prev = gt.yaw
        self.min_height = min(self.min_height, float(gt.position[2]))
        if self.fell_at is None and (gt.up_z < FALL_UP_Z or gt.position[2] < FALL_HEIGHT_M):
            self.fell_at = self.t

    def distance(self) -> float:
        return float(np.dot(self.last.position[:2] - self._start[:2], self._heading))

    @property
    def fell(self) -> bool:
        return self.fell_at is not None
