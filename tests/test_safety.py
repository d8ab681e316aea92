"""Safety invariants (hypothesis): whatever is asked, commands stay in the limits and under the rate limit."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from stoch_pi import robot
from stoch_pi.control.safety import Safety, SafetyConfig
from stoch_pi.hal.base import Command, ImuSample, State, level_imu

wild = arrays(np.float64, 8, elements=st.floats(-10, 10, allow_nan=False))
nasty = arrays(np.float64, 8, elements=st.floats(allow_nan=True, allow_infinity=True))


def _state(q, imu=None, valid=None):
    return State(
        t=0.0, q=np.asarray(q, float), q_valid=np.ones(8, bool) if valid is None else valid, imu=imu or level_imu()
    )


@settings(max_examples=200)
@given(st.lists(st.tuples(nasty, st.booleans()), min_size=1, max_size=30), wild, st.floats(0.001, 0.05))
def test_commands_stay_in_limits_and_under_the_rate_limit(requests, measured, dt):
    safety = Safety()
    prev, prev_enabled = None, False
    for q, enabled in requests:
        out = safety.limit(Command(q=q, enabled=enabled), _state(measured), dt)
        if out.enabled:
            assert np.all(np.isfinite(out.q))
            assert robot.within_limits(out.q, margin=-1e-12)
            ref = prev if prev_enabled else robot.clip_to_limits(measured)
            assert np.all(np.abs(out.q - ref) <= robot.MAX_JOINT_SPEED_RAD_S * dt + 1e-12)
        prev, prev_enabled = (out.q, True) if out.enabled else (measured, False)


@given(wild)
def test_the_first_command_after_limp_starts_from_the_measured_pose(measured):
    safety = Safety()
    safety.limit(Command(q=np.zeros(8), enabled=False), _state(measured), 0.01)
    out = safety.limit(Command(q=-np.asarray(measured), enabled=True), _state(measured), 0.01)
    step = robot.MAX_JOINT_SPEED_RAD_S * 0.01
    assert np.all(np.abs(out.q - robot.clip_to_limits(measured)) <= step + 1e-12)


def _tilted(deg):
    half = math.radians(deg) / 2
    return ImuSample(quaternion=np.array([math.cos(half), math.sin(half), 0, 0]), gyro=np.zeros(3), accel=np.zeros(3))


def test_tilt_beyond_the_limit_is_a_limp_fault_once():
    safety = Safety(SafetyConfig(tilt_limit_deg=40))
    assert safety.check(_state(np.zeros(8), _tilted(30)), 0.0) is None
    fault = safety.check(_state(np.zeros(8), _tilted(50)), 0.01)
    assert fault.kind == "tilt" and fault.limp and "50 deg" in fault.detail


def test_tracking_error_must_last_the_window():
    safety = Safety(SafetyConfig(tracking_limit_deg=20, tracking_window_s=0.3))
    safety.limit(Command(q=np.zeros(8)), _state(np.zeros(8)), 0.01)
    off = np.zeros(8)
    off[3] = math.radians(25)
    assert safety.check(_state(off), 0.0) is None
    assert safety.check(_state(off), 0.2) is None
    fault = safety.check(_state(off), 0.31)
    assert fault.kind == "tracking" and "RF_knee" in fault.detail
    # a blip shorter than the window is not a fault
    safety2 = Safety(SafetyConfig(tracking_limit_deg=20, tracking_window_s=0.3))
    safety2.limit(Command(q=np.zeros(8)), _state(np.zeros(8)), 0.01)
    assert safety2.check(_state(off), 0.0) is None
    assert safety2.check(_state(np.zeros(8)), 0.1) is None
    assert safety2.check(_state(off), 0.35) is None


def test_stale_sensors_and_repeated_overruns_lead_to_rest():
    safety = Safety(SafetyConfig(stale_ticks=3))
    bad = np.ones(8, bool)
    bad[5] = False
    faults = [safety.check(_state(np.zeros(8), valid=bad), 0.01 * k) for k in range(3)]
    assert faults[:2] == [None, None] and faults[2].kind == "sensor" and not faults[2].limp
    assert "LH_knee" in faults[2].detail
    s2 = Safety(SafetyConfig(overrun_limit=4))
    assert s2.check(_state(np.zeros(8)), 0.0, overruns=3) is None
    f = s2.check(_state(np.zeros(8)), 0.5, overruns=1)
    assert f.kind == "overrun" and not f.limp
