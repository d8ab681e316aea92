"""Safety invariants (hypothesis): whatever is asked, commands stay in the limits and under the rate limit."""

import math

import numpy as np
import pytest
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


@given(nasty, arrays(np.bool_, 8))
def test_the_first_command_after_limp_starts_from_a_plausible_measured_pose_or_not_at_all(measured, valid):
    """A reading outside the mechanical range (or NaN, or marked invalid) is no pose to start from: the outputs
    stay off. From a plausible one, the first command moves at most one rate-limit step from it."""
    safety = Safety()
    state = _state(measured, valid=valid)
    safety.limit(Command(q=np.zeros(8), enabled=False), state, 0.01)
    out = safety.limit(Command(q=np.zeros(8), enabled=True), state, 0.01)
    if not (valid.all() and robot.plausible(measured).all()):
        assert not out.enabled
    else:
        step = robot.MAX_JOINT_SPEED_RAD_S * 0.01
        assert out.enabled and np.all(np.abs(out.q - robot.clip_to_limits(measured)) <= step + 1e-12)


def _tilted(deg):
    half = math.radians(deg) / 2
    return ImuSample(quaternion=np.array([math.cos(half), math.sin(half), 0, 0]), gyro=np.zeros(3), accel=np.zeros(3))


def test_tilt_beyond_the_limit_is_a_limp_fault_once():
    safety = Safety(SafetyConfig(tilt_limit_deg=40))
    assert safety.check(_state(np.zeros(8), _tilted(30)), 0.0, 0.0) is None
    fault = safety.check(_state(np.zeros(8), _tilted(50)), 0.01, 0.01)
    assert fault.kind == "tilt" and fault.limp and "50 deg" in fault.detail


def test_tracking_error_must_last_the_window():
    safety = Safety(SafetyConfig(tracking_limit_deg=20, tracking_window_s=0.3))
    safety.limit(Command(q=np.zeros(8)), _state(np.zeros(8)), 0.01)
    off = np.zeros(8)
    off[3] = math.radians(25)
    assert safety.check(_state(off), 0.0, 0.0) is None
    assert safety.check(_state(off), 0.2, 0.2) is None
    fault = safety.check(_state(off), 0.31, 0.11)
    assert fault.kind == "tracking" and "RF_knee" in fault.detail
    # a blip shorter than the window is not a fault
    safety2 = Safety(SafetyConfig(tracking_limit_deg=20, tracking_window_s=0.3))
    safety2.limit(Command(q=np.zeros(8)), _state(np.zeros(8)), 0.01)
    assert safety2.check(_state(off), 0.0, 0.0) is None
    assert safety2.check(_state(np.zeros(8)), 0.1, 0.1) is None
    assert safety2.check(_state(off), 0.35, 0.25) is None


def test_stale_sensors_and_repeated_overruns_lead_to_rest():
    safety = Safety(SafetyConfig(stale_ticks=3))
    bad = np.ones(8, bool)
    bad[5] = False
    faults = [safety.check(_state(np.zeros(8), valid=bad), 0.01 * k, 0.01) for k in range(3)]
    assert faults[:2] == [None, None] and faults[2].kind == "sensor" and not faults[2].limp
    assert "LH_knee" in faults[2].detail
    s2 = Safety(SafetyConfig(overrun_limit=4))
    assert s2.check(_state(np.zeros(8)), 0.0, 0.0, overruns=3) is None
    f = s2.check(_state(np.zeros(8)), 0.5, 0.5, overruns=1)
    assert f.kind == "overrun" and not f.limp


def test_a_reading_outside_the_mechanical_range_is_invalid_data():
    safety = Safety(SafetyConfig(stale_ticks=2))
    q = np.zeros(8)
    q[4] = math.pi  # an encoder zero off by half a turn
    raw = _state(q)
    state = safety.validate(raw)
    assert not state.q_valid[4] and state.q_valid.sum() == 7 and raw.q_valid.all()  # the backend's own: as it was
    assert safety.check(state, 0.0, 0.0) is None and "LH_hip" in safety.blocking()
    fault = safety.check(_state(q), 0.01, 0.01)
    assert fault.kind == "sensor" and "LH_hip" in fault.detail


def test_a_reading_that_never_changes_while_its_command_moves_is_frozen():
    safety = Safety(SafetyConfig(frozen_travel_deg=8.0))
    stuck = np.zeros(8)
    for k in range(40):
        cmd = np.full(8, math.radians(0.5 * k))  # every joint commanded along, 0.5 deg per tick
        measured = cmd.copy()
        measured[1] = 0.0  # LF_knee's reading never changes
        state = safety.validate(_state(measured))
        safety.check(state, 0.01 * k, 0.01)
        safety.limit(Command(q=cmd), state, 0.01)
        stuck = ~state.q_valid
    assert stuck.tolist() == [j == "LF_knee" for j in robot.JOINTS]


def test_causes_that_persist_block_powering_and_clear_when_they_go():
    safety = Safety(SafetyConfig(tilt_limit_deg=40))
    assert safety.check(_state(np.zeros(8), _tilted(70)), 0.0, 0.0).kind == "tilt"
    assert safety.check(_state(np.zeros(8), _tilted(70)), 0.01, 0.01) is None  # latched: fires once
    assert "tilt" in safety.blocking()
    safety.check(_state(np.zeros(8), _tilted(38)), 0.02, 0.01)  # inside the hysteresis band: still present
    assert "tilt" in safety.blocking()
    safety.check(_state(np.zeros(8), _tilted(10)), 0.03, 0.01)
    assert safety.blocking() is None


def test_every_fault_kind_is_known_to_the_telemetry_and_its_action_is_declared():
    from stoch_pi.control.safety import FAULT_KINDS, LIMP_FAULTS

    assert set(LIMP_FAULTS) <= set(FAULT_KINDS)
    assert {"tilt", "tracking", "sensor", "overrun", "wiring", "bus", "power", "calibration"} == set(FAULT_KINDS)


def _gait_like(t):
    """Eight joint commands of a 3 Hz trot: diagonal pairs identical, knees a quarter cycle after hips."""
    phase = 2 * math.pi * 3.0 * t
    legs = {"LF": 0.0, "RF": math.pi, "LH": math.pi, "RH": 0.0}
    return np.array([a * math.sin(phase + legs[j[:2]] + (math.pi / 2 if "knee" in j else 0.0))
                     for j, a in zip(robot.JOINTS, [0.25, 0.2] * 4, strict=True)])  # fmt: skip


@pytest.mark.parametrize("swap", [False, True])
def test_the_wiring_check_finds_a_swapped_pair_and_not_identical_commands(swap):
    from stoch_pi.control.wiring import WiringCheck

    check = WiringCheck()
    problems = []
    for k in range(400):
        cmd = _gait_like(0.01 * k)
        measured = 0.9 * _gait_like(0.01 * k - 0.02)  # a servo's lag and droop
        if swap:
            measured[[0, 1]] = measured[[1, 0]]
        problems.append(check.update(cmd, measured, 0.01))
    found = [p for p in problems if p]
    assert bool(found) == swap, found[:1]
    if swap:
        kind, detail = found[0]
        assert kind == "wiring" and (
            "LF_hip follows LF_knee's command" in detail or "LF_knee follows LF_hip's" in detail
        )


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(0.004, 0.03), min_size=5, max_size=200), st.integers(0, 2**31))
def test_the_wiring_check_batches_its_averages_as_one_sample_at_a_time_would(dts, seed):
    """The batched update gives the exponentially weighted averages of the plain recursion, sample by sample."""
    from stoch_pi.control.wiring import WiringCheck

    check, rng = WiringCheck(), np.random.default_rng(seed)
    mx, my, xx, xy = np.zeros(8), np.zeros(8), np.zeros(8), np.zeros((8, 8))
    since = 0.0
    for dt in dts:
        x, y = rng.normal(size=8), rng.normal(size=8)
        check.update(x, y, dt)
        since += dt
        if since >= check.sample_s:
            a, since = min(1.0, since / check.tau_s), 0.0
            mx, my, xy = mx + a * (x - mx), my + a * (y - my), xy + a * (np.outer(y, x) - xy)
            xx = xx + a * (x * x - xx)
    check._average()
    np.testing.assert_allclose(check._m[:8], mx, atol=1e-12)
    np.testing.assert_allclose(check._m[8:16], my, atol=1e-12)
    np.testing.assert_allclose(check._m[16:24], xx, atol=1e-12)
    np.testing.assert_allclose(check._xy, xy, atol=1e-12)


def test_a_latched_fault_cannot_be_walked_out_of_while_its_cause_persists(synthetic_library):
    """70 deg of tilt: a limp fault. While it lasts, no console command may power the servos (limp may);
    upright again, walk is accepted. The same for readings that stay invalid."""
    from stoch_pi.console.protocol import in_tick, parse
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.hal.null import NullBackend

    backend = NullBackend(rate_hz=100.0)
    rt = Runtime(backend, Controller(synthetic_library, "trot"))
    rt.request_mode(Mode.WALK)
    rt.run(3.0)

    def console(line):  # what the loop runs for a console line
        return in_tick(parse(line))(rt)

    backend._imu = _tilted(70)
    rt.run(0.1)
    assert rt.safety.faults[-1].kind == "tilt" and rt.controller.mode is Mode.FAULT and not backend.enabled
    for line in ("walk", "stand", "stop", "rest"):
        reply = console(line)
        assert not reply["ok"] and "tilt" in reply["error"], reply
    rt.run(0.5)
    assert not backend.enabled and console("limp")["ok"]
    backend._imu = level_imu()
    rt.run(0.1)
    assert console("walk")["ok"]
    rt.run(3.0)
    assert rt.controller.mode is Mode.WALK and backend.enabled

    backend._valid = np.array([True] * 7 + [False])  # RH_knee's reading rejected from now on
    rt.run(0.2)
    assert rt.safety.faults[-1].kind == "sensor"
    reply = console("walk")
    assert not reply["ok"] and "RH_knee invalid" in reply["error"]


@given(nasty, st.sampled_from([math.nan, -0.01, 0.0]))
def test_a_time_step_that_is_not_positive_holds_every_joint(requests, dt):
    """A NaN, negative or zero dt (a broken clock) allows no motion: each joint stays where the last command left
    it (before, a NaN dt let any command through, past the joint limits)."""
    safety = Safety()
    stand = _state(np.zeros(8))
    first = safety.limit(Command(q=np.zeros(8), enabled=True), stand, 0.01)
    out = safety.limit(Command(q=requests, enabled=True), stand, dt)
    assert first.enabled and out.enabled and np.array_equal(out.q, first.q)


@pytest.mark.parametrize(
    "quaternion, gyro",
    [([math.nan, 0, 0, 0], [0, 0, 0]), ([0, 0, 0, 0], [0, 0, 0]), ([1, 0, 0, 0], [0, 0, math.inf]),
     ([1, 0, 0, 0], [math.nan, 0, 0]), ([2, 0, 0, 0], [0, 0, 0])],
)  # fmt: skip
def test_an_imu_sample_that_cannot_be_true_is_invalid_data(quaternion, gyro):
    """A NaN or non-unit orientation, or a non-finite rate, is an invalid IMU reading whatever the backend said:
    the tilt check does not read it as level, steering gets no heading from it, and held for ``stale_ticks`` it
    is a sensor fault (rest). The backend's own sample is left as it was (backends may share theirs)."""
    safety = Safety(SafetyConfig(stale_ticks=2))
    shared = ImuSample(quaternion=np.array(quaternion, float), gyro=np.array(gyro, float), accel=np.zeros(3))
    state = safety.validate(_state(np.zeros(8), shared))
    assert safety.check(state, 0.0, 0.0) is None and not state.imu.valid and shared.valid
    assert safety.blocking() == "sensor: IMU invalid"
    fault = safety.check(_state(np.zeros(8), shared), 0.01, 0.01)
    assert fault.kind == "sensor" and "IMU" in fault.detail and not fault.limp
    assert safety.check(_state(np.zeros(8), level_imu()), 0.02, 0.01) is None and safety.blocking() is None


def _walking_null_runtime(library):
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.hal.null import NullBackend

    backend = NullBackend(rate_hz=100.0)
    rt = Runtime(backend, Controller(library, "trot"))
    rt.request_mode(Mode.WALK)
    rt.run(3.0)
    return backend, rt


def test_a_limp_fault_absorbs_every_later_fault(synthetic_library):
    """Limp on its side after a tilt fault, then readings invalid for longer than ``stale_ticks`` and valid
    again: the sensor fault's crouch must not power the servos (it did: a rest move from the measured pose on a
    robot still lying down). Only an operator's command leaves the limp."""
    from stoch_pi.control.controller import Mode

    backend, rt = _walking_null_runtime(synthetic_library)
    backend._imu = _tilted(70)
    rt.run(0.1)
    assert rt.controller.mode is Mode.FAULT and not backend.enabled
    powered = []
    rt.observers.append(lambda record: powered.append(record.command.enabled))
    for _ in range(3):  # parity errors come and go: each burst is a sensor fault of its own
        backend._valid = np.array([False] + [True] * 7)
        rt.run(0.06)
        backend._valid = np.ones(8, bool)
        rt.run(0.5)
    assert [f.kind for f in rt.safety.faults[-3:]] == ["sensor"] * 3
    assert not any(powered) and rt.controller.mode is Mode.FAULT and "tilt" in rt.controller.fault_reason


def test_late_ticks_during_a_limp_fault_do_not_power_it_and_overrun_is_latched(synthetic_library):
    """A robot limp after a tilt fault whose loop then runs late (12 late ticks within a second, twice): the
    overrun's crouch must not power it, and the overrun fires once until an operator's command."""
    from stoch_pi.control.controller import Mode

    backend, rt = _walking_null_runtime(synthetic_library)
    backend._imu = _tilted(70)
    rt.run(0.1)
    backend._imu = level_imu()  # righted by hand; still limp until someone says otherwise
    powered = []
    rt.observers.append(lambda record: powered.append(record.command.enabled))
    for _ in range(2):
        rt.clock.stats.overruns += 12
        rt.run(0.5)
    assert [f.kind for f in rt.safety.faults].count("overrun") == 1
    assert not any(powered) and rt.controller.mode is Mode.FAULT


def test_a_tracking_fault_is_latched_until_an_operator_command_then_watched_again(synthetic_library):
    """A blocked joint limps the robot once; after an operator stands it up again, a second block is a second
    fault."""
    from stoch_pi.control.controller import Mode

    backend, rt = _walking_null_runtime(synthetic_library)
    free = backend.write

    def blocked(command):  # the LF knee is held 35 deg from where it is sent
        free(command)
        backend._q[1] = command.q[1] + math.radians(35.0 if command.q[1] < 0.0 else -35.0)

    backend.write = blocked
    rt.run(2.0)
    assert rt.safety.faults[-1].kind == "tracking" and rt.controller.mode is Mode.FAULT
    backend.write = free
    rt.request_mode(Mode.WALK)
    rt.run(3.0)
    assert rt.controller.mode is Mode.WALK
    backend.write = blocked
    rt.run(2.0)
    assert [f.kind for f in rt.safety.faults].count("tracking") == 2 and rt.controller.mode is Mode.FAULT


def test_the_orderly_stop_does_not_power_a_robot_left_limp_by_a_fault(synthetic_library):
    """SIGTERM (systemctl stop) after a tilt fault: the stop's crouch had soft-started the limp robot lying on
    its side, then cut it. Now a robot whose outputs are off stays off through the stop."""
    backend, rt = _walking_null_runtime(synthetic_library)
    backend._imu = _tilted(70)
    rt.run(0.1)
    powered = []
    rt.observers.append(lambda record: powered.append(record.command.enabled))
    rt.settle_to_rest(timeout_s=1.5)
    assert powered and not any(powered) and str(rt.controller.mode) in ("fault", "limp")
