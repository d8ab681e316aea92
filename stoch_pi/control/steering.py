"""Steering: a yaw-rate command tracked closed loop on the IMU by modulating the gait's turning synergy.

Walking holds the heading walking started with (``hold_heading``, the default: a robot told to walk goes
straight; open loop, the shipped gaits veered by a median of 13-66 deg and up to 391 deg over 30 s on randomised
robots, held 3.5-17 and at most 38). A yaw-rate command (``turn``, ``vel``, ``--turn``) is in force until
``stop``, ``rest``, ``limp`` or a fault, which forget it: the next walk holds the heading it starts with. With
``hold_heading`` off the gait walks open loop (u = 0, as it was searched) until a command. The command ω_c (deg/s,
+ = left) moves a heading reference ψ_r, so ``turn 0`` holds the heading the robot had when the command came; a
course (``stoch_pi.course``) sets ψ_r itself, every tick, to the heading of its next waypoint (``hold``).
Each walking tick, with ψ the IMU's heading (the orientation filter's yaw, low-passed; on the MPU-9150 without
magnetometer fusion that is the gyro's z rate, its offset measured at start, integrated) and s the speed scale:

    e   = wrap(ψ_r - ψ)              heading error; ψ_r is held within ±``error_max`` of ψ (bounded, no windup)
    e'  = e less a ±``deadband``      small errors are left alone: every change of u costs a gait some rhythm
    b  += k_i·e'·dt, |b| <= F/2      the gait's own bias (every real robot veers a little), learnt slowly, and
                                     only while holding (ω_c = 0): a turn's lag behind its moving reference is
                                     not a veer (learnt, it wound up and overshot a course's every corner)
    ω_d = ω_c + clamp(k·e' + b, ±F)  the yaw rate to ask of the gait: command plus bounded feedback
    u   = u_p·ω_d / (s·ω_p)          the turning amount: the secant through the response's peak that way (Turning)

and u moves at most ``u_rate`` per second (rate limited). With the IMU invalid the feedback is off: u follows the
command alone (open loop) and ψ_r keeps integrating it; after five invalid ticks the safety layer's ``sensor``
fault crouches the robot and the steering resets. A heading that cannot be trusted (``heading_valid`` off: the
hardware backend could not measure the gyro's offset at start, and the MPU-9150's may be 20 deg/s) is never
steered by: walking goes open loop and a turn is its feed-forward alone. Outside ``walk`` (or on a gait without
turning synergies) u is 0 and ψ_r follows ψ, so a command given before walking holds the heading walking starts
with.

The measured yaw rate (gyro about the world's vertical, low-passed over ~one gait cycle) is reported in the
status and the telemetry; it is not fed back: within a cycle the trot's yaw swings by more than the commands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stoch_pi.gait import Gait
from stoch_pi.hal.base import ImuSample


@dataclass(frozen=True)  # Steering precomputes from it once
class SteeringConfig:
    heading_gain: float = 3.0  # 1/s: a 5 deg error asks for 15 deg/s more
    bias_gain: float = 0.5  # 1/s^2: the integral of the error, so a veering gait holds its heading exactly
    feedback_max_deg_s: float = 25.0  # the feedback's share of the yaw rate, at most
    error_max_deg: float = 30.0  # the reference is dragged along beyond this error
    u_rate: float = 2.0  # turning amount change per second (full left to full right in 1 s)
    rate_filter_s: float = 0.3  # low-pass of the measured yaw rate
    heading_filter_s: float = 0.5  # low-pass of the heading: the gait's own yaw swing within a cycle is not drift
    deadband_deg: float = 1.5  # errors this small are left alone: every change of u costs a gait some rhythm
    hold_heading: bool = True  # walking holds its heading without a command (off: open loop until one)


DEG, RAD = 180.0 / math.pi, math.pi / 180.0  # math.degrees and math.radians multiply by these very numbers
TAU = 2.0 * math.pi


def yaw_of(q) -> float:
    """Heading (rad) of a body-to-world quaternion (w, x, y, z)."""
    return _yaw(*np.asarray(q, dtype=float).tolist())


def _yaw(w: float, x: float, y: float, z: float) -> float:
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class Steering:
    def __init__(self, config: SteeringConfig | None = None):
        self.config = cfg = config or SteeringConfig()
        # the update's constants, read once a tick (the config is frozen)
        self._loop = (cfg.error_max_deg * RAD, cfg.deadband_deg, 0.5 * cfg.feedback_max_deg_s, cfg.bias_gain,
                      cfg.heading_gain, cfg.feedback_max_deg_s)  # fmt: skip
        self._u_rate = cfg.u_rate
        self.active = False  # a yaw-rate command is in force
        self.engaged = cfg.hold_heading  # the loop steers while walking: a command is in force, or the heading held
        self.command_deg_s = 0.0
        self.u = 0.0
        self.open_loop_u: float | None = None  # set: u is held here, no feedback (measuring a gait's response)
        self.yaw: float | None = None  # the IMU's heading, unwrapped (rad): ψ before its low-pass
        self.heading: float | None = None  # ψ, unwrapped and low-passed (rad)
        self.reference: float | None = None  # ψ_r (rad)
        self.error_deg = 0.0
        self.bias_deg_s = 0.0  # the integral term
        self.yaw_rate_deg_s = 0.0  # measured, low-passed
        self.feedback = False  # this tick steered by the IMU's heading (not: open loop, or the heading unusable)
        self._yaw_prev: float | None = None

    def command(self, yaw_rate_deg_s: float) -> None:
        """A new yaw-rate command; ending a turn (0 after a rate) holds the heading the robot has now."""
        if (not self.active or self.command_deg_s != 0.0) and yaw_rate_deg_s == 0.0:
            self.reference = self.heading
        self.command_deg_s = float(yaw_rate_deg_s)
        self.active = self.engaged = True

    def hold(self, heading: float) -> None:
        """Hold this heading (rad, in the frame of ``yaw``): a course steering for its next waypoint."""
        self.command_deg_s, self.reference = 0.0, heading
        self.active = self.engaged = True

    def reset(self) -> None:
        """Forget the command: the next walk holds the heading it starts with, or (``hold_heading`` off) walks open
        loop (u returns to 0 at the rate limit)."""
        self.command_deg_s, self.reference, self.error_deg, self.bias_deg_s = 0.0, None, 0.0, 0.0
        self.active, self.engaged = False, self.config.hold_heading

    def sense(self, imu: ImuSample, dt: float) -> None:
        """Every tick: heading (unwrapped) and measured yaw rate from a valid IMU sample, in plain floats (numpy
        scalars cost ~10x more per operation)."""
        if not (imu.valid and imu.heading_valid):
            return
        cfg = self.config
        w, x, y, z = imu.quaternion.tolist()
        yaw = _yaw(w, x, y, z)
        if self._yaw_prev is None:
            self.heading = self.yaw = yaw
        else:
            self.yaw += (yaw - self._yaw_prev + math.pi) % TAU - math.pi  # the step, wrapped to ±pi
            tau = cfg.heading_filter_s
            h = dt / tau if tau > dt else 1.0
            self.heading += h * (self.yaw - self.heading)
        self._yaw_prev = yaw
        gx, gy, gz = imu.gyro.tolist()  # body rates; world z is the third row of R times them
        rate = 2.0 * (x * z - w * y) * gx + 2.0 * (y * z + w * x) * gy + (1.0 - 2.0 * (x * x + y * y)) * gz
        tau = cfg.rate_filter_s
        a = dt / tau if tau > dt else 1.0
        self.yaw_rate_deg_s += a * (rate * DEG - self.yaw_rate_deg_s)

    def update(self, gait: Gait, speed: float, walking: bool, imu_valid: bool, dt: float) -> float:
        """The turning amount u in -1..1 for this tick (in locals and plain floats: it runs every tick)."""
        if self.open_loop_u is not None:
            self.u = self.open_loop_u
            return self.u
        self.feedback = False
        turning = gait.turning
        if not (walking and self.engaged) or turning is None:
            self.reference, self.error_deg = self.heading, 0.0
            self.u = approach(self.u, 0.0, self._u_rate * dt)
            return self.u
        desired = command = self.command_deg_s
        heading = self.heading
        if heading is not None:  # None: no heading to steer by (the gyro's offset unknown): the command alone
            reference = self.reference
            reference = (heading if reference is None else reference) + command * RAD * dt
            if imu_valid:
                self.feedback = True
                e_max, band, b_max, k_i, k, f_max = self._loop
                error = reference - heading
                if error > e_max:
                    reference, error = heading + e_max, e_max
                elif error < -e_max:
                    reference, error = heading - e_max, -e_max
                self.error_deg = e = error * DEG
                e = e - band if e > band else e + band if e < -band else 0.0
                b = self.bias_deg_s
                if command == 0.0:
                    b += k_i * e * dt
                    self.bias_deg_s = b = b_max if b > b_max else -b_max if b < -b_max else b
                fb = k * e + b
                desired += f_max if fb > f_max else -f_max if fb < -f_max else fb
            self.reference = reference
        self.u = u = approach(self.u, turning.u_for(desired / (speed if speed > 1e-3 else 1e-3)), self._u_rate * dt)
        return u


def approach(value: float, target: float, step: float) -> float:
    """``value`` moved toward ``target`` by at most ``step``: every rate limit in the controller."""
    return target if abs(target - value) <= step else value + math.copysign(step, target - value)
