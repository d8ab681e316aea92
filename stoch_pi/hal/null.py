"""The ``null`` backend: records commands, echoes them as measurements, a level IMU. For dry runs and benches."""

from __future__ import annotations

import time

import numpy as np

from stoch_pi import robot
from stoch_pi.hal.base import Backend, Command, State, level_imu


class NullBackend(Backend):
    name = "null"

    def __init__(self, rate_hz: float = 100.0, realtime: bool = False, initial_q: np.ndarray | None = None, **_):
        super().__init__(rate_hz)
        self.simulated_clock = not realtime
        self._q = np.zeros(robot.N_JOINTS) if initial_q is None else np.array(initial_q, dtype=float)
        self._t = 0.0
        self._t0 = time.monotonic()
        self.enabled = False
        self._valid = np.ones(robot.N_JOINTS, bool)  # constant: made once, not every tick
        self._imu = level_imu()
        self.writes = 0

    def read(self) -> State:
        t = self._t if self.simulated_clock else time.monotonic() - self._t0
        return State(t=t, q=self._q.copy(), q_valid=self._valid, imu=self._imu)

    def write(self, command: Command) -> None:
        self.enabled = command.enabled
        if command.enabled:
            self._q = np.array(command.q, dtype=float)
        self.writes += 1
        self._t += self.period
