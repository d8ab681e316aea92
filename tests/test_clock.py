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


def test_a_pause_is_counted_apart_and_the_loops_time_does_not_advance_over_it():
    """SIGSTOP for 3 s: a pause, not an overrun; the loop's time resumes one period on from where it stopped."""
    fake = FakeTime()
    clock = _clock(fake)
    for _ in range(3):
        before = clock.wait_next()
    fake.now += 3.0
    after = clock.wait_next()
    assert clock.stats.pauses == 1 and clock.stats.overruns == 0
    assert after - before == pytest.approx(0.01, abs=1e-9) and clock.stats.paused_s == pytest.approx(2.99, abs=1e-9)
    assert clock.wait_next() - after == pytest.approx(0.01, abs=1e-9) and clock.now() == pytest.approx(after + 0.01)
    assert clock.stats.summary()["pauses"] == 1


@pytest.mark.parametrize("stall_s", [0.3, 3.0, 0.016])
def test_no_tick_steps_further_than_one_nominal_period_allows_after_a_stall(synthetic_library, stall_s):
    """A walking loop stopped for 3 s (or one 300 ms tick, or one 1.6-period tick): the commanded step had been
    24-31 deg in one tick, with a jump of the gait's phase; now every step is within max_speed x period and the
    phase moves on by one tick's worth."""
    import numpy as np

    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.control.safety import Safety
    from stoch_pi.hal.null import NullBackend

    fake = FakeTime()
    backend = NullBackend(rate_hz=100.0, realtime=True)
    backend.read = _reading_with(backend, fake)
    rt = Runtime(backend, Controller(synthetic_library, "trot"), Safety(), clock=_clock(fake))
    rt.request_mode(Mode.WALK)
    steps, phases, last = [], [], [None]

    def watch(record):
        command = record.command
        if command.enabled and last[0] is not None:
            steps.append(float(np.abs(command.q - last[0]).max()))
        last[0] = command.q.copy() if command.enabled else None
        phases.append(rt.controller.cycles)

    rt.observers.append(watch)
    for _ in range(300):
        rt.tick()
    fake.now += stall_s
    for _ in range(50):
        rt.tick()
    period = backend.period
    assert max(steps) <= rt.safety.config.max_speed * period + 1e-9
    frequency = rt.controller.library["trot"].frequency_hz * 1.5  # the fastest cadence it may have
    assert max(np.diff(phases)) <= frequency * period * 1.7 + 1e-9
    assert rt.clock.stats.pauses == (1 if stall_s > 0.05 else 0) and rt.controller.mode is Mode.WALK


def _reading_with(backend, fake):
    """The null backend's read with the fake clock's time (it reads time.monotonic otherwise)."""
    read = backend.read

    def reading():
        state = read()
        state.t = fake.now
        return state

    return reading
