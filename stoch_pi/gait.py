"""The gait model: one set of kMPs and, per gait, a synergy matrix, replayed as q(phase) = P(phase)·S + Z, and
its turning synergies.

Between the synergies the runtime blends linearly and piecewise: S at u = 0, the arc at |u| = 0.5, the spin at
|u| = 1, with Z unchanged. A blend of two motions inside the joint limits stays inside them, so checking the
five synergies checks every u. The file format is ``gait_file``'s.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from stoch_pi import robot
from stoch_pi.errors import InputError, field_error
from stoch_pi.periodic import PeriodicSum, PeriodicTable

LIMIT_TOLERANCE_RAD = 1e-6


@dataclass
class Kmps:
    """The kinematic motion primitives: P (N samples x n_c components) over one cycle."""

    P: np.ndarray
    cumulative_variance: list[float]
    provenance: dict[str, Any] = field(default_factory=dict)

    @property
    def samples(self) -> int:
        return self.P.shape[0]

    @property
    def components(self) -> int:
        return self.P.shape[1]


@dataclass
class Synergy:
    """A synergy matrix over the library's kMPs and the frequency scale the gait cycles at with it."""

    S: np.ndarray
    frequency_scale: float = 1.0


@dataclass
class TurnSide:
    """One direction's turning: the arc (|u| = 0.5, turning while still walking on) and the spin (|u| = 1)."""

    arc: Synergy
    spin: Synergy

    def knots(self) -> tuple[Synergy, Synergy]:
        return self.arc, self.spin


def turn_weights(u: float) -> tuple[int, float, float]:
    """Where the turning amount u puts the blend: the side (0 left, 1 right) and how far along its two legs
    |u| is, straight -> arc and arc -> spin. Worked out once a tick for the cadence and every gait's pose (no
    builtin min or max, which cost more than the arithmetic)."""
    w = 2.0 * abs(u)
    return (0 if u >= 0.0 else 1), (w if w < 1.0 else 1.0), (w - 1.0 if w > 1.0 else 0.0)


STRAIGHT = turn_weights(0.0)


@dataclass
class Turning:
    """A gait's steering: the turning synergies and their measured response (yaw rate and forward speed at
    turning amounts u, at speed scale 1, as measured: the file keeps it whole).

    The runtime's feed-forward is the secant through each direction's peak, u = u_p·ω / ω_p (see ``peak``):
    measured responses are flat and noisy at small u, and inverting them made the loop's gain so high that u
    swung between full left and full right; the heading feedback does the rest. Beyond the peak more u turns
    less (the walk's first turning yawed 11.6 deg/s at u = 0.5 and 2.7 at u = 1), so u never goes there: the
    loop's gain would change sign, and the walk, driven to full turns by a small error, stalled with its heading
    held."""

    left: TurnSide
    right: TurnSide
    response_u: list[float]
    response_yaw_rate_deg_s: list[float]
    response_speed_mps: list[float]
    max_yaw_rate_deg_s: float
    provenance: dict[str, Any] = field(default_factory=dict)
    # the response measured again at slower cadences (frequency scales below 1), one row of each per scale: turning
    # does not scale with the cadence; read at construction (at_cadence keeps what it works out from them): change
    # them with dataclasses.replace
    cadence_scales: list[float] = field(default_factory=list)
    cadence_yaw_rate_deg_s: list[list[float]] = field(default_factory=list)
    cadence_speed_mps: list[list[float]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.response = TurnResponse(self.response_u, self.response_yaw_rate_deg_s, self.response_speed_mps)
        self.left_peak, self.right_peak = self.response.peaks
        self._at: dict[float, TurnResponse] = {1.0: self.response}
        # each way's secant as u_for reads it, (peak rate, its u; the right's u negative): u = |ω|/ω_p·u_p to the bit
        (reach_l, peak_l), (reach_r, peak_r) = self.left_peak, self.right_peak
        self._left = (peak_l, reach_l) if peak_l > 0.0 else (math.inf, 0.0)  # no turn that way: u = 0
        self._right = (peak_r, -reach_r) if peak_r > 0.0 else (math.inf, 0.0)

    def u_for(self, yaw_rate_deg_s: float) -> float:
        """The feed-forward turning amount for a yaw rate at speed scale 1, at most the peak's |u| (every tick)."""
        if yaw_rate_deg_s >= 0.0:
            peak, reach = self._left
            u = yaw_rate_deg_s / peak * reach
            return reach if u > reach else u
        peak, reach = self._right
        u = yaw_rate_deg_s / peak * -reach
        return reach if u < reach else u

    def at_cadence(self, scale: float) -> TurnResponse:
        """The response at a frequency scale: linear between the measured ones (the response's own is 1), held at
        the nearest beyond them; worked out once per scale (``vel`` asks for the same few dozen each time)."""
        response = self._at.get(scale)
        if response is None:
            scales = [*self.cadence_scales, 1.0]
            rows = [*zip(self.cadence_yaw_rate_deg_s, self.cadence_speed_mps, strict=True),
                    (self.response_yaw_rate_deg_s, self.response_speed_mps)]  # fmt: skip
            yaw, speed = (np.array([row[k] for row in rows], dtype=float) for k in (0, 1))
            if len(scales) == 1:  # measured at speed scale 1 only
                yaw_at, speed_at = yaw[0], speed[0]
            else:
                at = float(np.interp(scale, scales, np.arange(len(scales))))  # a fractional row index
                i = min(int(at), len(scales) - 2)
                f = at - i
                yaw_at, speed_at = ((1.0 - f) * a[i] + f * a[i + 1] for a in (yaw, speed))
            response = self._at[scale] = TurnResponse(self.response_u, yaw_at.tolist(), speed_at.tolist())
        return response


@dataclass
class TurnResponse:
    """Yaw rate and forward speed against the turning amount u, at one cadence (``Turning.at_cadence``), with
    what ``vel`` asks of it worked out once: each direction's peak, and the rising part inverted."""

    u: list[float]
    yaw_rate_deg_s: list[float]
    speed_mps: list[float]

    def __post_init__(self) -> None:
        self.peaks = (self.peak(1.0), self.peak(-1.0))
        self._rising = {d: tuple(np.array(a) for a in self._rising_part(d)) for d in (1.0, -1.0)}
        self._u, self._speed = np.array(self.u, dtype=float), np.array(self.speed_mps, dtype=float)
        self._v0 = float(np.interp(0.0, self._u, self._speed))

    def peak(self, direction: float) -> tuple[float, float]:
        """|u| and |yaw rate| of the outermost measured point one way (+1 left, -1 right) up to which the yaw
        rate keeps growing; (0, 0) if the first point already turns the wrong way."""
        points = sorted((direction * u, direction * w) for u, w in zip(self.u, self.yaw_rate_deg_s, strict=True)
                        if direction * u > 0.0)  # fmt: skip
        best = (0.0, 0.0)
        for u, w in points:
            if not w > best[1]:
                break
            best = (u, w)
        return best

    def _rising_part(self, direction: float) -> tuple[list[float], list[float]]:
        reach = self.peaks[0 if direction > 0.0 else 1][0]
        us, ws = [], []
        for u, w in sorted((direction * u, direction * w) for u, w in zip(self.u, self.yaw_rate_deg_s, strict=True)
                           if 0.0 <= direction * u <= reach):  # fmt: skip
            if not ws or w > ws[-1]:  # rising only (the gait's own veer at u = 0 may already turn this way)
                us.append(u)
                ws.append(w)
        return us, ws

    def u_measured(self, yaw_rate_deg_s: float) -> float:
        """The turning amount at which this response yaws this fast: inverted where it rises, from u = 0 to its
        peak (at most the peak's u). ``vel`` predicts the forward speed with it: the feed-forward's secant
        (``Turning.u_for``) asks too little of a response that rises steeply toward its peak, and the loop then
        turns u further, where the gait walks on slower (the trot at 15 deg/s: u 0.60 by the secant, 0.69
        measured)."""
        direction = 1.0 if yaw_rate_deg_s >= 0.0 else -1.0
        us, ws = self._rising[direction]
        return direction * float(np.interp(direction * yaw_rate_deg_s, ws, us))

    def speed_at(self, u: float) -> float:
        """Forward speed at turning amount u relative to u = 0 (1 = no slowdown)."""
        return float(np.interp(u, self._u, self._speed)) / self._v0 if self._v0 > 0 else 0.0


@dataclass
class SpeedCurve:
    """Measured forward speed against the frequency scale (nominal robot, heading held: how ``vel`` walks)."""

    frequency_scale: list[float]
    speed_mps: list[float]
    provenance: dict[str, Any] = field(default_factory=dict)

    def speeds(self, scales: np.ndarray) -> np.ndarray:
        """The speed at many scales in one call (``vel`` weighs a few dozen cadences inside a tick)."""
        return np.interp(scales, self.frequency_scale, self.speed_mps)

    def speed(self, scale: float) -> float:
        return float(self.speeds(scale))


@dataclass
class Measured:
    """How a gait walks in simulation through the whole runtime: on the nominal robot over a long horizon, and
    over seeded randomised robots (``stoch-pi bench-randomised``)."""

    nominal_seconds: float
    nominal_mps: float
    nominal_fell: bool
    trials: int
    trial_seconds: float
    median_mps: float
    worst_mps: float
    falls: int
    backwards: int
    provenance: dict[str, Any] = field(default_factory=dict)


@dataclass
class Gait:
    """One gait: a synergy over the library's kMPs, and how fast to cycle it."""

    name: str
    S: np.ndarray
    Z: np.ndarray
    frequency_hz: float
    phase_offsets: dict[str, float]
    description: str = ""
    reference_cycle: np.ndarray | None = None
    turning: Turning | None = None
    speed_curve: SpeedCurve | None = None
    measured: Measured | None = None
    provenance: dict[str, Any] = field(default_factory=dict)
    table: PeriodicTable | None = field(default=None, repr=False, compare=False)
    peak_rate_per_cycle: float = field(default=0.0, repr=False, compare=False)  # max |dq/dphase|, set with table
    # [Q, arc_L - Q, spin_L - arc_L, arc_R - Q, spin_R - arc_R]: one lookup gives every turning synergy
    steer_table: PeriodicTable | None = field(default=None, repr=False, compare=False)
    steer_peak_rate_per_cycle: float = field(default=0.0, repr=False, compare=False)  # includes frequency scale
    # the per-tick evaluators over those tables: (straight,) or (left, right), each with Z as its constant
    evaluators: tuple[PeriodicSum, ...] = field(default=(), repr=False, compare=False)
    # per side (left, right): the cadence's change along the turning blend, straight -> arc and arc -> spin
    cadence_steps: tuple[tuple[float, float], ...] = field(default=(), repr=False, compare=False)

    def q(self, phase: float) -> np.ndarray:
        """Joint angles (rad, joint order) at one phase (cycles)."""
        return self.table(phase)

    def pose(self, phase: float, turn=STRAIGHT, amplitude: float = 1.0, weight: float = 1.0) -> np.ndarray:
        """``weight · (Z + amplitude · (q - Z))`` with q the joint angles at one phase turning by ``turn``
        (``turn_weights(u)``, u in -1..1, + = left): the gait faded toward its mean posture, in one dot product
        (the controller's every tick; a blend of gaits is the sum of their weighted poses)."""
        wa = weight * amplitude
        if len(self.evaluators) == 1:
            return self.evaluators[0](phase, (wa,), weight - wa)
        side, a, b = turn
        return self.evaluators[side](phase, (wa, wa * a, wa * b), weight - wa)

    def turning_cycles(self) -> dict[str, np.ndarray]:
        """Each turning synergy's cycle at the table's knots, by ``{left,right}_{arc,spin}`` (none without
        turning): what the limits are checked on."""
        if self.steer_table is None:
            return {}
        y = self.steer_table.knots().reshape(-1, 5, 8)
        return {f"{side}_{knot}": y[:, 0] + y[:, i] + (y[:, i + 1] if knot == "spin" else 0.0)
                for side, i in (("left", 1), ("right", 3)) for knot in ("arc", "spin")}  # fmt: skip

    def dq_dphase(self, phase: float) -> np.ndarray:
        """Joint angle rate per cycle at one phase; multiply by the frequency for rad/s."""
        return self.table.derivative(phase)

    def q_many(self, phases: np.ndarray) -> np.ndarray:
        """Joint angles at many phases, shape (len(phases), 8)."""
        return self.table.many(phases)

    def peak_speed(self) -> float:
        """The largest joint speed (rad/s) this gait commands at its own frequency, turning included (a
        blend of two motions is never faster than the faster of them)."""
        return max(self.peak_rate_per_cycle, self.steer_peak_rate_per_cycle) * self.frequency_hz

    def frequency_factor(self, turn) -> float:
        """How much faster (or slower) the gait cycles while turning by ``turn`` (``turn_weights(u)``)."""
        if not self.cadence_steps:
            return 1.0
        side, a, b = turn
        to_arc, to_spin = self.cadence_steps[side]
        return 1.0 + a * to_arc + b * to_spin


def reconstruct(P: np.ndarray, S: np.ndarray, Z: np.ndarray) -> np.ndarray:
    """Q = P·S + Z over the sampled cycle, shape (N, 8)."""
    return P @ S + Z


@dataclass
class GaitLibrary:
    """A set of kMPs and the gaits built on them."""

    kmps: Kmps
    gaits: dict[str, Gait]
    provenance: dict[str, Any] = field(default_factory=dict)
    source: str = "<memory>"

    def __post_init__(self) -> None:
        for gait in self.gaits.values():
            build_table(gait, self.kmps.P)

    def __getitem__(self, name: str) -> Gait:
        try:
            return self.gaits[name]
        except KeyError:
            known = ", ".join(self.gaits) or "(none)"
            raise InputError(f"{self.source}: no gait named {name!r}; known: {known}") from None

    def __iter__(self) -> Iterator[Gait]:
        return iter(self.gaits.values())

    def names(self) -> list[str]:
        return list(self.gaits)

    def add(self, gait: Gait) -> Gait:
        """Add (or replace) a gait; its table is built and it is validated like a loaded one."""
        build_table(gait, self.kmps.P)
        check_motion(gait, self.source)
        self.gaits[gait.name] = gait
        return gait

    def save(self, path: str | os.PathLike) -> Path:
        """Write the library atomically as ``stoch-gaits/2`` YAML (``gait_file``)."""
        from stoch_pi.gait_file import save_library

        return save_library(self, path)


def build_table(gait: Gait, P: np.ndarray) -> None:
    """Precompute the gait's per-tick evaluator from the kMPs (done once, at load). An absurd synergy may
    overflow here; the motion check then refuses it by name, so numpy's own warnings would only be noise."""
    with np.errstate(over="ignore", invalid="ignore"):
        Q = reconstruct(P, gait.S, gait.Z)
        gait.table = PeriodicTable(Q)
        gait.peak_rate_per_cycle = float(np.abs(gait.table.knot_slopes()).max())
        gait.steer_table, gait.steer_peak_rate_per_cycle, gait.cadence_steps = None, 0.0, ()
        if gait.turning is None:
            gait.evaluators = (PeriodicSum(gait.table, [0], gait.Z),)
        else:
            left, right = gait.turning.left, gait.turning.right
            steps = [P @ (left.arc.S - gait.S), P @ (left.spin.S - left.arc.S),
                     P @ (right.arc.S - gait.S), P @ (right.spin.S - right.arc.S)]  # fmt: skip
            gait.steer_table = PeriodicTable(np.hstack([Q, *steps]))
            slopes = gait.steer_table.knot_slopes().reshape(-1, 5, 8)
            peaks = []  # each synergy's own peak rate at its own cadence; a blend is never faster than both ends
            for i, side in ((1, left), (3, right)):
                arc, spin = slopes[:, 0] + slopes[:, i], slopes[:, 0] + slopes[:, i] + slopes[:, i + 1]
                scale = max(1.0, side.arc.frequency_scale, side.spin.frequency_scale)
                peaks += [float(np.abs(arc).max()) * scale, float(np.abs(spin).max()) * scale]
            gait.steer_peak_rate_per_cycle = max(peaks)
            gait.evaluators = (
                PeriodicSum(gait.steer_table, [0, 1, 2], gait.Z),
                PeriodicSum(gait.steer_table, [0, 3, 4], gait.Z),
            )
            gait.cadence_steps = tuple((side.arc.frequency_scale - 1.0,
                                        side.spin.frequency_scale - side.arc.frequency_scale)
                                       for side in (left, right))  # fmt: skip


def check_motion(gait: Gait, src: str) -> None:
    """The whole reconstructed cycle, and each turning synergy's, must stay in the joint limits and under the
    joint speed limit."""
    _check_cycle(gait.table.knots(), gait.peak_rate_per_cycle, src, f"gaits.{gait.name}.S")
    for name, cycle in gait.turning_cycles().items():
        side, knot = name.split("_")
        _check_cycle(cycle, gait.steer_peak_rate_per_cycle, src, f"gaits.{gait.name}.turning.{side}.{knot}.S")
    speed = gait.peak_speed()
    if not speed <= robot.MAX_JOINT_SPEED_RAD_S:
        raise field_error(
            src,
            f"gaits.{gait.name}.frequency_hz",
            f"at {gait.frequency_hz:g} Hz the gait needs {math.degrees(speed):.0f} deg/s (turning included); "
            f"the servos allow {math.degrees(robot.MAX_JOINT_SPEED_RAD_S):.0f} deg/s",
        )


def _check_cycle(q: np.ndarray, peak_rate: float, src: str, where: str) -> None:
    if not (np.isfinite(q).all() and math.isfinite(peak_rate)):
        raise field_error(src, where, "the reconstruction P·S + Z overflows (NaN or infinite angles)")
    inside = (q >= robot.LOWER_LIMITS - LIMIT_TOLERANCE_RAD) & (q <= robot.UPPER_LIMITS + LIMIT_TOLERANCE_RAD)
    bad = np.flatnonzero(~inside.all(axis=0))  # written so that NaN fails it
    if bad.size:
        j = int(bad[0])
        lo, hi = math.degrees(robot.LOWER_LIMITS[j]), math.degrees(robot.UPPER_LIMITS[j])
        got = math.degrees(q[:, j].min()), math.degrees(q[:, j].max())
        raise field_error(
            src,
            where,
            f"joint {robot.JOINTS[j]} reaches {got[0]:.1f}..{got[1]:.1f} deg over the cycle; "
            f"allowed {lo:.0f}..{hi:.0f} deg",
        )
