"""The robot's modes and every change between them, in one place (the controller asks; this decides).

Modes: ``limp`` (outputs off), ``stand``, ``walk``, ``rest`` (crouched, powered), ``fault`` (the safety layer's
action: crouched, or limp). A *move* takes the joints to a pose along a smoothstep: its goal is set when it is
asked for and it starts at the next tick, from where the joints are (the last command, or the measured pose
when the outputs were off: a soft start). The changes, request by request:

    limp            from anything: limp at once (a move is dropped)
    rest            from anything: a move to the rest pose, then rest
    stand / walk    from limp, rest or fault: a move to the stand pose (a soft start), then stand, or walk
                    from stand or walk during a move: the same move, ending in what was asked last
                    from stand or walk otherwise: at once (the gait's amplitude fades in or out)
    fault, limp     from anything but a limp fault: limp at once
    fault, crouch   with the outputs off: a limp fault (a crouch would power a robot that may lie on its
                    side); while crouching for a fault already: unchanged; else a move to the rest pose
    a limp fault absorbs every later fault: only an operator's request leaves it
    a move ends     in stand: walk if walk was asked for during it; in rest or fault: held there
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np


class Mode(StrEnum):
    LIMP = "limp"
    STAND = "stand"
    WALK = "walk"
    REST = "rest"
    FAULT = "fault"


def smoothstep(u: float) -> float:
    u = 0.0 if u < 0.0 else 1.0 if u > 1.0 else u  # as min(max(u, 0), 1), NaN included, at a fifth of the cost
    return u * u * (3.0 - 2.0 * u)


class PoseMove:
    """From one pose to another along a smoothstep, timed so the fastest joint peaks at ``speed`` rad/s."""

    def __init__(self, start: np.ndarray, goal: np.ndarray, t0: float, speed: float):
        self.start, self.goal, self.t0 = np.array(start, float), np.array(goal, float), t0
        distance = float(np.abs(self.goal - self.start).max())
        self.duration = 1.5 * distance / speed  # peak slope of smoothstep is 1.5
        self._delta = self.goal - self.start

    def at(self, t: float) -> np.ndarray:
        if self.duration <= 0.0:
            return self.goal.copy()
        return self.start + smoothstep((t - self.t0) / self.duration) * self._delta

    def done(self, t: float) -> bool:
        return t - self.t0 >= self.duration


POWER_ON_S = 0.15  # a soft start's first moments: its command has barely left the measured pose (a smoothstep
# starts flat), so a reading that leaves it then is a pose read wrong, not a loaded servo's lag

# The tick compares modes often: a module global is a far cheaper lookup than an enum's class attribute.
LIMP, STAND, WALK, REST, FAULT = Mode.LIMP, Mode.STAND, Mode.WALK, Mode.REST, Mode.FAULT


class Modes:
    """The mode machine: the mode, the move under way (or waiting to start), what a move ends in, and whether a
    fault left the outputs off. Every change of ``mode`` is a method here."""

    def __init__(self):
        self.mode = LIMP
        self.move: PoseMove | None = None
        self.goal: np.ndarray | None = None  # a move asked for, starting at the next tick
        self.walk_after = False  # the move ends in walking
        self.fault_limp = False  # in fault: the outputs off (else crouched)
        self.starting = False  # the first POWER_ON_S of a move from the measured pose (a soft start)

    @property
    def pose_move(self) -> bool:
        """A move to a pose is under way or waiting: not playing the gait."""
        return self.move is not None or self.goal is not None

    @property
    def limp(self) -> bool:
        """The outputs are off by the mode: limp, or a limp fault."""
        return self.mode is LIMP or (self.mode is FAULT and self.fault_limp)

    def request(self, mode: Mode, stand_pose, rest_pose: np.ndarray) -> None:
        """An operator's request (not ``fault``). ``stand_pose``: a callable, the present gaits' mean posture."""
        if mode is LIMP:
            self.mode, self.move, self.goal, self.starting = LIMP, None, None, False
        elif mode is REST:
            self._begin(rest_pose, REST)
        elif self.mode in (LIMP, REST, FAULT):
            self._begin(stand_pose(), STAND, walk_after=mode is WALK)
        elif self.pose_move:
            self.walk_after = mode is WALK
        else:
            self.mode = mode

    def fault(self, limp: bool, outputs_off: bool, rest_pose: np.ndarray) -> bool:
        """The safety layer's: limp, or crouch. False when a limp fault already holds (nothing changes)."""
        if self.mode is FAULT and self.fault_limp:
            return False
        limp = limp or outputs_off
        crouching = self.mode is FAULT and not limp
        self.fault_limp = limp
        if limp:
            self.mode, self.move, self.goal, self.starting = FAULT, None, None, False
        elif not crouching:
            self._begin(rest_pose, FAULT)
        return True

    def retarget(self, goal: np.ndarray, t: float | None, speed: float) -> None:
        """The gait changed while no gait plays: a move toward the stand pose goes to the new one's instead (a
        blend on top of the move would jump when the move ends); rest and fault moves keep the rest pose."""
        if self.mode is not STAND:
            return
        if self.goal is not None:
            self.goal = goal.copy()
        elif self.move is not None and t is not None:
            self.move = PoseMove(self.move.at(t), goal, t, speed)

    def start_move(self, start: np.ndarray, t: float, speed: float, measured: bool) -> None:
        """The move asked for starts now, from ``start``: the measured pose (the outputs were off: the encoders
        have yet to prove it, ``starting``) or the last command."""
        self.move = PoseMove(start, self.goal, t, speed)
        self.starting = measured
        self.goal = None

    def pose(self, t: float) -> tuple[np.ndarray, bool]:
        """The move's pose at ``t``, and whether the move ended here in stand (walk, if that was asked for during
        it: the gait then plays from its mean posture). A move ending in rest or a fault holds that pose."""
        move = self.move
        q = move.at(t)
        if self.starting and t - move.t0 >= POWER_ON_S:
            self.starting = False
        if not move.done(t):
            return q, False
        standing = self.mode is STAND
        self.move, self.starting = None, False
        if standing and self.walk_after:
            self.mode = WALK
        self.walk_after = False
        return q, standing

    def _begin(self, goal: np.ndarray, then: Mode, walk_after: bool = False) -> None:
        self.mode, self.goal, self.move, self.walk_after = then, goal, None, walk_after
