"""A source gait that needs no learning: a parametric foot path in the paper's polar action space.

Each leg's foot follows one closed path in (r, alpha) per cycle, delayed by the leg's footfall phase:

* stance (leg phase psi in [0, D)): the foot slides back along a straight line at depth h below the hip,
  alpha from bias + A to bias - A at constant rate, r = h / cos(alpha) (so it stays on the ground line);
* swing (psi in [D, 1)): alpha returns from bias - A to bias + A along a cubic whose end slopes match the
  stance rate (C¹ at both touch-down and lift-off), and the foot is raised by lift·sin(pi·s).

The parameters are what the search (``stoch-pi search-foot-path``) tunes against the model. The joint angles come
from robot.polar_to_joints; a path that leaves the action space (r in [15, 24] cm, alpha in [-30, 30] deg),
the joint limits or 90 % of the servo speed limit is refused rather than clipped.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from stoch_pi import robot
from stoch_pi.errors import InputError

SPEED_MARGIN = 0.9
"""A path may command at most 90 % of the servo speed: the measured motion overshoots the command a little,
and the gait extracted from it (which replays the measured motion) must still be within the limit."""


@dataclass(frozen=True)
class FootPath:
    frequency_hz: float = 2.5
    depth_m: float = 0.19  # h: hip-to-ground distance during stance
    sweep_rad: float = 0.25  # A: half the stance sweep of alpha
    lift_m: float = 0.03
    duty: float = 0.5  # D: fraction of the cycle in stance
    bias_rad: float = 0.0  # shifts the whole sweep forward (+) or back (-)

    def polar(self, psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Foot (r, alpha) at leg phases psi (cycles)."""
        psi = np.asarray(psi, dtype=float) % 1.0
        D, A, b, h = self.duty, self.sweep_rad, self.bias_rad, self.depth_m
        stance = psi < D
        s_st = psi / D
        s_sw = (psi - D) / (1.0 - D)
        alpha_st = b + A - 2.0 * A * s_st
        # swing: cubic Hermite from b-A to b+A in s; end slopes equal the stance rate, in units of s
        m = -2.0 * A * (1.0 - D) / D
        s = s_sw
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        alpha_sw = h00 * (b - A) + h10 * m + h01 * (b + A) + h11 * m
        alpha = np.where(stance, alpha_st, alpha_sw)
        r = h / np.cos(alpha) - np.where(stance, 0.0, self.lift_m * np.sin(np.pi * np.clip(s_sw, 0.0, 1.0)))
        return r, alpha

    def joint_cycle(self, phase_offsets: dict[str, float], samples: int = 512) -> np.ndarray:
        """Joint angles (samples, 8) over one cycle on the uniform grid."""
        grid = np.arange(samples) / samples
        q = np.empty((samples, robot.N_JOINTS))
        for leg in robot.LEGS:
            r, alpha = self.polar(grid - phase_offsets[leg])
            hip, knee = robot.polar_to_joints(r, alpha)
            h, k = robot.leg_columns(leg)
            q[:, h], q[:, k] = hip, knee
        return q

    def problems(self, phase_offsets: dict[str, float]) -> list[str]:
        """Why this path cannot be run (empty if it can)."""
        out = []
        if not 0.2 <= self.duty <= 0.9:
            out.append(f"duty {self.duty:.2f} outside 0.2..0.9")
        if not 0.1 <= self.frequency_hz <= 6.0:
            out.append(f"frequency {self.frequency_hz:.2f} Hz outside 0.1..6")
        if out:
            return out
        r, alpha = self.polar(np.arange(512) / 512)
        lo_r, hi_r = robot.R_RANGE_M
        lo_a, hi_a = robot.ALPHA_RANGE_RAD
        if r.min() < lo_r - 1e-9 or r.max() > hi_r + 1e-9:
            out.append(f"r spans {100 * r.min():.1f}..{100 * r.max():.1f} cm, outside 15..24 cm")
        if alpha.min() < lo_a - 1e-9 or alpha.max() > hi_a + 1e-9:
            out.append(
                f"alpha spans {math.degrees(alpha.min()):.1f}..{math.degrees(alpha.max()):.1f} deg, outside -30..30 deg"
            )
        if out:
            return out
        q = self.joint_cycle(phase_offsets)
        if not robot.within_limits(q).all():
            out.append("joint limits exceeded")
        speed = np.abs(np.diff(np.vstack([q, q[:1]]), axis=0)).max() * q.shape[0] * self.frequency_hz
        if speed > SPEED_MARGIN * robot.MAX_JOINT_SPEED_RAD_S:
            out.append(f"needs {math.degrees(speed):.0f} deg/s; allowed {SPEED_MARGIN:.0%} of the servos' 461 deg/s")
        return out

    def check(self, phase_offsets: dict[str, float]) -> None:
        problems = self.problems(phase_offsets)
        if problems:
            raise InputError(f"foot path {self}: " + "; ".join(problems))

    def as_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in asdict(self).items()}
