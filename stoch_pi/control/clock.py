"""The loop's clocks: a fixed-rate scheduler on absolute deadlines, and a simulated clock for lockstep.

Unlike a rate limiter (sleep a period after each tick, so every tick's compute time adds drift), the real-time
clock keeps absolute deadlines t0 + k·period on time.monotonic(). A tick that starts late by more than half a
period is an *overrun*: it is counted, and the schedule re-phases from now instead of firing the missed ticks
back to back (a burst of catch-up ticks would send a burst of servo commands). A tick late by more than
``PAUSE_PERIODS`` periods (the process was stopped, the Pi stalled) is a *pause*, counted apart: the loop's time
does not advance over it (``wait_next`` returns real time less every pause), so whatever was under way, a gait's
phase, a soft start, a fault's window, resumes one period on from where it was held, and no tick computes a
step from a 3 s dt. Both clocks keep the same statistics: period, compute time, slack (time left before the
next deadline), overruns and pauses.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

STATS_WINDOW = 4096
PAUSE_PERIODS = 5.0  # a tick later than this many periods is a pause, not an overrun


class TickStats:
    """Fixed-size rings of the last STATS_WINDOW periods and compute times (no allocation per tick)."""

    def __init__(self, window: int = STATS_WINDOW):
        self.periods = np.zeros(window)
        self.compute = np.zeros(window)
        self._n_period = 0
        self._n_compute = 0
        self.last_compute_s = 0.0
        self.ticks = 0
        self.overruns = 0
        self.pauses = 0
        self.paused_s = 0.0

    def add_period(self, seconds: float) -> None:
        self.periods[self._n_period % self.periods.size] = seconds
        self._n_period += 1

    def add_compute(self, seconds: float) -> None:
        self.compute[self._n_compute % self.compute.size] = seconds
        self._n_compute += 1
        self.last_compute_s = seconds  # the most recent tick's, as a float: the telemetry's every row

    def snapshot(self) -> StatsSnapshot:
        """A copy of the numbers (a few microseconds: what a tick may afford); the percentiles are computed by
        whoever asked, in its own thread, with ``.summary()``."""
        return StatsSnapshot(
            self.ticks,
            self.overruns,
            self.pauses,
            self.periods[: min(self._n_period, self.periods.size)].copy(),
            self.compute[: min(self._n_compute, self.compute.size)].copy(),
        )

    def summary(self) -> dict[str, float]:
        return self.snapshot().summary()


@dataclass
class StatsSnapshot:
    ticks: int
    overruns: int
    pauses: int
    periods: np.ndarray
    compute: np.ndarray

    def summary(self) -> dict[str, float]:
        out: dict[str, float] = {"ticks": self.ticks, "overruns": self.overruns, "pauses": self.pauses}
        for label, data in (("period", self.periods), ("compute", self.compute)):
            if data.size:
                p50, p99 = np.percentile(data, [50, 99])
                out[f"{label}_us_p50"] = round(p50 * 1e6, 1)
                out[f"{label}_us_p99"] = round(p99 * 1e6, 1)
                out[f"{label}_us_max"] = round(float(data.max()) * 1e6, 1)
        return out


class SimulatedClock:
    """Lockstep time: each tick is exactly one period later; waiting costs nothing."""

    realtime = False

    def __init__(self, rate_hz: float):
        self.period = 1.0 / rate_hz
        self.stats = TickStats()
        self._tick = -1

    def wait_next(self) -> float:
        self._tick += 1
        self.stats.ticks += 1
        if self._tick:
            self.stats.add_period(self.period)
        return self._tick * self.period

    def now(self) -> float:
        return max(self._tick, 0) * self.period


class RealtimeClock:
    """Absolute deadlines on a monotonic clock; sleeps, then spins the last ``spin_s`` for a precise wake."""

    realtime = True

    def __init__(
        self,
        rate_hz: float,
        time_fn: Callable[[], float] = time.monotonic,
        sleep_fn: Callable[[float], None] = time.sleep,
        spin_s: float = 0.0002,
    ):
        self.period = 1.0 / rate_hz
        self.stats = TickStats()
        self._time = time_fn
        self._sleep = sleep_fn
        self._spin = spin_s
        self._t0: float | None = None
        self._deadline = 0.0
        self._last_start: float | None = None

    def wait_next(self) -> float:
        """Block until the next deadline; returns the tick's start time (s since the first tick, pauses left out)."""
        now = self._time()
        if self._t0 is None:
            self._t0 = self._deadline = now
        else:
            self._deadline += self.period
            if now > self._deadline + PAUSE_PERIODS * self.period:  # a pause: the loop's time stood still
                self.stats.pauses += 1
                self.stats.paused_s += now - self._deadline
                self._deadline = now
            elif now > self._deadline + 0.5 * self.period:  # late: count it and re-phase, never burst
                self.stats.overruns += 1
                self._deadline = now
            else:
                remaining = self._deadline - now
                if remaining > self._spin:
                    self._sleep(remaining - self._spin)
                while self._time() < self._deadline:
                    pass
                now = self._time()
        if self._last_start is not None:
            self.stats.add_period(now - self._last_start)
        self._last_start = now
        self.stats.ticks += 1
        return now - self._t0 - self.stats.paused_s

    def now(self) -> float:
        return 0.0 if self._t0 is None else self._time() - self._t0 - self.stats.paused_s

    def slack(self) -> float:
        """Time left before the next deadline (negative: already late)."""
        return self._deadline + self.period - self._time()
