"""The backend contract, as in ros2_control: the loop calls read(), computes, then write(); nothing else.

A backend *must* implement ``read``, ``write`` and ``close``. It *may* override ``ground_truth`` (worlds that
know the true base pose: simulation) and ``simulated_clock`` (True when time advances by one control period
per ``write``, so the loop runs in lockstep as fast as it can instead of sleeping).
"""

from __future__ import annotations

import abc
import contextlib
from dataclasses import dataclass, field

import numpy as np


# ImuSample, State and Command are made every tick: slots make that, and every read of them, cheaper
@dataclass(slots=True)
class ImuSample:
    quaternion: np.ndarray  # (w, x, y, z), body to world
    gyro: np.ndarray  # rad/s, body frame
    accel: np.ndarray  # m/s^2 specific force, body frame (reads +g up when at rest)
    valid: bool = True
    heading_valid: bool = True  # False: the yaw (the integrated gyro) is not to be steered by (its offset unknown)


@dataclass(slots=True)
class State:
    """What the loop knows at the start of a tick."""

    t: float  # backend time, s
    q: np.ndarray  # measured joint angles (rad), robot.JOINTS order
    q_valid: np.ndarray  # per joint: False if this tick's reading was rejected (then q holds the last good one)
    imu: ImuSample
    faults: tuple[str, ...] = ()


@dataclass(slots=True)
class Command:
    """What the loop asks for at the end of a tick."""

    q: np.ndarray  # joint angle targets (rad)
    enabled: bool = True  # False: outputs off (limp)


@dataclass
class GroundTruth:
    position: np.ndarray  # base position in the world (m)
    yaw: float  # rad
    up_z: float  # z component of the body's up axis (1 = level)
    velocity: np.ndarray  # base linear velocity (m/s)
    extra: dict = field(default_factory=dict)


def level_imu() -> ImuSample:
    return ImuSample(
        quaternion=np.array([1.0, 0.0, 0.0, 0.0]),
        gyro=np.zeros(3),
        accel=np.array([0.0, 0.0, 9.80665]),
    )


class Backend(abc.ABC):
    name: str = "?"
    simulated_clock: bool = False
    drives_robot: bool = False  # stands for the one robot: one process at a time (robot_lock.py)

    def __init__(self, rate_hz: float):
        if not 1.0 <= rate_hz <= 1000.0:
            raise ValueError(f"control rate must be in 1..1000 Hz, got {rate_hz}")
        self.rate_hz = float(rate_hz)
        self.period = 1.0 / self.rate_hz

    @abc.abstractmethod
    def read(self) -> State:
        """Sample every sensor once."""

    @abc.abstractmethod
    def write(self, command: Command) -> None:
        """Send one command to every actuator (one bus transaction where the hardware allows)."""

    def after_tick(self) -> None:  # noqa: B027 - optional hook
        """Called by the loop after each tick's timed part (a simulator's recording, say); default: nothing."""

    def cut(self) -> None:
        """Outputs off *now*, without reading anything first; never raises (it runs when all else failed).
        Hardware overrides it with the output-enable pin; the default is a disabled write."""
        with contextlib.suppress(Exception):  # nothing more can be done here, and the caller is already failing
            self.write(Command(q=np.zeros(8), enabled=False))

    def close(self) -> None:  # noqa: B027 - optional hook: most backends hold nothing to release
        """Release the hardware; safe to call twice and after a failed constructor."""

    def ground_truth(self) -> GroundTruth | None:
        return None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
