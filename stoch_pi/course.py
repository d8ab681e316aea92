"""``stoch-pi run --course square:SIDE[:VX]``: walk a closed course by commanded velocity and heading only.

A square of SIDE metres: four times, walk straight at VX m/s (default: what the gait's speed curve gives at its
own cadence, where it was made to walk) for SIDE/VX' seconds, VX' the speed the curve promises for the chosen
cadence, then turn 90 deg left on the spot at the gait's
capped yaw rate until the heading reference has turned and the heading error is under ``TURN_DONE_DEG``. There
is no position feedback: a course is dead reckoning on the speed curve and the IMU's heading, and its closing
error (start to end, from the simulator's ground truth where there is one) is how good both are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from stoch_pi.control.controller import Mode
from stoch_pi.errors import InputError

TURN_DONE_DEG = 3.0  # a turn ends once the heading error is under this...
TURN_SETTLE_MAX_S = 3.0  # ...or this long after its reference finished turning
TURN_RATE_FRACTION = 0.8  # turn at this fraction of the gait's capped yaw rate (feedback needs headroom)


@dataclass(frozen=True)
class Leg:
    kind: str  # "straight" or "turn"
    amount: float  # metres or degrees


def parse_course(text: str) -> tuple[list[Leg], float | None]:
    """``square:SIDE[:VX]`` -> the course's legs and its speed (None: the gait's own); a bad spec is one line."""
    parts = text.split(":")
    if parts[0] != "square" or len(parts) not in (2, 3):
        raise InputError(f"--course: expected square:SIDE[:VX] (metres, m/s), got {text!r}")
    try:
        side = float(parts[1])
        vx = float(parts[2]) if len(parts) == 3 else None
    except ValueError:
        raise InputError(f"--course: SIDE and VX must be numbers, got {text!r}") from None
    if not (0.1 <= side <= 100.0 and (vx is None or 0.05 <= vx <= 2.0)):
        raise InputError(f"--course: SIDE must be in 0.1..100 m and VX in 0.05..2 m/s, got {text!r}")
    return [Leg("straight", side) if i % 2 == 0 else Leg("turn", 90.0) for i in range(8)], vx


class CourseDriver:
    """Observer: sends each leg's velocity command when the previous leg is done; stands at the end."""

    def __init__(self, legs: list[Leg], vx: float | None):
        self.legs, self.vx = legs, vx
        self.index = -1
        self.done = False
        self._until = 0.0  # loop time the current leg's command runs out
        self._reference_done = 0.0

    def __call__(self, runtime, state, command) -> None:
        c = runtime.controller
        if self.done or (self.index < 0 and not (c.mode is Mode.WALK and not c.status()["pose_move"])):
            return  # wait for the soft start to finish walking
        t = runtime.t
        if self.index >= 0 and not self._leg_done(c, t):
            return
        self.index += 1
        if self.index == len(self.legs):
            c.request_velocity(0.0, 0.0)  # stand
            self.done = True
            return
        leg = self.legs[self.index]
        if leg.kind == "straight":
            if self.vx is None:
                self.vx = c.library[c.gait].speed_curve.speed(1.0)
            reply = c.request_velocity(self.vx, 0.0)
            self._until = t + leg.amount / max(reply["expected_vx_mps"], 1e-3)
        else:
            rate = TURN_RATE_FRACTION * c.library[c.gait].turning.max_yaw_rate_deg_s
            reply = c.request_velocity(0.0, rate)
            self._until = t + leg.amount / reply["turn"]

    def _leg_done(self, c, t: float) -> bool:
        leg = self.legs[self.index]
        if t < self._until:
            return False
        if leg.kind == "straight":
            return True
        if c.steering.command_deg_s != 0.0:  # the reference has turned: hold it, wait for the robot
            c.steering.finish_turn()
            self._reference_done = t
        return abs(c.steering.error_deg) < TURN_DONE_DEG or t - self._reference_done > TURN_SETTLE_MAX_S


def closing_error(start_xy, end_xy) -> float:
    return math.hypot(end_xy[0] - start_xy[0], end_xy[1] - start_xy[1])
