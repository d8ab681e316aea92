"""The safety layer: the last word on every command, whatever the gait, the blend or the console asked for.

Invariants (property-tested): every enabled command is inside the joint limits, and moves no joint more than
``max_speed · dt`` from the previous one; the first enabled command after the outputs were off moves from the
*measured* pose, and only from a plausible one (every joint valid, inside its mechanical range): otherwise the
outputs stay off, so a servo never jumps at power-on.

What counts as a valid reading (the rest is invalid data, whatever the backend said):
a joint angle inside the mechanical range (``robot.plausible``: an encoder zero off by half a turn reads 180 deg),
and not *frozen* (a reading that has not changed by a single bit for FROZEN_LOOKS looks, 0.2 s at 100 Hz, while
its command moved ``frozen_travel_deg``: a leg pressed against the ground can stall for a few ticks, a dead
encoder stays put); an IMU sample whose orientation is a unit quaternion (norm within ``QUATERNION_NORM_TOL``) and
whose gyro rates are finite (a NaN heading would steer the gait past its turning synergies, and a NaN tilt reads
as level).

Faults and their actions (each recorded with time, kind and detail; a fault fires once and again only after
its condition has cleared):

* ``tilt``: the body's up axis more than ``tilt_limit_deg`` from vertical -> limp (a robot on its side cannot
  stand up; limp servos spare the gears and the fingers of whoever rights it);
* ``tracking``: a joint more than ``tracking_limit_deg`` from its command for ``tracking_window_s`` -> limp
  (a blocked or stalled joint);
* ``wiring``: a joint that follows another joint's command better than its own -> limp (control/wiring.py);
* ``calibration``: a joint whose reading does not follow its command as a true calibration would -> limp: in a
  soft start's first moments (``starting``), a reading more than ``start_tracking_deg`` from its command (the
  soft start moves from the *measured* pose: with an encoder 25 deg off or mirrored, or a servo zero off, the
  servo jumps toward its pulse at power-on and the reading shows it at once; the outputs are cut at the next
  tick); while powered, a mean reading ``offset_limit_deg`` from the mean command, or a reading moving
  against its command (control/wiring.py);
* ``sensor``: joint or IMU readings invalid for ``stale_ticks`` ticks in a row -> rest (crouch and hold), or
  stay limp if the outputs were off (a move needs a pose to start from);
* ``overrun``: ``overrun_limit`` late ticks within one second -> rest (the loop cannot keep its rate);
* ``bus``: a bus failed twice in one tick -> the loop cuts the outputs in that tick and stops (loop.py);
* ``power``: the backend found the servo driver reset (a brownout: hardware.py) -> limp; the driver's outputs are
  off already, and the next powered command sets it up again.

While a fault's cause is still present (``blocking()``: tilted, or readings invalid) no request may power the
servos: a latched fault cannot be walked out of. A fault only moves the robot toward safer (controller.py: limp
absorbs every later fault, a crouch is never started from limp); ``tilt`` and ``sensor`` may fire again once
their cause has cleared, the others once an operator has given a command (``acknowledge``).
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass
from operator import le, ne, or_, sub

import numpy as np

from stoch_pi import robot
from stoch_pi.control.wiring import WiringCheck
from stoch_pi.hal.base import Command, ImuSample, State

LIMP_FAULTS = ("tilt", "tracking", "wiring", "bus", "power", "calibration")
FAULT_KINDS = ("tilt", "tracking", "sensor", "overrun", "wiring", "bus", "power", "calibration")
ACKNOWLEDGED = {"tracking", "overrun", "wiring", "power", "calibration"}  # latched until an operator's command
TILT_HYSTERESIS_DEG = 5.0
KEEP_FAULTS = 100
QUATERNION_NORM_TOL = 0.1  # |q|^2 within 1 +- this: every backend's orientation is normalised
FROZEN_EVERY = 5  # ticks between two looks for a frozen reading
FROZEN_LOOKS = 4  # looks in a row without a change before a reading counts as frozen (a loaded joint may stall)


@dataclass
class SafetyConfig:
    max_speed: float = robot.MAX_JOINT_SPEED_RAD_S
    tilt_limit_deg: float = 40.0
    tracking_limit_deg: float = 30.0
    tracking_window_s: float = 0.5
    start_tracking_deg: float = 10.0  # a soft start's readings: sound robots stay well within it
    offset_limit_deg: float = 15.0  # 1 s mean reading - mean command: sound robots' gaits stay well within it
    stale_ticks: int = 5
    overrun_limit: int = 10
    frozen_travel_deg: float = 8.0


@dataclass
class Fault:
    t: float
    kind: str
    detail: str

    @property
    def limp(self) -> bool:
        return self.kind in LIMP_FAULTS


class Safety:
    def __init__(self, config: SafetyConfig | None = None, enabled_checks: tuple[str, ...] | None = None):
        self.config = config or SafetyConfig()
        all_checks = ("tilt", "tracking", "sensor", "overrun", "wiring")
        self.checks = set(enabled_checks if enabled_checks is not None else all_checks)
        self.faults: list[Fault] = []  # the last KEEP_FAULTS; fault_count counts them all
        self.fault_count = 0
        self.present: dict[str, str] = {}  # causes present in the last checked tick: they block powering up
        self._prev: np.ndarray | None = None  # the last command sent (or the measured pose while limp)
        self._prev_list: list[float] = []  # the same as plain floats, for the every-tick checks
        self._prev_enabled = False
        self._tracking_since: float | None = None
        self._invalid_ticks = 0
        self._overruns: deque[float] = deque()
        self._latched: set[str] = set()  # a fault fires once, then again only after its condition cleared
        self._last_read: list[float] | None = None
        self._cmd_at_change: list[float] | None = None  # per joint: the command when its reading last changed
        self._frozen_travel = math.radians(self.config.frozen_travel_deg)
        self._wiring = WiringCheck(offset_limit_deg=self.config.offset_limit_deg)
        self._start_limit = math.radians(self.config.start_tracking_deg)
        self._validated: State | None = None  # the state validate() returned last, and what it found in it
        self._valid, self._up = False, None
        self._n = 0
        self._frozen: np.ndarray | None = None
        self._still_looks = [0] * robot.N_JOINTS  # per joint: looks in a row with no change
        self._changed = [False] * robot.N_JOINTS  # per joint: its reading changed since the last look
        self._cos_tilt_clear = math.cos(math.radians(self.config.tilt_limit_deg - TILT_HYSTERESIS_DEG))
        self._tracking_limit = math.radians(self.config.tracking_limit_deg)

    # ---------------------------------------------------------------------------------------- checks

    def validate(self, state: State) -> State:
        """This tick's readings as far as they can be true: the state itself when they all can (the usual tick),
        else a copy with the joints that cannot (out of range, frozen) and an IMU sample that cannot (not a unit
        quaternion, a rate not finite) marked invalid. What the controller, the limiter and the observers see;
        ``check`` looks for faults in it."""
        up = _up_z(state.imu) if state.imu.valid else None
        joints_valid, q_valid = self._joints_valid(state)
        if state.imu.valid and up is None:
            state = dataclasses.replace(state, imu=dataclasses.replace(state.imu, valid=False))
        if not joints_valid:
            state = dataclasses.replace(state, q_valid=q_valid)
        self._validated, self._valid, self._up = state, joints_valid and state.imu.valid, up
        return state

    def _joints_valid(self, state: State) -> tuple[bool, np.ndarray]:
        """Whether every joint reading can be true, and per joint which can. Changes are noted every tick; the
        frozen verdict is renewed every FROZEN_EVERY ticks (cost), so a frozen joint is caught a few ticks later
        than a single tick could. The usual tick (all is well) stays in plain floats and C-level maps: numpy
        calls on 8 values cost more."""
        readings = state.q.tolist()
        last = self._last_read
        if last is not None and readings != last:
            self._changed = list(map(or_, self._changed, map(ne, readings, last)))
        self._last_read = readings
        self._n += 1
        if self._n % FROZEN_EVERY == 0:
            self._look_for_frozen(state.q)
        if self._frozen is None and all(map(le, map(abs, readings), _PLAUSIBLE)) and all(state.q_valid.tolist()):
            return True, state.q_valid  # abs(NaN) <= bound is False: a NaN reading takes the per-joint path below
        ok = robot.plausible(state.q) & state.q_valid
        if self._frozen is not None:
            ok &= ~self._frozen
        return bool(ok.all()), ok

    def _look_for_frozen(self, q: np.ndarray) -> None:
        """Renew the frozen verdict, in plain floats (eight numpy calls on 8 values cost ~5 us a look)."""
        if self._prev_enabled and self._cmd_at_change is not None:
            cmd, looks, travel, frozen = self._cmd_at_change, self._still_looks, self._frozen_travel, None
            for j, (changed, sent) in enumerate(zip(self._changed, self._prev_list, strict=True)):
                if changed:
                    cmd[j], looks[j] = sent, 0
                else:
                    looks[j] += 1
                    if looks[j] >= FROZEN_LOOKS and abs(sent - cmd[j]) > travel:
                        frozen = np.zeros(robot.N_JOINTS, dtype=bool) if frozen is None else frozen
                        frozen[j] = True
            self._frozen = frozen  # the usual verdict: none, and nothing to apply
        else:
            self._cmd_at_change = q.tolist() if self._prev is None else list(self._prev_list)
            self._still_looks = [0] * robot.N_JOINTS
            self._frozen = None
        self._changed = [False] * robot.N_JOINTS

    def check(self, state: State, t: float, dt: float, overruns: int = 0, starting: bool = False) -> Fault | None:
        """Look for a new fault in this tick's validated state (one not validated this tick is validated first);
        returns it (once) so the loop can act on it. ``dt``: the tick's, 0 on the first. ``starting``: the first
        moments of a soft start from limp (modes.POWER_ON_S), when the encoders must prove the pose."""
        if state is not self._validated:
            state = self.validate(state)
        cfg = self.config
        fault = None
        valid, up = self._valid, self._up
        present, latched = self.present, self._latched
        if present:
            present.clear()
        if not valid:
            bad = [j for j, ok in zip(robot.JOINTS, state.q_valid, strict=True) if not ok]
            present["sensor"] = f"{', '.join(bad) if bad else 'IMU'} invalid"
        if "sensor" in self.checks:
            self._invalid_ticks = 0 if valid else self._invalid_ticks + 1
            if valid and latched:
                latched.discard("sensor")
            if self._invalid_ticks >= cfg.stale_ticks and "sensor" not in latched:
                fault = Fault(t, "sensor", f"{present['sensor']} for {self._invalid_ticks} ticks")
        if "tilt" in self.checks and up is not None:
            z = up  # compared as cosines: degrees only for the message
            if z > self._cos_tilt_clear:
                if latched:
                    latched.discard("tilt")
            else:
                tilt = math.degrees(math.acos(max(-1.0, min(1.0, z))))
                present["tilt"] = f"body tilted {tilt:.0f} deg (limit {cfg.tilt_limit_deg:.0f})"
                if fault is None and tilt > cfg.tilt_limit_deg and "tilt" not in self._latched:
                    fault = Fault(t, "tilt", present["tilt"])
        moving = self._prev_enabled and self._prev is not None
        if state.faults and fault is None and "power" not in latched:
            fault = Fault(t, "power", state.faults[0])
        if fault is None and "tracking" in self.checks and moving:
            if starting:
                fault = self._check_start(state, valid, t)
            elif "tracking" not in latched:
                if valid and max(map(abs, map(sub, self._last_read, self._prev_list))) <= self._tracking_limit:
                    self._tracking_since = None  # the usual tick: every joint close to its command
                else:
                    fault = self._check_tracking(state, valid, t)
        if "wiring" in self.checks:
            if moving and valid:
                problem = self._wiring.update(self._prev, state.q, dt)
                if fault is None and problem is not None and problem[0] not in latched:
                    fault = Fault(t, *problem)
            else:
                self._wiring.reset()
        if fault is None and "overrun" in self.checks:
            if overruns:
                self._overruns.extend([t] * overruns)
            while self._overruns and t - self._overruns[0] > 1.0:
                self._overruns.popleft()
            if len(self._overruns) >= cfg.overrun_limit and "overrun" not in latched:
                fault = Fault(t, "overrun", f"{len(self._overruns)} late ticks in 1 s")
                self._overruns.clear()
        if fault is not None:
            self._latched.add(fault.kind)
            self._add(fault)
            self._tracking_since = None
            self._invalid_ticks = 0
            self._wiring.reset()
        return fault

    def _worst_error(self, state: State, valid: bool) -> tuple[int, float]:
        """The joint furthest from the last command sent, and how far (invalid readings left out)."""
        err = np.abs(state.q - self._prev)
        if not valid:
            err[~state.q_valid] = 0.0
        worst = int(np.argmax(err))
        return worst, float(err[worst])

    def _check_tracking(self, state: State, valid: bool, t: float) -> Fault | None:
        """A joint off its command (or a reading invalid): a fault once one has been off for the window."""
        worst, err = self._worst_error(state, valid)
        if not err > self._tracking_limit:  # (NaN-proof: as before, only a real excess counts)
            self._tracking_since = None
            return None
        self._tracking_since = t if self._tracking_since is None else self._tracking_since
        if t - self._tracking_since < self.config.tracking_window_s:
            return None
        return Fault(t, "tracking", f"{robot.JOINTS[worst]} {math.degrees(err):.0f} deg from its command "
                     f"for {t - self._tracking_since:.2f} s")  # fmt: skip

    def _check_start(self, state: State, valid: bool, t: float) -> Fault | None:
        """A soft start's first moments: every reading within ``start_tracking_deg`` of its command."""
        worst, err = self._worst_error(state, valid)
        if not err > self._start_limit or "calibration" in self._latched:
            return None
        return Fault(t, "calibration", f"{robot.JOINTS[worst]} reads {math.degrees(err):.0f} deg from its "
                     "command in the soft start: its encoder or servo calibration (zero, direction) is wrong "
                     "(stoch-pi calibrate)")  # fmt: skip

    def acknowledge(self) -> None:
        """An operator's command: faults without a cause that can be seen clearing (tracking, overrun, wiring)
        may fire again from now on. Until then each is latched: it fired once and holds its action. ``power``
        too: its cause is cured by the powered command that follows."""
        self._latched -= ACKNOWLEDGED
        self._tracking_since = None
        self._overruns.clear()
        self._wiring.reset()

    def blocking(self) -> str | None:
        """Why the servos may not be powered now (a fault's cause still present), or None."""
        if not self.present:
            return None
        return "; ".join(f"{kind}: {detail}" for kind, detail in self.present.items())

    def record(self, kind: str, detail: str, t: float) -> None:
        """A fault found outside ``check`` (the loop's bus failures)."""
        self._add(Fault(t, kind, detail))

    def _add(self, fault: Fault) -> None:
        self.faults.append(fault)
        self.fault_count += 1
        if len(self.faults) > KEEP_FAULTS:
            del self.faults[0]

    # ---------------------------------------------------------------------------------------- filter

    def limit(self, command: Command, state: State, dt: float) -> Command:
        """Clamp into the joint limits and the rate limit; never raises."""
        if not command.enabled or (not self._prev_enabled and not _plausible_pose(state)):
            self._prev_enabled = False  # outputs off; and never power up from a pose that cannot be true
            self._prev = state.q.copy()
            self._prev_list = self._prev.tolist()
            return command if not command.enabled else Command(q=self._prev, enabled=False)
        ref = self._prev_list if self._prev_enabled else robot.clip_to_limits(state.q).tolist()
        step = self.config.max_speed * (dt if dt > 0.0 else 0.0)  # a NaN dt holds every joint
        out = []  # one pass over plain floats: ~3x cheaper than numpy's calls on 8 values, the same numbers
        for c, r, lower, upper in zip(command.q.tolist(), ref, _LOWER, _UPPER, strict=True):
            lo, hi = r - step, r + step
            lo, hi = (lower if lower > lo else lo), (upper if upper < hi else hi)
            out.append(r if c != c else hi if c > hi else lo if c < lo else c)  # a NaN holds its joint
        q = np.array(out)
        self._prev, self._prev_list = q, out
        self._prev_enabled = True
        return Command(q=q, enabled=True)

    def status(self) -> list[dict]:
        return [{"t": round(f.t, 3), "kind": f.kind, "detail": f.detail} for f in self.faults[-10:]]


_LOWER, _UPPER = robot.LOWER_LIMITS.tolist(), robot.UPPER_LIMITS.tolist()
_PLAUSIBLE = robot.PLAUSIBLE_BOUND_RAD.tolist()


def _up_z(imu: ImuSample) -> float | None:
    """z of the body's up axis in the world (1 level, 0 on its side), or None for a sample that cannot be true:
    not a unit quaternion, or a rate that is not finite. Plain floats; NaN fails every comparison."""
    w, x, y, z = imu.quaternion.tolist()
    gx, gy, gz = imu.gyro.tolist()
    rates = gx + gy + gz  # inf or NaN in any of them makes the sum's difference from itself NaN
    if abs(w * w + x * x + y * y + z * z - 1.0) <= QUATERNION_NORM_TOL and rates - rates == 0.0:
        return 1.0 - 2.0 * (x * x + y * y)
    return None


def _plausible_pose(state: State) -> bool:
    return bool(state.q_valid.all() and robot.plausible(state.q).all())
