"""The real-time clock against a fake time source: deadlines, overrun accounting, no burst after a stall."""

import pytest

from stoch_pi.control.clock import RealtimeClock, SimulatedClock


class FakeTime:
    def __init__(self):
        self.now = 100.0
        self.sleeps = []

    def time(self):
        return self.now

    def sleep(self, s):
        self.sleeps.append(s)
        self.now += s


def _clock(fake, rate=100.0):
    # spin_s=0: the fake sleep lands exactly; the spin loop is then never entered
    return RealtimeClock(rate, time_fn=fake.time, sleep_fn=fake.sleep, spin_s=0.0)


def test_ticks_land_on_absolute_deadlines_whatever_the_compute_time():
    fake = FakeTime()
    clock = _clock(fake)
    starts = []
    for k in range(50):
        starts.append(clock.wait_next())
        fake.now += 0.003 if k % 2 else 0.0071  # uneven work inside the tick
    assert starts == pytest.approx([k * 0.01 for k in range(50)], abs=1e-9)  # no drift
    assert clock.stats.overruns == 0


def test_a_stall_is_counted_once_and_the_schedule_rephases_without_a_burst():
    fake = FakeTime()
    clock = _clock(fake)
    clock.wait_next()
    clock.wait_next()
    fake.now += 0.055  # the tick took 5.5 periods
    late = clock.wait_next()
    assert clock.stats.overruns == 1
    nxt = clock.wait_next()
    # the next tick is one period after the late one: no catch-up ticks fired back to back
    assert nxt - late == pytest.approx(0.01, abs=1e-9)
    assert clock.stats.ticks == 4


def test_slightly_late_ticks_keep_the_grid():
    fake = FakeTime()
    clock = _clock(fake)
    clock.wait_next()
    fake.now += 0.012  # 20 % late
    t = clock.wait_next()
    assert clock.stats.overruns == 0
    assert t == pytest.approx(0.012)
    assert clock.wait_next() == pytest.approx(0.02)  # back on the grid


def test_statistics_report_periods():
    fake = FakeTime()
    clock = _clock(fake, rate=200.0)
    for _ in range(20):
        clock.wait_next()
    s = clock.stats.summary()
    assert s["period_us_p50"] == pytest.approx(5000.0) and s["ticks"] == 20


def test_the_simulated_clock_advances_one_period_per_tick():
    clock = SimulatedClock(50.0)
    assert [clock.wait_next() for _ in range(4)] == pytest.approx([0.0, 0.02, 0.04, 0.06])
