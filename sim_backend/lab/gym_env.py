"""The simulated Stoch as a Gymnasium environment, set up as the paper's learning framework.

* State (28-D): the 8 joint angles (as the encoders read them), their velocities, the servo torques, and the
  body quaternion (w, x, y, z).
* Action: the feet's polar end points, each in -1..1: r = 15..24 cm, alpha = +-30 deg, through the inverse
  kinematics (clipped into the joint limits). Legs that a gait keeps in sync share an action (trot: the diagonal
  pairs; pace: the same-side pairs; bound: the fore pair and the hind pair), so those gaits act in 4-D; ``free``
  gives every leg its own (8-D).
* Reward: r_t = w_vel * sign(dx) * max(|dx|, floor) - w_E * dE, with dx the base's advance along x in the step
  and dE = sum |tau * omega| * dt over the step's physics substeps (the paper's w_vel = 1.0, w_E = 0.05, floor
  0.1). At 100 Hz a trot advances ~7 mm a step, so with the paper's floor the speed term only says "forward or
  not"; ``reward_floor_m=0`` makes it count the distance.
* Termination on a fall (the body tilted past 30 deg or its centre below 10 cm); episodes of 1000 steps (10 s).
* Domain randomisation, seeded by ``reset(seed=...)``: each reset draws a new robot. ``randomise=True`` varies
  everything in RANDOMISED, or name a subset. The robot draws are ``stoch-pi bench-randomised``'s; the slope and the
  pushes are drawn after them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import ClassVar

import gymnasium as gym
import numpy as np

from sim_backend.backend import SimBackend, profile_options
from sim_backend.lab.randomised import draw
from stoch_pi import robot
from stoch_pi.control.odometry import FALL_HEIGHT_M, FALL_UP_Z
from stoch_pi.hal.base import Command

GROUPS: dict[str, tuple[tuple[str, ...], ...]] = {
    "trot": (("LF", "RH"), ("RF", "LH")),
    "pace": (("LF", "LH"), ("RF", "RH")),
    "bound": (("LF", "RF"), ("LH", "RH")),
    "free": (("LF",), ("RF",), ("LH",), ("RH",)),
}
RANDOMISED = ("servo_gains", "friction", "payload", "start_pose", "calibration", "encoder_noise", "slope", "pushes")
OBS_SPEED_MAX = 4.0 * robot.MAX_JOINT_SPEED_RAD_S  # joint speeds beyond this (an impact) are clipped
_DRAWN = {  # which SimBackend option each robot draw fills, and its nominal value
    "servo_gains": ("servo", None),
    "friction": ("spec", None),
    "payload": ("payload_kg", 0.0),
    "start_pose": ("initial_q", None),
    "calibration": ("calibration_error_rad", None),
    "encoder_noise": ("encoder_noise_rad", 0.0),
}


def polar_action_to_joints(gait: str, action: np.ndarray) -> np.ndarray:
    """Joint angles (8, joint order) for an action in -1..1 per dimension: (r, alpha) per leg group."""
    a = np.clip(np.asarray(action, dtype=float).reshape(-1, 2), -1.0, 1.0)
    (r_lo, r_hi), (al_lo, al_hi) = robot.R_RANGE_M, robot.ALPHA_RANGE_RAD
    r = r_lo + (a[:, 0] + 1.0) * 0.5 * (r_hi - r_lo)
    alpha = al_lo + (a[:, 1] + 1.0) * 0.5 * (al_hi - al_lo)
    hip, knee = robot.polar_to_joints(r, alpha)
    q = np.empty(robot.N_JOINTS)
    for g, legs in enumerate(GROUPS[gait]):
        for leg in legs:
            h, k = robot.leg_columns(leg)
            q[h], q[k] = hip[g], knee[g]
    return robot.clip_to_limits(q)


def reward(dx_m: float, energy_j: float, w_vel: float = 1.0, w_energy: float = 0.05, floor_m: float = 0.1) -> float:
    """The paper's step reward."""
    advance = 0.0 if dx_m == 0.0 else math.copysign(max(abs(dx_m), floor_m), dx_m)
    return w_vel * advance - w_energy * energy_j


class StochEnv(gym.Env):
    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(
        self,
        gait: str = "trot",
        max_steps: int = 1000,
        rate_hz: float = 100.0,
        w_vel: float = 1.0,
        w_energy: float = 0.05,
        reward_floor_m: float = 0.1,
        randomise: bool | Iterable[str] = False,
        slope_deg: float = 3.0,
        push_n: float = 15.0,
        push_every_s: float = 2.5,
        around=None,
    ):
        if gait not in GROUPS:
            raise ValueError(f"gait must be one of {', '.join(GROUPS)}, got {gait!r}")
        chosen = set(RANDOMISED if randomise is True else () if randomise is False else randomise)
        if chosen - set(RANDOMISED):
            raise ValueError(f"randomise: unknown {sorted(chosen - set(RANDOMISED))}; known: {', '.join(RANDOMISED)}")
        self.gait, self.max_steps, self.rate_hz = gait, max_steps, rate_hz
        self.w_vel, self.w_energy, self.reward_floor_m = w_vel, w_energy, reward_floor_m
        self.randomised = chosen
        self.slope_rad, self.push_n, self.push_every_s = math.radians(slope_deg), push_n, push_every_s
        n_act = 2 * len(GROUPS[gait])
        self.action_space = gym.spaces.Box(-1.0, 1.0, (n_act,), np.float32)
        high = np.concatenate([np.full(8, math.pi), np.full(8, OBS_SPEED_MAX), np.full(8, robot.MAX_JOINT_TORQUE_NM),
                               np.ones(4)]).astype(np.float32)  # fmt: skip
        self.observation_space = gym.spaces.Box(-high, high, dtype=np.float32)
        self.backend: SimBackend | None = None
        self.robot_options: dict = {}
        self.around = around  # a robot profile: its robot is the nominal one, and the draws are about it

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.close()
        rng = self.np_random
        drawn = draw(rng, self.around)
        opts = {} if self.around is None else profile_options(self.around)
        for name, (key, nominal) in _DRAWN.items():
            if name in self.randomised:
                opts[key] = drawn[key]
            elif nominal is not None and key not in opts:
                opts[key] = nominal
        if self.around is not None:  # the profile's servos as drawn about it (latency, offsets)
            opts["latency_s"], opts["servo_offset_rad"] = drawn["latency_s"], drawn["servo_offset_rad"]
        slope = rng.uniform(-1.0, 1.0) * self.slope_rad
        if "slope" in self.randomised:
            opts["ground_slope_rad"] = slope
        self._pushes = {}
        if "pushes" in self.randomised:  # about one every push_every_s, each 0.1 s, any direction in the plane
            steps = rng.integers(
                0, self.max_steps, size=max(1, round(self.max_steps / self.rate_hz / self.push_every_s))
            )
            for k in steps.tolist():
                angle = rng.uniform(0.0, 2.0 * math.pi)
                self._pushes[k] = (self.push_n * math.cos(angle), self.push_n * math.sin(angle), 0.0)
        self.robot_options = opts
        self.backend = SimBackend(rate_hz=self.rate_hz, seed=int(rng.integers(2**31)), **opts)
        self._steps = 0
        self._x = self.backend.ground_truth().position[0]
        return self._observation(), {}

    def step(self, action):
        b = self.backend
        if b is None:
            raise RuntimeError("call reset() before step()")
        if self._steps in self._pushes:
            b.push(self._pushes[self._steps], 0.1)
        energy0 = b.energy_j
        b.write(Command(q=polar_action_to_joints(self.gait, action)))
        self._steps += 1
        gt = b.ground_truth()
        dx, self._x = gt.position[0] - self._x, gt.position[0]
        energy = b.energy_j - energy0
        r = reward(dx, energy, self.w_vel, self.w_energy, self.reward_floor_m)
        terminated = bool(gt.up_z < FALL_UP_Z or gt.position[2] < FALL_HEIGHT_M)
        truncated = self._steps >= self.max_steps
        info = {"dx_m": dx, "energy_j": energy, "x_m": gt.position[0]}
        return self._observation(), r, terminated, truncated, info

    def _observation(self) -> np.ndarray:
        b = self.backend
        state = b.read()
        obs = np.concatenate([state.q, b.joint_velocities(), b.last_torque, state.imu.quaternion])
        return np.clip(obs.astype(np.float32), self.observation_space.low, self.observation_space.high)

    def close(self) -> None:
        if self.backend is not None:
            self.backend.close()
            self.backend = None


gym.register(id="StochPi/Stoch-v0", entry_point="sim_backend.lab.gym_env:StochEnv", max_episode_steps=None)
