"""``stoch-pi run --course square:SIDE[:VX]``: walk a closed course by dead reckoning on velocity and heading.

A square of SIDE metres, left-handed, from where walking starts: its corners are waypoints in the frame of the
start heading. The robot walks to each at VX m/s (default: what the gait's speed curve gives at its own cadence)
and turns on the spot toward the next one at a fraction of the gait's capped yaw rate, and stands at the start
point. There is no position feedback: where the robot is comes from ``DeadReckoning``, the forward speed the
gait's measurements give for what it does (``Controller.expected_forward_mps``) integrated along the IMU's
heading. Its closing error (start to end, from the simulator's ground truth where there is one) is how good both
are. A side not walked in time, or a robot (dead reckoned) off the course's fence, is stood: the course never
walks on for ever, nor far away.

Why waypoints and not "walk SIDE, turn 90 deg" four times: a gait's turn on the spot is not on the spot (the
trot's spin backs off at 0.18 m/s, 0.3-0.9 m a corner), and each side's start after a spin differs. Timed legs
closed the trot's square within 1.13 m nominal, a median 1.38 m over randomised robots 0..29 (worst 2.99); aimed
at the waypoints from the dead-reckoned position, 0.16 m and 0.44 m (worst 1.54).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from stoch_pi.control.controller import Mode
from stoch_pi.errors import InputError

TURN_DONE_DEG = 3.0  # a turn ends once the heading error is under this...
TURN_SETTLE_MAX_S = 3.0  # ...or this long after its reference finished turning
TURN_RATE_FRACTION = 0.8  # turn at this fraction of the gait's capped yaw rate (feedback needs headroom)
AIM_UNTIL_M = 0.4  # a side steers for its waypoint until this close, then holds its heading (no swing at the end)
SIDE_TIME_FACTOR, SIDE_TIME_EXTRA_S = 10.0, 10.0  # a side that takes longer than this many times its distance
# at VX, plus this, is given up and the robot stands: its waypoint is not being reached (a robot held on a stand,
# or whose IMU does not see it turn, would otherwise walk on for ever); generous: slow steerers get there
FENCE_SIDES = 2.0  # the course stands once the robot (dead reckoned) is this many sides further from the start
# than any waypoint: a gait whose turning cannot bring it onto a waypoint walks wide loops


@dataclass(frozen=True)
class Course:
    waypoints: list[tuple[float, float]]  # metres: x along the start heading, y to its left
    vx: float | None  # m/s along the sides; None: the gait's own speed


def parse_course(text: str) -> Course:
    """``square:SIDE[:VX]`` -> the course; a bad spec is one line."""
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
    return Course([(side, 0.0), (side, side), (0.0, side), (0.0, 0.0)], vx)


class DeadReckoning:
    """Position (m) in the start frame, integrated every tick from the gait's expected forward speed along the
    IMU's heading relative to the start heading (``heading`` when the IMU's cannot be trusted)."""

    def __init__(self):
        self.x = self.y = 0.0

    def update(self, forward_mps: float, heading: float, dt: float) -> None:
        self.x += forward_mps * math.cos(heading) * dt
        self.y += forward_mps * math.sin(heading) * dt

    def towards(self, point: tuple[float, float]) -> tuple[float, float]:
        """Bearing (rad, start frame) and distance (m) to a point."""
        dx, dy = point[0] - self.x, point[1] - self.y
        return math.atan2(dy, dx), math.hypot(dx, dy)

    def ahead(self, point: tuple[float, float], direction: float) -> float:
        """How far a point lies ahead (m) along a direction (rad, start frame); negative: passed."""
        return (point[0] - self.x) * math.cos(direction) + (point[1] - self.y) * math.sin(direction)


def near(angle: float, to: float) -> float:
    """``angle`` plus whole turns, within half a turn of ``to``."""
    return to + (angle - to + math.pi) % (2.0 * math.pi) - math.pi


class CourseDriver:
    """Observer that drives its controller: walks to each waypoint, turning toward the next between them; stands
    at the end."""

    def __init__(self, course: Course, controller, period: float):
        self.course, self.vx = course, course.vx
        self.controller, self.period = controller, period  # the controller it drives
        self.position = DeadReckoning()
        self.index = 0  # the waypoint walked to
        self.turning = False
        self.done = False  # went round and stood
        self.abandoned = False  # a side was given up, or walking ended first (a fault, a stop, a gait switch)
        self._start: float | None = None  # the start heading (rad, the steering's yaw frame)
        extent = [math.hypot(x, y) for x, y in course.waypoints]
        self._fence = max(extent) + FENCE_SIDES * extent[0]  # the first waypoint is a side away
        self._gait = ""
        self._goal = 0.0  # the heading walked or turned to (rad, start frame, unwrapped)
        self._leg_direction = 0.0  # a side ends when the waypoint is behind the robot along this
        self._until = self._reference_done = self._give_up = 0.0

    @property
    def over(self) -> bool:
        return self.done or self.abandoned

    def __call__(self, record) -> None:
        c = self.controller
        if self.over:
            return
        steering, t = c.steering, record.t
        if self._start is None:
            if not (c.mode is Mode.WALK and not c.pose_move):
                return  # wait for the soft start to finish walking
            self._start = steering.yaw if steering.yaw is not None else 0.0
            self._gait = c.gait  # walked in this gait throughout
            self._side(c, t)
            return
        if c.mode is not Mode.WALK or c.gait != self._gait:
            if c.mode is Mode.WALK:  # a console switched gaits: the course's speed and dead reckoning were the
                c.request_mode(Mode.STAND)  # old gait's (the new one may be slower, or not steerable: no vel)
            self.abandoned = True
            return
        heading = self._goal if steering.yaw is None else steering.yaw - self._start
        self.position.update(c.expected_forward_mps(), heading, self.period)
        if math.hypot(self.position.x, self.position.y) > self._fence:
            self._stand(c, done=False)
            return
        if self.turning:
            self._turn_step(c, t)
            return
        waypoint = self.course.waypoints[self.index]
        bearing, distance = self.position.towards(waypoint)
        if distance > AIM_UNTIL_M:
            self._goal = near(bearing, self._goal)
        steering.hold(self._start + self._goal)
        last = self.index == len(self.course.waypoints) - 1
        if self.position.ahead(waypoint, self._leg_direction) > (c.stopping_distance_m() if last else 0.0):
            if t > self._give_up:
                self._stand(c, done=False)
            return
        self.index += 1
        if self.index == len(self.course.waypoints):
            self._stand(c, done=True)
            return
        if steering.heading is not None:  # a goal the robot never got near is not where the turn starts from
            pointing, most = steering.heading - self._start, math.radians(steering.config.error_max_deg)
            self._goal = pointing + max(-most, min(most, self._goal - pointing))
            steering.hold(self._start + self._goal)
        bearing, _ = self.position.towards(self.course.waypoints[self.index])
        self._turn_to = near(bearing, self._goal + 0.5 * math.pi)  # left-handed: about a quarter turn
        rate = TURN_RATE_FRACTION * c.library[c.gait].turning.max_yaw_rate_deg_s
        amount = math.degrees(self._turn_to - self._goal)
        reply = c.request_velocity(0.0, math.copysign(rate, amount))
        self._until = t + abs(amount) / abs(reply["turn"])
        self._reference_done = math.inf
        self.turning = True

    def _stand(self, c, done: bool) -> None:
        """End the course standing: gone round (``done``), or given up (``abandoned``)."""
        c.request_velocity(0.0, 0.0)
        self.done, self.abandoned = done, not done

    def _side(self, c, t: float) -> None:
        if self.vx is None:  # the gait's own cadence's speed, or the most vel takes (it picks among a grid of
            self.vx = min(c.library[c.gait].speed_curve.speed(1.0), c.fastest_mps())  # cadences, 1.0 off it)
        self._leg_direction, distance = self.position.towards(self.course.waypoints[self.index])
        expected = c.request_velocity(self.vx, 0.0)["expected_vx_mps"]
        self._give_up = t + SIDE_TIME_FACTOR * distance / max(expected, 0.05) + SIDE_TIME_EXTRA_S

    def _turn_step(self, c, t: float) -> None:
        """The reference turns at the commanded rate; then it is held at the bearing and the robot waited for."""
        if t < self._until:
            return
        c.steering.hold(self._start + self._turn_to)
        self._reference_done = min(self._reference_done, t)
        if abs(c.steering.error_deg) < TURN_DONE_DEG or t - self._reference_done > TURN_SETTLE_MAX_S:
            self._goal, self.turning = self._turn_to, False
            self._side(c, t)


def closing_error(start_xy, end_xy) -> float:
    return math.hypot(end_xy[0] - start_xy[0], end_xy[1] - start_xy[1])
