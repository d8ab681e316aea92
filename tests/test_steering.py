"""Steering: the turning synergies in the library, the closed loop on the IMU's heading (against a plant made of
the gait's own response, injected time), the yaw-rate and velocity commands, and their resets."""

import math
import re

import numpy as np
import pytest
from conftest import needs_pybullet, needs_sim_distribution, peaked_off_the_cadence_grid, with_test_steering
from hypothesis import given, settings
from hypothesis import strategies as st

from stoch_pi.control.controller import Controller, Mode
from stoch_pi.control.loop import Runtime
from stoch_pi.control.steering import Steering, SteeringConfig, yaw_of
from stoch_pi.errors import InputError
from stoch_pi.gait import turn_weights
from stoch_pi.gait_file import load_library
from stoch_pi.hal.base import ImuSample
from stoch_pi.hal.null import NullBackend

DT = 0.01


def imu_at(yaw: float, rate: float = 0.0, valid: bool = True) -> ImuSample:
    return ImuSample(np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]), np.array([0.0, 0.0, rate]),
                     np.array([0.0, 0.0, 9.81]), valid)  # fmt: skip


def plant(gait, steering: Steering, seconds: float, bias_deg_s: float = 0.0, gain: float = 1.0, speed: float = 1.0,
          valid=lambda t: True, yaw0: float = 0.0):  # fmt: skip
    """A robot whose yaw rate is its gait's measured response at the turning amount it is given (times ``gain``,
    plus ``bias``): the steering loop alone, exact and with injected time. Returns heading (deg) and u per tick."""
    yaw, headings, us = yaw0, [], []
    resp = gait.turning
    for k in range(round(seconds / DT)):
        t = k * DT
        rate = math.radians(gain * speed * float(np.interp(steering.u, resp.response_u, resp.response_yaw_rate_deg_s))
                            + bias_deg_s)  # fmt: skip
        steering.sense(imu_at(yaw, rate, valid(t)), DT)
        steering.update(gait, speed, True, valid(t), DT)
        yaw += rate * DT
        headings.append(math.degrees(yaw))
        us.append(steering.u)
    return np.array(headings), np.array(us)


def test_the_steered_cycle_blends_straight_arc_and_spin_piecewise(steerable_library):
    g = steerable_library["trot"]
    P = steerable_library.kmps.P
    for phase in (0.0, 0.125, 0.625):
        assert np.allclose(g.pose(phase, turn_weights(0.0)), g.q(phase), atol=1e-12)
        for sign in (1.0, -1.0):
            arc, spin = g.pose(phase, turn_weights(0.5 * sign)), g.pose(phase, turn_weights(sign))
            assert np.allclose(g.pose(phase, turn_weights(0.2 * sign)), 0.6 * g.q(phase) + 0.4 * arc, atol=1e-9)
            assert np.allclose(g.pose(phase, turn_weights(0.8 * sign)), 0.4 * arc + 0.6 * spin, atol=1e-9)
        i = round(phase * P.shape[0])  # on a sample: exactly P·S + Z of each synergy
        left = g.turning.left
        assert np.allclose(g.pose(phase, turn_weights(0.5)), P[i] @ left.arc.S + g.Z, atol=1e-9)
        assert np.allclose(g.pose(phase, turn_weights(1.0)), P[i] @ left.spin.S + g.Z, atol=1e-9)
        for u, a, w in ((0.3, 0.4, 0.7), (-0.9, 1.0, 0.25), (0.0, 0.0, 1.0)):  # faded and weighted, as blended
            expected = w * (g.Z + a * (g.pose(phase, turn_weights(u)) - g.Z))
            assert np.allclose(g.pose(phase, turn_weights(u), a, w), expected, atol=1e-12)


def test_the_frequency_follows_the_blend(steerable_library):
    g = steerable_library["trot"]  # arc 1.0, spin 0.9
    assert g.frequency_factor(turn_weights(0.0)) == 1.0 and g.frequency_factor(turn_weights(0.5)) == 1.0
    assert g.frequency_factor(turn_weights(-0.75)) == pytest.approx(0.95) and g.frequency_factor(
        turn_weights(1.0)
    ) == pytest.approx(0.9)


def test_the_feed_forward_is_the_secant_through_the_full_turns(steerable_library):
    t = steerable_library["trot"].turning  # measured -12 at u = -1, +13 at u = +1
    assert t.u_for(0.0) == 0.0 and t.u_for(6.5) == pytest.approx(0.5) and t.u_for(-3.0) == pytest.approx(-0.25)
    assert t.u_for(1e9) == 1.0 and t.u_for(-1e9) == -1.0


WALK_LIKE = (-3.6, -3.9, 0.6, 11.6, 2.7)  # deg/s at u = -1, -0.5, 0, 0.5, 1: the shipped walk's shape


@pytest.fixture(scope="module")
def peaked_library(synthetic_library):
    return with_test_steering(synthetic_library, response=WALK_LIKE)


def test_a_response_that_falls_beyond_its_peak_is_used_up_to_the_peak_only(peaked_library):
    t = peaked_library["trot"].turning
    assert t.left_peak == (0.5, 11.6) and t.right_peak == (0.5, 3.9)
    assert t.u_for(5.8) == pytest.approx(0.25) and t.u_for(100.0) == 0.5 and t.u_for(-100.0) == -0.5
    wrong_way = with_test_steering(peaked_library, (-3.0, 1.0, 0.0, 6.0, 13.0))["trot"].turning
    assert wrong_way.right_peak == (0.0, 0.0) and wrong_way.u_for(-5.0) == 0.0  # no right turn to be had


def test_the_feed_forward_is_the_secant_to_the_bit_both_ways(peaked_library):
    """u = |ω|/ω_p·u_p with the sign of ω, capped at u_p, exactly as written: a chaotic walk amplifies the last bit of
    u, and the published figures were measured with this arithmetic."""
    t = peaked_library["trot"].turning
    rng = np.random.default_rng(0)
    for w in [*rng.normal(0.0, 8.0, 500), *rng.uniform(-1e-6, 1e-6, 50), 3.9, -3.9, 11.6, -11.6, 0.0]:
        reach, peak = t.left_peak if w >= 0.0 else t.right_peak
        assert t.u_for(w) == math.copysign(min(abs(w) / peak * reach, reach), w), w


def test_the_measured_response_inverted_gives_the_u_that_yaws_that_fast_up_to_the_peak(peaked_library):
    """What ``vel`` predicts forward speed with: not the secant (u_for), the response itself, where it rises."""
    turning = with_test_steering(peaked_library, (-30.0, -12.0, 0.0, 12.0, 30.0))["trot"].turning
    convex = turning.response
    assert convex.u_measured(12.0) == pytest.approx(0.5) and turning.u_for(12.0) == pytest.approx(0.4)
    assert convex.u_measured(21.0) == pytest.approx(0.75) and convex.u_measured(-21.0) == pytest.approx(-0.75)
    assert convex.u_measured(99.0) == 1.0 and convex.u_measured(-99.0) == -1.0
    walk = peaked_library["trot"].turning.response  # +0.6 at u = 0, 11.6 at 0.5, 2.7 at 1: the peak at 0.5
    assert walk.u_measured(0.6) == 0.0 and walk.u_measured(6.1) == pytest.approx(0.25)
    assert walk.u_measured(50.0) == 0.5  # never beyond the peak, where more u turns less
    assert walk.u_measured(-3.9) == pytest.approx(-0.5)
    assert walk.u_measured(-0.3) == pytest.approx(-0.1)  # its own veer of +0.6 at u = 0 undone first


def _with_slow_rows(lib, scale, yaw_factor, speed_factor):
    """``lib`` with every gait's response measured again at ``scale``: its yaw rates and speeds times these."""
    from dataclasses import replace

    for gait in lib:
        t = gait.turning
        gait.turning = replace(t, cadence_scales=[scale],
                               cadence_yaw_rate_deg_s=[[yaw_factor * w for w in t.response_yaw_rate_deg_s]],
                               cadence_speed_mps=[[speed_factor * v for v in t.response_speed_mps]])  # fmt: skip
    return lib


def test_the_response_between_measured_cadences_is_interpolated_and_held_beyond_them(steerable_library):
    t = _with_slow_rows(with_test_steering(steerable_library), 0.5, 0.2, 0.5)["trot"].turning
    halfway = t.at_cadence(0.75)  # from x0.5 (yaw x0.2, speed x0.5) to x1 (as measured)
    assert halfway.yaw_rate_deg_s == pytest.approx([0.6 * w for w in t.response_yaw_rate_deg_s])
    assert halfway.speed_mps == pytest.approx([0.75 * v for v in t.response_speed_mps])
    assert t.at_cadence(0.3).yaw_rate_deg_s == pytest.approx([0.2 * w for w in t.response_yaw_rate_deg_s])
    assert t.at_cadence(1.2).yaw_rate_deg_s == t.response_yaw_rate_deg_s
    slow = t.at_cadence(0.5)
    assert slow.peak(1.0) == (1.0, pytest.approx(0.2 * 13.0)) and slow.u_measured(0.6) == pytest.approx(0.25)


def test_vel_turns_at_a_cadence_whose_measured_response_reaches_the_rate(peaked_library):
    """Slowed to x0.5 the gait yaws a fifth as fast (the shipped trot at x0.7: a third): a slow walk that turns
    9 deg/s is not to be had by slowing the cadence, as a response scaled with the cadence would promise; vel
    picks a cadence that reaches 9 deg/s and predicts its forward speed there, at the u that response needs."""
    lib = _with_slow_rows(with_test_steering(peaked_library, (-30.0, -12.0, 0.0, 12.0, 30.0)), 0.5, 0.2, 0.5)
    turning, curve = lib["trot"].turning, lib["trot"].speed_curve
    c = _walking(lib).controller
    reply = c.request_velocity(0.05, 9.0)
    s = reply["speed"]
    at = turning.at_cadence(s)
    assert at.peak(1.0)[1] >= 9.0 > turning.at_cadence(0.5).peak(1.0)[1]
    u = at.u_measured(9.0)
    assert reply["expected_vx_mps"] == pytest.approx(curve.speed(s) * at.speed_at(u), abs=1e-3)
    assert turning.u_for(9.0) < u  # the secant would have asked for less and promised more speed


def test_turn_0_holds_the_heading_where_more_u_would_turn_less(peaked_library):
    """Knocked 20 deg off its heading while veering right, a walk-like gait asked for full left turns less (2.7
    deg/s, less than its 3 deg/s veer) and its heading ran away (to -7 deg after 30 s); kept at the peak it
    recovers."""
    gait = peaked_library["trot"]
    steering = Steering()
    steering.command(0.0)
    steering.sense(imu_at(0.0), DT)
    steering.update(gait, 1.0, True, True, DT)
    steering.reference = math.radians(20.0)
    headings, us = plant(gait, steering, 30.0, bias_deg_s=-3.0)
    assert abs(headings[-1] - 20.0) <= SteeringConfig().deadband_deg + 0.5 and np.abs(us).max() <= 0.5


@pytest.mark.parametrize("bias", [-3.0, 0.0, 3.0])  # deg/s: 4x the veer of a randomised robot
@pytest.mark.parametrize("gain", [0.6, 1.0, 1.4])
def test_turn_0_holds_the_heading_against_a_bias_and_a_wrong_model(steerable_library, bias, gain):
    gait = steerable_library["trot"]
    steering = Steering()
    steering.command(0.0)
    headings, _ = plant(gait, steering, 30.0, bias_deg_s=bias, gain=gain, yaw0=math.radians(40.0))
    assert np.abs(headings - 40.0).max() < 5.0  # the heading it had when it started...
    assert abs(headings[-1] - 40.0) <= SteeringConfig().deadband_deg + 0.5  # ...and back inside the deadband


@pytest.mark.parametrize("command", [-7.0, -4.0, 4.0, 7.0])
@pytest.mark.parametrize("gain", [0.8, 1.3])  # within reach: 0.8 x 12 deg/s - 1 of bias
def test_a_yaw_rate_is_tracked_on_average_however_wrong_the_response(steerable_library, command, gain):
    steering = Steering()
    steering.command(command)
    headings, _ = plant(steerable_library["trot"], steering, 8.0, bias_deg_s=1.0, gain=gain)
    rate = (headings[-1] - headings[200]) / 6.0
    assert rate == pytest.approx(command, rel=0.05)


def test_without_a_command_walking_holds_the_heading_it_started_with(steerable_library):
    """A robot told to walk goes straight: a gait that veers 3 deg/s is held, no command given."""
    steering = Steering()
    headings, us = plant(steerable_library["trot"], steering, 30.0, bias_deg_s=3.0, yaw0=math.radians(40.0))
    assert us.any() and not steering.active and steering.engaged
    assert np.abs(headings - 40.0).max() < 5.0 and abs(headings[-1] - 40.0) <= SteeringConfig().deadband_deg + 0.5


def test_with_hold_heading_off_the_gait_walks_open_loop_until_a_command(steerable_library):
    steering = Steering(SteeringConfig(hold_heading=False))
    headings, us = plant(steerable_library["trot"], steering, 5.0, bias_deg_s=3.0)
    assert not us.any() and headings[-1] == pytest.approx(15.0, abs=0.1)  # it veers, untouched
    steering.command(0.0)
    assert steering.active and steering.reference == pytest.approx(steering.heading)  # holds from here


def test_turn_0_after_a_turn_holds_where_the_robot_is_then(steerable_library):
    steering = Steering()
    steering.command(10.0)
    gait = steerable_library["trot"]
    plant(gait, steering, 3.0, gain=0.5)  # lags its reference
    steering.command(0.0)
    assert steering.reference == pytest.approx(steering.heading)


def test_a_turn_leaves_the_bias_its_hold_learnt_and_does_not_overshoot(steerable_library):
    """The integral is the gait's own veer, learnt while holding a heading; a turn's lag behind its moving
    reference is not a veer. Learnt while turning, it wound up (here to its bound, 12.5 deg/s), overshot every
    corner of the square course (the trot's by up to 27 deg; here by 12.9 deg) and each correction wound it up the
    other way. A yaw rate needs no integral to be tracked: the heading's lag behind its reference settles."""
    gait = steerable_library["trot"]
    steering = Steering()
    headings, _ = plant(gait, steering, 20.0, bias_deg_s=2.0)
    veer = steering.bias_deg_s
    assert veer < -1.0  # it learnt the veer
    steering.command(15.0)  # faster than the gait turns (its peak: 13 deg/s), as a corner asks near the cap
    headings, _ = plant(gait, steering, 4.0, bias_deg_s=2.0, yaw0=math.radians(headings[-1]))
    assert steering.bias_deg_s == veer
    corner = steering.reference
    steering.hold(corner)
    headings, _ = plant(gait, steering, 10.0, bias_deg_s=2.0, yaw0=math.radians(headings[-1]))
    assert (headings - math.degrees(corner)).max() < 8.0  # the loop's own overshoot (P through the heading filter)
    assert abs(headings[-1] - math.degrees(corner)) <= SteeringConfig().deadband_deg + 0.5


@settings(max_examples=60, deadline=None)
@given(error=st.floats(-1e6, 1e6), command=st.floats(-30, 30))
def test_the_feedback_is_bounded_and_u_is_rate_limited(steerable_library, error, command):
    cfg = SteeringConfig()
    steering = Steering(cfg)
    gait = steerable_library["trot"]
    steering.sense(imu_at(0.0), DT)
    steering.update(gait, 1.0, True, True, DT)
    steering.reference = math.radians(error)  # however far off the reference is
    steering.command(command)
    lo, hi = (gait.turning.u_for(command + d) for d in (-cfg.feedback_max_deg_s, cfg.feedback_max_deg_s))
    for _ in range(300):  # the robot never moves: the error grows as far as it is allowed to
        u0 = steering.u
        steering.update(gait, 1.0, True, True, DT)
        assert abs(steering.error_deg) <= cfg.error_max_deg + 1e-9
        assert abs(steering.u - u0) <= cfg.u_rate * DT + 1e-12
    assert lo - 1e-9 <= steering.u <= hi + 1e-9  # the feedback asks for at most F deg/s beyond the command


def test_with_the_imu_invalid_the_feedback_is_off_and_u_follows_the_command(steerable_library):
    gait = steerable_library["trot"]
    steering = Steering()
    steering.command(6.0)
    plant(gait, steering, 2.0, bias_deg_s=-8.0, valid=lambda t: t < 1.0)  # invalid for the last second
    assert steering.u == pytest.approx(gait.turning.u_for(6.0))  # the feed-forward alone


def test_yaw_of_a_quaternion():
    for yaw in (-3.0, -0.5, 0.0, 1.2, 3.1):
        assert yaw_of(imu_at(yaw).quaternion) == pytest.approx(yaw)


def test_turn_is_capped_at_the_gait_maximum_and_said_so(steerable_library):
    c = Controller(steerable_library, "trot")
    assert c.request_turn(50.0) == c.library["trot"].turning.max_yaw_rate_deg_s
    assert c.request_turn(-4.0) == -4.0
    with pytest.raises(InputError, match="yaw rate"):
        c.request_turn(float("nan"))


def test_a_gait_without_turning_synergies_refuses_turn_and_vel_clearly(synthetic_library):
    c = Controller(synthetic_library, "trot")
    for call in (lambda: c.request_turn(5.0), lambda: c.request_velocity(0.2, 0.0)):
        with pytest.raises(InputError, match="no turning synergies"):
            call()
    assert c.request_turn(0.0) == 0.0  # holding a heading needs nothing


def _walking(lib, gait="trot"):
    rt = Runtime(NullBackend(rate_hz=100.0), Controller(lib, gait))
    rt.controller.request_mode(Mode.WALK)
    rt.run(until=lambda r: r.controller.mode is Mode.WALK and not r.controller.status()["pose_move"])
    return rt


@pytest.mark.parametrize("mode", ["stop", "rest", "limp"])
def test_speed_and_turn_reset_on_stop_rest_and_limp(steerable_library, mode):
    rt = _walking(steerable_library)
    c = rt.controller
    c.request_speed(1.2)
    c.request_turn(8.0)
    c.request_mode(Mode.STAND if mode == "stop" else Mode(mode))
    rt.run(1.0)
    c.request_mode(Mode.WALK)
    rt.run(1.0)
    assert c.speed_target == 1.0 and not c.steering.active and c.status()["vel"] is None
    assert c.status()["turn"] == 0.0  # the old turn forgotten: it holds the heading this walk started with
    assert c.status()["heading_feedback"] is True


def test_vel_picks_a_cadence_from_the_speed_curve_and_vel_0_0_stands(steerable_library):
    rt = _walking(steerable_library)
    c = rt.controller
    reply = c.request_velocity(0.4, 0.0)
    assert reply["speed"] == pytest.approx(1.0, abs=0.05) and reply["expected_vx_mps"] == pytest.approx(0.4, abs=0.01)
    reply = c.request_velocity(0.1, 0.0)
    assert reply["speed"] < 0.6
    reply = c.request_velocity(0.0, 8.0)  # on the spot: the turn takes most of the stride
    assert reply["turn"] == 8.0 and reply["expected_vx_mps"] < 0.1
    with pytest.raises(InputError, match=r"forward speed must be in 0\.\.0\.4"):
        c.request_velocity(3.0, 0.0)
    c.request_velocity(0.0, 0.0)
    assert c.mode is Mode.STAND


def test_a_refused_speed_never_reads_as_inside_the_limit_its_error_prints(synthetic_library):
    """``vel`` takes at most the speed curve's best over a grid of cadences, here 0.4469 m/s (the curve's peak,
    0.45, is between two of them): 0.4470 is refused, and its error must not say 0..0.45."""
    c = peaked_off_the_cadence_grid(synthetic_library)
    v_max = c.fastest_mps()
    asked = round(v_max, 4) + 0.0001
    assert v_max < asked < round(v_max, 2)  # the case: rounded to centimetres per second the limit takes it
    with pytest.raises(InputError) as refused:
        c.request_velocity(asked, 0.0)
    assert float(re.search(r"must be in 0\.\.(\S+) m/s", str(refused.value)).group(1)) < asked


def test_the_expected_forward_speed_follows_the_cadence_the_turning_and_the_fade(steerable_library):
    """Dead reckoning's input (a course): the speed curve at the cadence, times the turning response's slowdown at
    u (0.4 m/s at u = 0, 0.02 at full turns), times the amplitude; nothing during a soft start."""
    c = Controller(steerable_library, "trot")
    c.request_mode(Mode.WALK)
    assert c.expected_forward_mps() == 0.0  # the soft start's pose move
    rt = _walking(steerable_library)
    c = rt.controller
    rt.run(1.0)  # the amplitude faded in
    assert c.expected_forward_mps() == pytest.approx(0.4)
    c.steering.open_loop_u = 1.0
    rt.run(1.0)
    assert c.expected_forward_mps() == pytest.approx(0.4 * 0.02 / 0.4)
    c.steering.open_loop_u = 0.0
    c.request_speed(0.5)
    rt.run(2.0)  # the cadence ramped down
    assert c.speed == 0.5 and c.expected_forward_mps() == pytest.approx(0.2)
    c.request_mode(Mode.STAND)
    rt.run(1.0)  # faded out
    assert c.expected_forward_mps() == pytest.approx(0.0)


def test_vel_reaches_the_speed_curve_s_peak_where_it_is_not_at_the_fastest_cadence(synthetic_library):
    """A measured curve may fall again at the top (the shipped walk's does): the speed at its peak is accepted
    and walked at the peak's cadence (a course at the gait's own speed once asked for more than the fastest
    cadence gave, and was refused)."""
    from stoch_pi.gait import SpeedCurve

    lib = with_test_steering(synthetic_library)  # a copy of its own: the curve is changed below
    lib["trot"].speed_curve = SpeedCurve([0.3, 0.8, 1.0, 1.5], [0.1, 0.5, 0.45, 0.3])
    c = _walking(lib).controller
    assert c.fastest_mps() == pytest.approx(0.5, abs=0.01)
    reply = c.request_velocity(0.5, 0.0)
    assert reply["speed"] == pytest.approx(0.8, abs=0.03) and reply["expected_vx_mps"] == pytest.approx(0.5, abs=0.01)
    with pytest.raises(InputError, match=r"0\.\.0\.500 m/s"):
        c.request_velocity(0.51, 0.0)


def test_an_old_format_library_still_loads_and_cannot_be_steered(tmp_path, synthetic_library):
    path = synthetic_library.save(tmp_path / "v2.yaml")
    old = tmp_path / "v1.yaml"
    old.write_text(path.read_text().replace("format: stoch-gaits/2", "format: stoch-gaits/1"))
    lib = load_library(old)
    assert all(g.turning is None for g in lib)


def test_turning_synergies_survive_a_save_and_load(tmp_path, steerable_library):
    lib = load_library(steerable_library.save(tmp_path / "lib.yaml"))
    a, b = steerable_library["trot"], lib["trot"]
    assert np.allclose(a.turning.left.spin.S, b.turning.left.spin.S) and b.turning.response_yaw_rate_deg_s[-1] == 13.0
    assert b.speed_curve.speed(1.0) == pytest.approx(0.4)
    assert b.turning.cadence_scales == []  # measured at speed scale 1 only: vel holds that response at any cadence
    slow = _with_slow_rows(with_test_steering(steerable_library), 0.7, 0.3, 0.8)
    c = load_library(slow.save(tmp_path / "slow.yaml"))["trot"].turning
    assert c.cadence_scales == [0.7] and c.cadence_yaw_rate_deg_s[0][-1] == pytest.approx(0.3 * 13.0)
    assert c.at_cadence(0.8).speed_mps == pytest.approx(slow["trot"].turning.at_cadence(0.8).speed_mps)


def _slow(t, scales, yaw):
    t["at_cadences"] = {"frequency_scale": scales, "yaw_rate_deg_s": yaw, "speed_mps": [[0.1] * 5] * len(yaw)}


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda t: t["response"].__setitem__("yaw_rate_deg_s", [-5, 0, float("nan"), 6, 13]), "turning.response.yaw"),
        (lambda t: t.__setitem__("max_yaw_rate_deg_s", 40), "turning.max_yaw_rate_deg_s"),
        (lambda t: t["left"]["spin"].__setitem__("S", [[1.0] * 8]), "turning.left.spin.S"),
        (lambda t: t["left"]["arc"].__setitem__("S", [[9.0] * 8] * 4), "turning.left.arc.S"),
        (lambda t: t["right"]["spin"].__setitem__("frequency_scale", float("nan")), "turning.right.spin.frequency_sc"),
        (lambda t: t["right"].pop("arc"), "turning.right.arc"),
        (lambda t: t["response"].__setitem__("u", [-1, 0.5, 1]), "turning.response"),
        (lambda t: _slow(t, [0.7, 1.0], [[1.0] * 5] * 2), "turning.at_cadences.frequency_scale"),
        (lambda t: _slow(t, [0.7], [[1.0, float("nan"), 0.0, 1.0, 2.0]]), "turning.at_cadences.yaw_rate_deg_s"),
        (lambda t: _slow(t, [0.6, 0.8], [[1.0] * 5]), "turning.at_cadences.yaw_rate_deg_s"),
    ],
)
def test_a_bad_turning_field_is_refused_by_name(tmp_path, steerable_library, edit, field):
    from stoch_pi.fileio import dump_yaml
    from stoch_pi.gait_file import library_to_dict

    data = library_to_dict(steerable_library)
    edit(data["gaits"]["trot"]["turning"])
    path = tmp_path / "bad.yaml"
    path.write_text(dump_yaml(data))
    with pytest.raises(InputError, match=f"gaits.trot.{field}"):
        load_library(path)


def test_a_gait_given_turning_keeps_everything_else_and_saves(tmp_path):
    from sim_backend.lab.turning_search import with_turning
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait import Measured, Synergy, TurnSide
    from stoch_pi.gait_file import load_library

    lib = load_library(default_gait_library())
    gait = lib["walk"]
    gait.measured = Measured(60.0, 0.5, False, 20, 20.0, 0.4, 0.3, 0, 0, {"command": "test"})
    side = TurnSide(Synergy(gait.S), Synergy(gait.S))
    turned = with_turning(lib, gait, side, side)
    back = load_library(turned.save(tmp_path / "t.yaml"))["walk"]
    assert back.provenance == gait.provenance and back.measured == gait.measured
    assert back.turning is not None and back.speed_curve == gait.speed_curve


@needs_pybullet
@pytest.mark.parametrize("lag, rate, drift", [(0.6, 10.0, 0.0), (1.3, -4.0, 2.0), (0.0, 15.0, 0.0)])
def test_the_step_figures_recover_a_known_dead_time_rate_and_wander(lag, rate, drift):
    """steering_bench step's analysis on a synthetic heading: the gait's swing within a cycle (averaged out),
    an own drift before the step (the wander), and a ramp starting ``lag`` after the step."""
    from sim_backend.lab.steering_bench import STEP_AT_S, STEP_SECONDS, step_figures

    hz, f = 100.0, 2.5
    t = np.arange(round(STEP_SECONDS * hz)) / hz
    before = np.minimum(t, STEP_AT_S)
    yaw = 3.0 * np.sin(2 * np.pi * f * t) + drift * before + rate * np.maximum(t - STEP_AT_S - lag, 0.0)
    dead, achieved, wander = step_figures(yaw, hz, f)
    assert dead == pytest.approx(lag, abs=0.1)  # a quarter cycle: the cycle average smears the corner
    assert achieved == pytest.approx(rate, rel=0.03)
    assert wander == pytest.approx(drift, abs=0.05)


@needs_pybullet
def test_the_hold_figures_average_out_the_strides_own_yaw_swing():
    """steering_bench hold's two heading errors on a synthetic heading: a stride's swing of +-4 deg about a
    heading that drifts to 2 deg reads 6 deg instantaneous and 2 deg (to within the last cycle's drift)
    cycle-averaged."""
    from sim_backend.lab.steering_bench import heading_errors

    hz, f = 100.0, 2.0
    t = np.arange(round(30.0 * hz)) / hz
    yaw = 4.0 * np.sin(2 * np.pi * f * t) + 2.0 * t / t[-1] + 10.0  # any start: the error is from the first
    instantaneous, averaged = heading_errors(yaw, hz, f)
    assert instantaneous == pytest.approx(6.0, abs=0.05)
    assert averaged == pytest.approx(2.0, abs=0.05) and averaged < instantaneous
    assert heading_errors([3.0], hz, f) == (0.0, 0.0)  # a trial that fell at once


@needs_pybullet
def test_a_search_of_one_turn_keeps_the_other_three_to_the_bit_and_says_so():
    """``stoch-pi search-turning --search right_arc``: one weak turn searched again (in miniature: two candidates,
    3 s walks, the nominal robot), the library's other synergies kept exactly, and the record names them; a
    candidate beyond the servos scores below any that walks (a slippery robot's turns score -30 and less)."""
    import argparse

    from sim_backend.lab.turning_search import INFEASIBLE_TURN, KNOTS, TurnProblem, search_turning, turn_scales
    from stoch_pi.data import default_gait_library

    lib = load_library(default_gait_library())
    old = lib["trot"].turning
    fast = TurnProblem(lib, "trot", -1.0, "arc", 3.0, (), None).evaluate(np.full(9, 1.2))  # past the servos
    assert fast.score < INFEASIBLE_TURN and "servos allow" in fast.problems[0]  # below any turn that walks
    for side in (old.left, old.right):
        for knot in side.knots():  # the search's x of every synergy the library has (the kept ones' starts)
            x = turn_scales(lib["trot"], knot)
            np.testing.assert_allclose(lib["trot"].S * x[None, :-1], knot.S, atol=1e-8)
            assert x[-1] == knot.frequency_scale
    args = argparse.Namespace(search=("right_arc",), robots=[], seconds=3.0, iterations=1, population=2, elites=1,
                              seed=0, worst_weight=0.5, even_weight=0.0, robot=None)  # fmt: skip
    left, right, prov = search_turning(lib, "trot", args, workers=1, log=lambda m: None)
    assert left.arc is old.left.arc and left.spin is old.left.spin and right.spin is old.right.spin
    assert not np.array_equal(right.arc.S, old.right.arc.S)  # the search's start is the left arc mirrored
    assert prov["kept"] == [k for k in KNOTS if k != "right_arc"] and list(prov["search_best"]) == ["right_arc"]
    assert prov["kept_from"]["command"] == old.provenance["command"] and "0.5 x least" in prov["method"]


def _largest_fitting(lib, side_at, lo: float, hi: float) -> float:
    """The largest v in lo..hi (to the last bit) at which the turning side ``side_at(v)`` fits the servos and the
    joints as the library checks them (both sides alike)."""
    from sim_backend.lab.turning_search import with_turning

    for _ in range(60):
        mid = 0.5 * (lo + hi)
        try:
            with_turning(lib, lib["trot"], *[side_at(mid)] * 2)
        except InputError:
            hi = mid
        else:
            lo = mid
    return lo


@needs_pybullet
def test_a_turn_within_the_servos_only_until_it_is_rounded_for_the_file_is_refused_by_the_search():
    """The search ranks a candidate by what the library will hold (9 significant digits): a turn at the servos'
    edge can go over it rounded, and the tool would die measuring it."""
    from sim_backend.lab.turning_search import INFEASIBLE_TURN, TurnProblem, stored
    from stoch_pi.data import default_gait_library

    lib = load_library(default_gait_library())
    problem = TurnProblem(lib, "trot", 1.0, "arc", 0.5, (), None)
    for scale in np.linspace(1.0, 1.1, 11):  # the gait's own S, each column scaled, cycled at the servos' edge
        stroke = np.full(8, scale)
        x = np.r_[stroke, _largest_fitting(lib, lambda f, k=stroke: problem.side(np.r_[k, f]), 0.5, 1.2)]
        if problem.excess(stored(problem.side(x))) > 0.0:
            break
    else:
        pytest.fail("no turn found that the file's rounding takes beyond the servos")
    refused = problem.evaluate(x)
    assert refused.score < INFEASIBLE_TURN and "servos allow" in refused.problems[0]


@needs_pybullet
def test_an_arc_searched_again_must_fit_the_servos_with_the_spin_it_is_kept_with():
    """A side's blend cycles at the faster of its two cadences: the pace's right arc, searched again, fitted on
    its own but not at its kept spin's cadence (x1.11), and the tool died as it measured the winner."""
    from sim_backend.lab.turning_search import INFEASIBLE_TURN, TurnProblem
    from stoch_pi.data import default_gait_library

    lib = load_library(default_gait_library())
    spin = lib["trot"].turning.right.spin
    alone, kept = (TurnProblem(lib, "trot", -1.0, "arc", 0.5, (), None, None, s) for s in (None, spin))
    stroke = _largest_fitting(lib, lambda c: alone.side(np.r_[np.full(8, c), 1.0]), 0.5, 1.5)  # at its own cadence
    x = np.r_[np.full(8, 0.99 * stroke), 1.0]
    assert spin.frequency_scale > 1.0 / 0.99 and alone.excess(alone.side(x)) == 0.0  # fits on its own
    refused = kept.evaluate(x)
    assert refused.score < INFEASIBLE_TURN and "servos allow" in refused.problems[0]


@needs_sim_distribution
@pytest.mark.parametrize("flag, value", [("--worst-weight", "nan"), ("--worst-weight", "1.5"),
                                         ("--even-weight", "-1"), ("--search", "left"), ("--search", ",")])  # fmt: skip
def test_the_turning_search_refuses_a_bad_flag_in_one_line(flag, value, tmp_path, capsys):
    from stoch_pi.cli import main

    code = main(["search-turning", "gaits/stoch.yaml", "--out", str(tmp_path / "out.yaml"), flag, value])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and f"search-turning: argument {flag}:" in err[0]
    assert not (tmp_path / "out.yaml").exists()
