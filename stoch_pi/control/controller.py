"""The gait controller: phase oscillator, gait blending, speed and turn, and the robot's modes.

q(t) = Z_mix + a(t) · (Q_mix(phase, u) - Z_mix), with

* phase: integrated frequency, so it is continuous under any change of gait or speed;
* Q_mix, Z_mix: a weighted sum of gaits. Q = P·S + Z is linear in S and Z, so blending the gaits' outputs is
  blending their synergies; a switch moves the weights along a smoothstep (zero slope at both ends), so the
  commanded angles stay continuous in position *and* velocity; a switch during a switch starts from the
  current mix; a switch takes ``blend_cycles`` gait cycles, or longer where moving the weights that fast on top
  of the gaits' own motion would outrun the servos (``switch_cycles``);
* a: the gait amplitude, 0 in ``stand`` (the gait's mean posture Z) and 1 in ``walk``, moved along a smoothstep,
  so starting and stopping walking are smooth and ``stop`` finishes in the stand pose;
* u: the turning amount in [-1, 1] (+ = left, counter-clockwise), which blends each gait's synergy toward its
  left or right turning synergy (``gait.Turning``, found in simulation by ``stoch-pi search-turning``); the
  ``Steering`` loop sets it every tick from the yaw-rate command and the IMU's heading. ``vel VX WZ`` picks the
  frequency scale and yaw rate that give both, from the gait's measured speed curve and turning response.

Modes (``modes.Modes``, where every change of mode is): ``limp`` (outputs off), ``stand``, ``walk``, ``rest``
(crouched, powered), ``fault`` (the safety layer's action). Leaving ``limp`` (power-on included) is a *soft
start*: from the measured pose the joints move to the stand pose along a smoothstep whose peak speed is
``soft_start_speed``. In its first ``POWER_ON_S`` (``starting``) the safety layer holds each reading to its
command tightly: a pose read wrong (an encoder off, or mirrored away from the zero pose, a servo zero off) shows
at power-on as the servo's jump toward its true pulse, and is cut.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from stoch_pi import robot
from stoch_pi.control.modes import FAULT, REST, STAND, WALK, Mode, Modes, smoothstep
from stoch_pi.control.steering import Steering, SteeringConfig, approach
from stoch_pi.errors import InputError
from stoch_pi.gait import Gait, GaitLibrary, turn_weights
from stoch_pi.hal.base import Command, State


def floor_mps(v_max: float) -> float:
    """A speed limit rounded down to the mm/s, so that no speed it refuses reads as inside it."""
    return math.floor(v_max * 1000.0) / 1000.0


def limit_mps(v_max: float) -> str:
    """A speed limit as an error prints it (``floor_mps``)."""
    return f"{floor_mps(v_max):.3f}"


@dataclass
class ControllerConfig:
    blend_cycles: float = 1.0  # gait switch duration, in gait cycles: short, a mix of two gaits is rarely a gait
    amplitude_s: float = 0.8  # stand <-> walk fade
    soft_start_speed: float = math.radians(60.0)  # peak joint speed of soft start and rest moves
    speed_range: tuple[float, float] = (0.3, 1.5)  # frequency scale accepted by `speed`
    speed_rate: float = 0.5  # frequency scale change per second
    rest_r_m: float = 0.155  # crouched pose: feet under the hips at this radius
    steering: SteeringConfig = field(default_factory=SteeringConfig)


def rest_pose(r: float) -> np.ndarray:
    hip, knee = robot.polar_to_joints(r, 0.0)
    return np.tile([float(hip), float(knee)], len(robot.LEGS))


MAX_TURN_DEG_S = 360.0  # a yaw-rate command beyond this is a typo, not a request (gaits cap far lower)
VEL_CHOICES_KEPT = 4096  # vel commands whose cadence is remembered (a stick's few distinct positions)


class Controller:
    def __init__(self, library: GaitLibrary, gait: str, config: ControllerConfig | None = None):
        self.library = library
        self.config = config or ControllerConfig()
        self.modes = Modes()
        self.phase = 0.0
        self._mix: dict[str, float] = {library[gait].name: 1.0}
        self._blend_from: dict[str, float] | None = None
        self._blend_to = gait
        self._next_gait: str | None = None  # asked for during a switch: starts when that one ends
        self.gait = self._blend_to  # the gait asked for last (a switch to it may be under way, or queued)
        self._blend_c0 = 0.0
        self._blend_cycles = self.config.blend_cycles  # this switch's length
        self.cycles = 0.0  # unwrapped phase: gait cycles since start
        self._walk_amount = 0.0  # the gait's amplitude a = smoothstep(this): 0 in stand, 1 walking
        self.speed = self.speed_target = 1.0
        self._speed_cap: float | None = None  # the mix's servo-speed cap; None: its gaits changed, recompute
        self._switch_need: dict[tuple[str, str, float], float] = {}  # _pair_cycles, per gait pair and cadence
        self.steering = Steering(self.config.steering)
        self.velocity: tuple[float, float] | None = None  # the last `vel` command, while it stands
        self._vel_choices: dict[tuple[str, float, float], tuple[float, float]] = {}  # (gait, vx, wz) -> cadence, speed
        self._enabled = False
        self._t: float | None = None
        self.last_q: np.ndarray | None = None
        self.fault_reason = ""
        self._rest = rest_pose(self.config.rest_r_m)
        self.pose_offset: np.ndarray | None = None  # added to the stand pose while standing: an excitation

    # ------------------------------------------------------------------------------------ requests

    def request_gait(self, name: str) -> None:
        """Switch gait: blended while a gait plays; at once while none does (limp, rest, a move to a pose: a move
        to the stand pose is turned toward the new gait's). A request during a switch is queued behind it, the
        latest replacing any queued before: a storm of requests costs the tick no more than one switch does
        (at most two gaits are ever mixed)."""
        gait = self.library[name]
        if self.modes.pose_move or self.modes.mode not in (STAND, WALK):
            self._switch_now(gait)
        elif self._blend_from is not None:
            self._next_gait = None if gait.name == self._blend_to else gait.name
            self.gait = gait.name
        elif gait.name != self._blend_to:
            self._start_switch(gait)

    def _start_switch(self, gait: Gait) -> None:
        self._blend_from = dict(self._mix)
        self._blend_to = gait.name
        self._blend_c0 = self.cycles
        self._blend_cycles = self.switch_cycles(gait)
        self._speed_cap = None
        self._next_gait = None
        self.gait = gait.name

    def _switch_now(self, gait: Gait) -> None:
        """No gait is playing: the new one replaces the mix; a move toward the stand pose goes to the new one's
        (a blend on top of the move would jump when the move ends)."""
        self._mix, self._blend_from, self._blend_to, self._next_gait = {gait.name: 1.0}, None, gait.name, None
        self.gait = gait.name
        self._speed_cap = None
        self.modes.retarget(gait.Z, self._t, self.config.soft_start_speed)

    def request_speed(self, scale: float) -> None:
        lo, hi = self.config.speed_range
        if isinstance(scale, bool) or not (isinstance(scale, (int, float)) and lo <= scale <= hi):
            raise InputError(f"speed must be a frequency scale in {lo}..{hi}, got {scale}")
        self.speed_target = float(scale)
        self.velocity = None

    def require_steering(self) -> Gait:
        gait = self.library[self.gait]
        if gait.turning is None or gait.speed_curve is None:
            raise InputError(
                f"gait {gait.name!r} has no turning synergies or speed curve (an old library?); "
                "add them with: stoch-pi search-turning LIBRARY --out LIBRARY"
            )
        return gait

    def request_turn(self, yaw_rate_deg_s: float) -> float:
        """Yaw rate in deg/s (+ = left); capped at what the gait can do. Returns the rate it was set to."""
        if isinstance(yaw_rate_deg_s, bool) or not (
            isinstance(yaw_rate_deg_s, (int, float)) and -MAX_TURN_DEG_S <= yaw_rate_deg_s <= MAX_TURN_DEG_S
        ):
            raise InputError(
                f"turn must be a yaw rate in -{MAX_TURN_DEG_S:g}..{MAX_TURN_DEG_S:g} deg/s, got {yaw_rate_deg_s}"
            )
        if yaw_rate_deg_s == 0.0:  # holding the heading needs no synergy; a gait without them just walks
            rate = 0.0
        else:
            cap = self.require_steering().turning.max_yaw_rate_deg_s
            rate = max(-cap, min(cap, float(yaw_rate_deg_s)))
        self.steering.command(rate)
        self.velocity = None
        return rate

    def _cadences(self) -> np.ndarray:
        """The frequency scales ``vel`` chooses among: the allowed range, up to the servo speed limit."""
        lo, hi = self.config.speed_range
        return np.linspace(lo, min(hi, self.max_speed_scale()), 49)

    def _cadence_for(self, curve, turning, vx_mps: float, wz: float) -> tuple[float, float]:
        """The cadence whose measured speed, slowed by this turn as measured at it, comes closest to ``vx_mps``
        (one that cannot reach the turn rate costs more), and that speed."""
        best = None
        cadences = self._cadences()
        for s, straight in zip(cadences, curve.speeds(cadences).tolist(), strict=True):
            forward, reach = straight, True  # the curve was measured heading held: u = 0 is it
            if wz:
                response = turning.at_cadence(float(s))  # as measured at that cadence
                reach = abs(wz) <= response.peaks[0 if wz > 0.0 else 1][1]
                forward *= response.speed_at(response.u_measured(wz))
            cost = abs(forward - vx_mps) + (0.0 if reach else 1.0) + 0.01 * abs(s - 1.0)
            if best is None or cost < best[0]:
                best = (cost, float(s), forward)
        return best[1], best[2]

    def fastest_mps(self) -> float:
        """The forward speed ``vel`` accepts at most: the most the gait's speed curve gives at any cadence it may
        choose (a measured curve need not peak at the fastest: the walk's does not)."""
        return float(self.require_steering().speed_curve.speeds(self._cadences()).max())

    def require_forward_speed(self, what: str) -> float:
        """``fastest_mps``, refused with a reason where the gait makes no headway with its heading held."""
        v_max = self.fastest_mps()
        if not v_max > 0.0:
            raise InputError(f"{what}: {self.gait} makes no headway with its heading held ({v_max:.2f} m/s at its "
                             "fastest cadence, as measured); steer another gait")  # fmt: skip
        return v_max

    def request_velocity(self, vx_mps: float, wz_deg_s: float) -> dict:
        """Forward speed and yaw rate: the frequency scale and turning that give both, from the gait's measured
        speed curve and turning response (open loop for the speed; the yaw rate is then tracked on the IMU).
        ``vel 0 0`` stands still."""
        gait = self.require_steering()
        curve, turning = gait.speed_curve, gait.turning
        v_max = self.require_forward_speed("vel")
        if isinstance(vx_mps, bool) or not (isinstance(vx_mps, (int, float)) and 0.0 <= vx_mps <= v_max):
            raise InputError(f"vel: forward speed must be in 0..{limit_mps(v_max)} m/s for {gait.name}, got {vx_mps}")
        if vx_mps == 0.0 and wz_deg_s == 0.0:
            if self.modes.mode is WALK:
                self.request_mode(Mode.STAND)
            self.request_turn(0.0)
            self.speed_target = 1.0
            return {"speed": 1.0, "turn": 0.0, "expected_vx_mps": 0.0}
        wz = self.request_turn(wz_deg_s)
        key = (gait.name, float(vx_mps), wz)
        choice = self._vel_choices.get(key)
        if choice is None:  # a joystick repeats its vel many times a second: the search is done once for each
            if len(self._vel_choices) >= VEL_CHOICES_KEPT:
                self._vel_choices.clear()
            choice = self._vel_choices[key] = self._cadence_for(curve, turning, vx_mps, wz)
        self.speed_target, forward = choice
        self.velocity = (float(vx_mps), wz)
        return {"speed": round(self.speed_target, 3), "turn": wz, "expected_vx_mps": round(forward, 3)}

    def expected_forward_mps(self) -> float:
        """The forward speed the gait's measurements give for what it is doing now: its speed curve at the present
        cadence, slowed as its turning response at that cadence is at the present turning amount, faded with the
        amplitude; 0 outside the gait (soft start, rest, limp). Dead reckoning, for a course: the turn on the
        spot that ``vel 0 W`` plans is not on the spot (the trot's spin backs off at 0.18 m/s)."""
        gait = self.require_steering()
        if self.modes.move is not None or self.modes.mode not in (WALK, STAND):
            return 0.0
        scale = round(self.speed, 2)  # at_cadence keeps what it works out per scale: a few dozen, not one a tick
        slowdown = gait.turning.at_cadence(scale).speed_at(self.steering.u)
        return gait.speed_curve.speed(scale) * slowdown * smoothstep(self._walk_amount)

    def stopping_distance_m(self) -> float:
        """How far the fade to ``stand`` walks on from now: half the fade's length at the present speed (the
        amplitude falls along a smoothstep, whose mean is 1/2). A course ends its last side this much early."""
        return 0.5 * self.config.amplitude_s * self.expected_forward_mps()

    def request_mode(self, mode: Mode | str) -> None:
        mode = Mode(mode)
        if mode is Mode.FAULT:
            raise InputError("fault is entered by the safety layer, not by request")
        self.fault_reason = ""
        if mode is not Mode.WALK:  # a later walk must not resume an old turn or speed
            self.steering.reset()
            self.speed_target, self.velocity = 1.0, None
        self.modes.request(mode, self._stand_pose, self._rest)

    @property
    def walking_next(self) -> bool:
        """A move under way (a soft start) ends in walking."""
        return self.modes.walk_after and self.modes.pose_move

    @property
    def outputs_off(self) -> bool:
        """The servos are unpowered now: limp, a limp fault, or a soft start still waiting for a pose."""
        return not self._enabled or (self.modes.mode is FAULT and self.modes.fault_limp)

    def enter_fault(self, reason: str, limp: bool) -> None:
        """The safety layer's call: crouch into the rest pose and hold it, or (``limp``) cut the outputs.
        A fault only ever moves the robot toward safer: with the outputs off it stays limp (a crouch would
        power a robot that may lie on its side), and a crouch already under way is not started again."""
        if not self.modes.fault(limp, self.outputs_off, self._rest):
            return  # limp absorbs every later fault; only an operator's command leaves it
        self.fault_reason = reason
        self.steering.reset()
        self.speed_target, self.velocity = 1.0, None

    @property
    def mode(self) -> Mode:
        return self.modes.mode

    @property
    def starting(self) -> bool:
        """The first moments of a soft start from the measured pose (``modes.POWER_ON_S``)."""
        return self.modes.starting

    # -------------------------------------------------------------------------------------- helpers

    def _stand_pose(self) -> np.ndarray:
        return sum(w * self.library[g].Z for g, w in self._mix.items())

    def _weights(self) -> dict[str, float]:
        """The mix of gaits during a switch (outside one it is ``_mix``, unchanged)."""
        w = smoothstep((self.cycles - self._blend_c0) / self._blend_cycles)
        mix = {g: (1.0 - w) * v for g, v in self._blend_from.items()}
        mix[self._blend_to] = mix.get(self._blend_to, 0.0) + w
        if w >= 1.0:
            self._blend_from = None
            mix = {self._blend_to: 1.0}
            self._speed_cap = None  # the new gait's alone, from this tick
            self._mix = mix
            if self._next_gait is not None:  # a request that came during this switch: its turn now
                self._start_switch(self.library[self._next_gait])
            return mix
        self._mix = mix
        return mix

    def switch_cycles(self, to: Gait) -> float:
        """How many cycles a switch from the present mix to ``to`` takes: ``blend_cycles``, or longer where the
        weights' own motion would outrun the servos at the present cadence (a bound into the walk in one cycle
        asked 1.1 % more than 461 deg/s). At points x along the switch, with weight w(x) and cadence f(x), the
        joints move at f·((1-w)·q_a' + w·q_b') + f·w'(x)/cycles·(q_b - q_a), checked at every phase; at most 4x
        (the limiter takes what remains)."""
        cycles = self.config.blend_cycles
        speed = math.ceil(self.speed * 100.0) / 100.0  # cached per 0.01 of cadence, rounded up (the safe side)
        need = max((self._pair_cycles(g, to.name, speed) for g in self._mix if g != to.name), default=cycles)
        return min(max(need, cycles), 4.0 * cycles)

    def _pair_cycles(self, a_name: str, b_name: str, speed: float) -> float:
        """``switch_cycles``'s need from one gait to another at one cadence: computed once (~80 us), then looked
        up, so repeated switch requests cost the tick a lookup."""
        key = (a_name, b_name, speed)
        need = self._switch_need.get(key)
        if need is None:
            a, b, top = self.library.gaits[a_name], self.library.gaits[b_name], robot.MAX_JOINT_SPEED_RAD_S
            x = np.linspace(0.05, 0.95, 10)[:, None, None]
            w, dw = x * x * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x)
            f = ((1.0 - w) * a.frequency_hz + w * b.frequency_hz) * speed
            own = f * ((1.0 - w) * a.table.knot_slopes()[::4] + w * b.table.knot_slopes()[::4])
            moving = f * dw * (b.table.knots()[::4] - a.table.knots()[::4])
            room = np.where(moving > 0.0, top - own, top + own)  # what the weights' motion may add, its way
            need = float((np.abs(moving) / room).max()) if (room > 0.0).all() else math.inf
            self._switch_need[key] = need
        return need

    def max_speed_scale(self) -> float:
        """The frequency scale at which the mixed gait reaches the servo speed limit, turning synergies included
        (so a turn can start at any cadence without outrunning the servos)."""
        peak = max(self.library.gaits[g].peak_speed() for g in self._mix)
        return robot.MAX_JOINT_SPEED_RAD_S / peak

    # --------------------------------------------------------------------------------------- update

    def update(self, state: State, t: float, dt: float) -> Command:
        """This tick's command from its validated state; ``dt`` is the tick's (0 on the first)."""
        self._t = t
        cfg = self.config
        modes = self.modes
        if modes.goal is not None:  # a move starts where the joints are: last command, or measured if limp
            if self._enabled and self.last_q is not None:
                start, measured = self.last_q, False
            elif state.q_valid.all():
                start, measured = state.q, True
            else:  # no pose to start from: the outputs stay off, and the move waits for valid readings
                return self._out(state.q.copy(), False)
            modes.start_move(start, t, cfg.soft_start_speed, measured)
        mix = self._mix if self._blend_from is None else self._weights()
        if self._speed_cap is None:  # once per mix of gaits, not every tick of a blend
            self._speed_cap = self.max_speed_scale()
        if self.speed != self.speed_target or self.speed > self._speed_cap:
            self.speed = approach(self.speed, min(self.speed_target, self._speed_cap), cfg.speed_rate * dt)
        gaits = self.library.gaits
        target = gaits[self._blend_to]
        steering = self.steering
        steering.sense(state.imu, dt)
        mode = modes.mode
        walking = mode is WALK and modes.move is None
        turn = turn_weights(steering.update(target, self.speed, walking, state.imu.valid, dt))
        if len(mix) > 1:  # a switch: each gait's cadence, weighted (a loop: sum() rounds differently from 3.12)
            base = 0.0
            for g, w in mix.items():
                gait = gaits[g]
                base += w * gait.frequency_hz * gait.frequency_factor(turn)
        else:
            base = target.frequency_hz * target.frequency_factor(turn)
        frequency = base * self.speed
        self.cycles += frequency * dt
        self.phase = self.cycles % 1.0

        if modes.move is not None:
            q, standing = modes.pose(t)
            if standing:
                self._walk_amount = 0.0
            return self._out(q, True)
        if modes.limp:
            return self._out(state.q.copy(), False)
        if mode is REST or mode is FAULT:
            return self._out(self._rest.copy(), True)

        # stand and walk: the gait, faded by the amplitude
        target_u = 1.0 if mode is WALK else 0.0
        if self._walk_amount != target_u:  # (walking on at full amplitude, the usual tick, skips the fade)
            self._walk_amount = approach(self._walk_amount, target_u, dt / cfg.amplitude_s)
        a = smoothstep(self._walk_amount)
        if len(mix) == 1:  # the usual tick: one gait, no blend
            q = target.pose(self.phase, turn, a)
            if self.pose_offset is not None and mode is STAND:  # (identification: joints moved about the stand)
                q += self.pose_offset
            return self._out(q, True)
        q = None
        for g, w in mix.items():  # the weighted poses summed into the first (each pose is a new array)
            pose = gaits[g].pose(self.phase, turn, a, w)
            q = pose if q is None else np.add(q, pose, out=q)
        return self._out(q, True)

    def _out(self, q: np.ndarray, enabled: bool) -> Command:
        """The command, and what the next soft start starts from: ``q`` is kept, so it must be a new array
        (the command may be changed downstream; this may not)."""
        self.last_q = q
        self._enabled = enabled
        return Command(q=q, enabled=enabled)

    def status(self) -> dict:
        return {
            "mode": str(self.mode),
            "gait": self.gait,
            "blending": self.blending,
            "phase": round(self.phase, 4),
            "speed": round(self.speed, 3),
            "speed_target": round(self.speed_target, 3),
            "vel": self.velocity,
            "turn": round(self.steering.command_deg_s, 2) if self.steering.engaged else None,  # yaw-rate command
            "turn_u": round(self.steering.u, 3),  # the turning amount it takes now
            "yaw_rate_deg_s": round(self.steering.yaw_rate_deg_s, 2),  # measured (IMU, low-passed)
            "heading_error_deg": round(self.steering.error_deg, 2),
            "heading_feedback": self.steering.feedback,  # walking steered by the IMU's heading this tick
            "fault": self.fault_reason or None,
            "pose_move": self.pose_move,  # soft start, rest: not walking
            "vx_mps": self._expected_vx(),  # forward speed the gait's measured speed curve gives now (None: none)
            "vel_max": self._vel_max(),  # what vel takes for this gait: its fastest m/s and yaw rate (None: none)
        }

    def _vel_max(self) -> tuple[float, float] | None:
        gait = self.library[self.gait]
        if gait.turning is None or gait.speed_curve is None:
            return None
        return (floor_mps(self.fastest_mps()), gait.turning.max_yaw_rate_deg_s)

    def _expected_vx(self) -> float | None:
        gait = self.library[self.gait]  # the gait require_steering reads (a switch to it may be queued)
        if gait.turning is None or gait.speed_curve is None:
            return None
        return round(self.expected_forward_mps(), 3)

    @property
    def blending(self) -> bool:
        """A gait switch is under way."""
        return self._blend_from is not None

    @property
    def pose_move(self) -> bool:
        """A move to a pose is under way or waiting (soft start, rest): not walking the gait."""
        return self.modes.pose_move
