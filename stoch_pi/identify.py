"""``stoch-pi identify --record``: the identification routine, run by the runtime with all its safety.

On the calibration stand (legs free), after the soft start to the stand pose, each joint in turn is moved about
its stand angle while the others hold: steps (``+A, -A, +A, 0``, each held so the servo settles: its stiffness,
damping, latency and offset; the double steps saturate it: its no-load speed), then a chirp whose amplitude
keeps its peak speed within a share of the servo's (the damping across frequencies). The moves are added to the
stand pose (``Controller.pose_offset``), so every command still passes the limiter and every fault check; a
fault ends the routine where it is. The telemetry (commanded and measured angles, every tick) is what
``stoch-pi identify TELEMETRY --out robot.yaml`` fits a robot profile to.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stoch_pi import robot
from stoch_pi.control.controller import Controller, Mode
from stoch_pi.control.loop import TickRecord


@dataclass(frozen=True)
class Excitation:
    """One joint's moves, then the next's: the schedule as a function of time from the first stand tick."""

    joints: tuple[int, ...] = tuple(range(robot.N_JOINTS))
    step_rad: float = math.radians(12.0)
    hold_s: float = 0.5  # each step held: a servo settles within ~0.1 s
    chirp_rad: float = math.radians(8.0)
    chirp_s: float = 4.0
    chirp_hz: tuple[float, float] = (0.5, 6.0)
    speed_share: float = 0.4  # the chirp's peak speed at most this share of the model's no-load speed
    settle_s: float = 0.5  # before a joint's steps, and after its chirp

    STEPS = (1.0, -1.0, 1.0, 0.0)  # in units of step_rad

    @property
    def joint_s(self) -> float:
        return self.settle_s + len(self.STEPS) * self.hold_s + self.chirp_s + self.settle_s

    @property
    def duration_s(self) -> float:
        return len(self.joints) * self.joint_s

    def segment(self, k: int) -> tuple[float, float]:
        """Joint ``joints[k]``'s span of the schedule (s)."""
        return k * self.joint_s, (k + 1) * self.joint_s

    def joint_offset(self, u: float) -> float:
        """The moved joint's offset from its stand angle, ``u`` s into its span."""
        u -= self.settle_s
        if u < 0.0:
            return 0.0
        steps = len(self.STEPS) * self.hold_s
        if u < steps:
            return self.STEPS[int(u // self.hold_s)] * self.step_rad
        u -= steps
        if u >= self.chirp_s:
            return 0.0
        f0, f1 = self.chirp_hz
        rate = (f1 - f0) / self.chirp_s
        f = f0 + rate * u
        amplitude = min(self.chirp_rad, self.speed_share * robot.MAX_JOINT_SPEED_RAD_S / (2.0 * math.pi * f))
        return amplitude * math.sin(2.0 * math.pi * (f0 * u + 0.5 * rate * u * u))

    def notes(self) -> dict:
        """The schedule, for the telemetry's header: the fit finds each joint's span from it."""
        return {"joints": [robot.JOINTS[j] for j in self.joints], "joint_s": self.joint_s, "hold_s": self.hold_s,
                "step_deg": math.degrees(self.step_rad), "chirp_hz": list(self.chirp_hz)}  # fmt: skip

    def offset(self, t: float, stand: np.ndarray | None = None) -> np.ndarray | None:
        """Every joint's offset at ``t`` (None once the schedule is over); ``stand``: the pose they move about."""
        if not 0.0 <= t < self.duration_s:
            return None
        k = int(t // self.joint_s)
        out = np.zeros(robot.N_JOINTS)
        out[self.joints[k]] = self.joint_offset(t - k * self.joint_s)
        return out


@dataclass(frozen=True)
class Squat:
    """On the ground: the body lowered and raised slowly (every foot along its leg's radius), so the joints carry
    the robot's weight across many encoder counts: the sag under that weight, with the servos' stiffness known
    from the stand, is the robot's mass (the payload)."""

    depth_m: float = 0.015  # each foot's radius moves +-this
    period_s: float = 4.0
    cycles: int = 2
    settle_s: float = 1.0  # standing still before and after

    @property
    def duration_s(self) -> float:
        return 2.0 * self.settle_s + self.cycles * self.period_s

    def notes(self) -> dict:
        return {"squat_depth_m": self.depth_m, "squat_period_s": self.period_s, "duration_s": self.duration_s}

    def offset(self, t: float, stand: np.ndarray | None = None) -> np.ndarray | None:
        if not 0.0 <= t < self.duration_s:
            return None
        u = t - self.settle_s
        if stand is None or not 0.0 <= u < self.cycles * self.period_s:
            return np.zeros(robot.N_JOINTS)
        r, alpha = robot.joints_to_polar(stand[0::2], stand[1::2])
        hip, knee = robot.polar_to_joints(r + self.depth_m * math.sin(2.0 * math.pi * u / self.period_s), alpha)
        out = np.empty(robot.N_JOINTS)
        out[0::2], out[1::2] = hip - stand[0::2], knee - stand[1::2]
        return out


class ExcitationDriver:
    """Observer: once the robot stands (the soft start done), sets the controller's ``pose_offset`` for the next
    tick from the schedule; ends with the schedule, or at once when the mode leaves stand (a fault, an operator)."""

    def __init__(self, excitation: Excitation | Squat, controller: Controller, period: float):
        self.excitation, self.controller, self.period = excitation, controller, period
        self.t0: float | None = None
        self.stand: np.ndarray | None = None  # the pose the joints move about: the command when standing began
        self.over = False
        self.aborted = ""

    def __call__(self, record: TickRecord) -> None:
        if self.over:
            return
        standing = record.mode is Mode.STAND and not self.controller.pose_move
        if self.t0 is None:
            if standing:
                self.t0 = record.t + self.period  # the next tick is the schedule's first
                self.stand = record.command.q.copy()
            else:
                return
        elif not standing:
            self.aborted = f"stopped in {record.mode} at {record.t - self.t0:.2f} s of the routine"
            self._end()
            return
        offset = self.excitation.offset(record.t + self.period - self.t0, self.stand)
        if offset is None:
            self._end()
        else:
            self.controller.pose_offset = offset

    def _end(self) -> None:
        self.controller.pose_offset = None
        self.over = True


def record_routine(args, excitation: Excitation | None = None) -> dict:
    """Run the routine on a backend (``stoch-pi identify --record``): stand, excite each joint (on the stand) or
    squat (``--ground``), rest, limp. ``excitation``: another schedule than the default's (its joints replace
    ``--joints``)."""
    from stoch_pi.config import RunOptions
    from stoch_pi.errors import InputError
    from stoch_pi.run import run

    ground = bool(getattr(args, "ground", False))
    joints = tuple(range(robot.N_JOINTS))
    if args.joints:
        names = [j.strip() for j in args.joints.split(",")]
        unknown = [j for j in names if j not in robot.JOINTS]
        if unknown or not names:
            raise InputError(f"--joints: {', '.join(unknown) or '(none)'}: expected some of {', '.join(robot.JOINTS)}")
        if ground:
            raise InputError("--joints: the ground part moves every joint (a squat); leave --joints out")
        joints = tuple(robot.JOINTS.index(j) for j in names)
    schedule = Squat() if ground else excitation or Excitation(joints=joints)
    part = {"part": "ground", "legs_free": False} if ground else {"part": "stand", "legs_free": True}
    simulated = args.backend in ("sim", "emulated")
    options = RunOptions(backend=args.backend, gait=args.gait, mode="stand", telemetry=args.record,
                         calibration=args.calibration, robot=args.robot, library=args.library,
                         seed=args.seed or 0, realtime=args.realtime, on_stand=simulated and not ground,
                         telemetry_notes={"routine": "identify", **part, **schedule.notes()})  # fmt: skip
    drivers: list[ExcitationDriver] = []

    def routine(controller: Controller) -> ExcitationDriver:
        drivers.append(ExcitationDriver(schedule, controller, 1.0 / options.rate_hz))
        return drivers[0]

    summary = run(options, routine=routine)
    driver = drivers[0]
    summary["routine"] = part["part"]
    summary["routine_s"] = round(schedule.duration_s, 3)
    if not ground:
        summary["routine_joints"] = [robot.JOINTS[j] for j in schedule.joints]
    if driver.aborted or not driver.over:
        summary["routine_stopped"] = driver.aborted or "the run ended before the routine did"
    return summary
