"""How well a gait walks in simulation: distance, speed, yaw drift and wander, falls, duty factor, foot slip,
tracking.

``GaitMetrics`` watches a SimBackend after every tick (it reads only the simulator's ground truth, never the
controller), so the same numbers come out of the search, the tests and ``stoch-pi run --backend sim``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stoch_pi.control.odometry import TruthTracker


@dataclass
class WalkSummary:
    seconds: float
    distance_m: float  # displacement along the initial heading
    speed_mps: float
    yaw_drift_deg: float
    fell: bool
    fell_at_s: float | None
    duty_factor: float  # mean fraction of the time a foot is on the ground
    foot_slip_mps: float  # mean horizontal speed of the contact point of feet on the ground
    max_tracking_error_deg: float
    rms_tracking_error_deg: float
    min_height_m: float
    energy_j: float
    heading_wander_deg: float | None  # heading_wander_deg() after settling; None: the gait's frequency not given

    def as_dict(self) -> dict:
        return {k: (round(float(v), 4) if isinstance(v, (float, np.floating)) else v) for k, v in vars(self).items()}


def heading_wander_deg(yaw_deg, rate_hz: float, frequency_hz: float) -> float:
    """The largest change of the cycle-averaged heading (deg, one sample a tick) over any one second: how far a
    gait turns of its own accord before a heading loop that sees its correction act a second late catches it.
    Averaging over one gait cycle leaves out the stride's own yaw swing, which nets to nothing."""
    n, second = max(1, round(rate_hz / frequency_hz)), round(rate_hz)
    if len(yaw_deg) < n + second:  # not a cycle and a second of walking: nothing to measure
        return 0.0
    mean = np.convolve(np.asarray(yaw_deg, dtype=float), np.ones(n) / n, mode="valid")
    return float(np.abs(mean[second:] - mean[:-second]).max())


class GaitMetrics(TruthTracker):
    """The ground-truth tracker plus what only a simulator can see: foot contacts, slip, true joint angles; and,
    given the gait's frequency, its heading wander."""

    def __init__(self, backend, settle_s: float = 0.0, frequency_hz: float | None = None):
        super().__init__(backend)
        self.settle_s = settle_s
        self.frequency_hz = frequency_hz
        self._yaw_deg: list[float] = []
        self._contact = 0.0
        self._slip = 0.0
        self._slip_n = 0
        self._n = 0
        self._err_max = 0.0
        self._err_sq = 0.0
        self._err_n = 0

    def after_tick(self, commanded_q: np.ndarray | None = None) -> None:
        super().after_tick()
        if self.t < self.settle_s:
            return
        b = self.backend
        if self.frequency_hz is not None:
            self._yaw_deg.append(math.degrees(self.yaw_unwrapped))
        contact = b.feet_in_contact()
        self._contact += contact.mean()
        self._n += 1
        if contact.any():
            v = b.foot_slip_velocities()[contact, :2]
            self._slip += float(np.linalg.norm(v, axis=1).sum())
            self._slip_n += int(contact.sum())
        if commanded_q is not None:
            err = np.abs(b.true_joint_angles() - commanded_q)
            self._err_max = max(self._err_max, float(err.max()))
            self._err_sq += float((err**2).sum())
            self._err_n += err.size

    def summary(self) -> WalkSummary:
        distance = self.distance()
        return WalkSummary(
            seconds=self.t,
            distance_m=distance,
            speed_mps=distance / self.t if self.t > 0 else 0.0,
            yaw_drift_deg=math.degrees(self.yaw_unwrapped),
            fell=self.fell_at is not None,
            fell_at_s=self.fell_at,
            duty_factor=float(self._contact / self._n) if self._n else 0.0,
            foot_slip_mps=self._slip / self._slip_n if self._slip_n else 0.0,
            max_tracking_error_deg=math.degrees(self._err_max),
            rms_tracking_error_deg=math.degrees(math.sqrt(self._err_sq / self._err_n)) if self._err_n else 0.0,
            min_height_m=self.min_height,
            energy_j=self.backend.energy_j,
            heading_wander_deg=None
            if self.frequency_hz is None
            else heading_wander_deg(self._yaw_deg, self.backend.rate_hz, self.frequency_hz),
        )
