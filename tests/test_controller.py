"""The controller and the loop on the null backend: continuity, phase, soft start, modes, bad requests."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from stoch_pi import robot
from stoch_pi.control.controller import Controller, ControllerConfig, Mode, rest_pose
from stoch_pi.control.loop import Runtime
from stoch_pi.errors import InputError
from stoch_pi.gait import turn_weights
from stoch_pi.hal.null import NullBackend

RATE = 200.0


def _runtime(lib, initial_q=None, gait="trot", config=None):
    backend = NullBackend(rate_hz=RATE, initial_q=initial_q)
    commands = []
    watch = [lambda record: commands.append(record.command.q.copy())]
    rt = Runtime(backend, Controller(lib, gait, config), observers=watch)
    return rt, commands


def _walking(lib, **kw):
    rt, cmds = _runtime(lib, **kw)
    rt.controller.request_mode(Mode.WALK)
    rt.run(until=lambda r: r.controller.mode is Mode.WALK)
    rt.run(2.0)  # amplitude fully up
    cmds.clear()
    return rt, cmds


def _max_rates(cmds):
    q = np.array(cmds)
    v = np.diff(q, axis=0) * RATE
    a = np.diff(v, axis=0) * RATE
    return np.abs(v).max(), np.abs(a).max()


def test_gait_switching_is_continuous_in_position_and_velocity(synthetic_library):
    rt, cmds = _walking(synthetic_library)
    rt.run(1.0)
    _, a_steady = _max_rates(cmds)
    for gait in ("bound", "walk", "trot"):
        rt.controller.request_gait(gait)
        rt.run(1.5)
    v_all, a_all = _max_rates(cmds)
    assert v_all < robot.MAX_JOINT_SPEED_RAD_S
    # a smoothstep blend keeps the acceleration of the same order as the gaits' own (no velocity step)
    assert a_all < 3.0 * max(a_steady, 1.0)
    assert rt.controller.gait == "trot" and not rt.controller.status()["blending"]


def test_speed_changes_keep_the_phase_continuous(synthetic_library):
    rt, _ = _walking(synthetic_library)
    f0 = synthetic_library["trot"].frequency_hz
    phases = []
    rt.observers.append(lambda record: phases.append(record.phase))
    for speed in (1.3, 0.5, 1.0):
        rt.controller.request_speed(speed)
        rt.run(1.5)
    steps = (np.diff(phases) + 0.5) % 1.0 - 0.5
    assert np.all(steps > 0)  # never backwards
    assert steps.max() <= 1.3 * f0 / RATE + 1e-9  # never a jump beyond the fastest frequency


def test_the_speed_scale_is_capped_by_the_servo_speed(synthetic_library):
    rt, _ = _walking(synthetic_library)
    rt.controller.request_speed(1.5)
    rt.run(3.0)
    cap = rt.controller.max_speed_scale()
    assert rt.controller.speed <= cap + 1e-9


@settings(max_examples=25, deadline=None)
@given(arrays(np.float64, 8, elements=st.floats(-0.7, 0.7)))
def test_soft_start_from_any_pose_never_exceeds_its_speed(synthetic_library, initial):
    initial = robot.clip_to_limits(initial)
    config = ControllerConfig(soft_start_speed=math.radians(60))
    rt, cmds = _runtime(synthetic_library, initial_q=initial, config=config)
    rt.controller.request_mode(Mode.STAND)
    rt.run(until=lambda r: not r.controller.status()["pose_move"] and r.ticks > 2)
    q = np.array([initial, *cmds])
    speed = np.abs(np.diff(q, axis=0)).max() * RATE
    assert speed <= math.radians(60) * 1.0001
    assert np.allclose(cmds[-1], synthetic_library["trot"].Z, atol=1e-9)


def test_stop_finishes_in_the_stand_pose_and_rest_crouches(synthetic_library):
    rt, cmds = _walking(synthetic_library)
    rt.controller.request_mode(Mode.STAND)
    rt.run(2.0)
    assert np.allclose(cmds[-1], synthetic_library["trot"].Z, atol=1e-9)
    rt.controller.request_mode(Mode.REST)
    rt.run(3.0)
    assert rt.controller.mode is Mode.REST
    assert np.allclose(cmds[-1], rest_pose(0.155), atol=1e-9)


def test_limp_turns_the_outputs_off(synthetic_library):
    rt, _ = _walking(synthetic_library)
    rt.controller.request_mode(Mode.LIMP)
    rt.tick()
    assert rt.backend.enabled is False


def test_turning_replays_the_steered_cycle_at_the_steering_u(steerable_library):
    rt, _ = _walking(steerable_library)
    gait = steerable_library["trot"]
    c = rt.controller
    c.steering.open_loop_u = 0.7
    rt.run(0.5)
    q = c.update(rt.backend.read(), rt.t + 1.0 / RATE, 1.0 / RATE).q
    assert np.allclose(q, gait.pose(c.phase, turn_weights(0.7)), atol=1e-9)
    assert not np.allclose(q, gait.q(c.phase), atol=1e-3)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda c: c.request_speed(9.0), "speed must be"),
        (lambda c: c.request_turn(float("nan")), "turn must be"),
        (lambda c: c.request_turn(5.0), "no turning synergies"),
        (lambda c: c.request_gait("moonwalk"), "no gait named"),
        (lambda c: c.request_mode("fault"), "safety layer"),
    ],
)
def test_bad_requests_are_refused_and_change_nothing(synthetic_library, call, match):
    c = Controller(synthetic_library, "trot")
    before = c.status()
    with pytest.raises(InputError, match=match):
        call(c)
    assert c.status() == before


def test_a_switch_between_far_apart_gaits_never_outruns_the_servos():
    """The weights' own motion adds to the gaits': the shipped bound into the walk in one cycle asked 1.1 % more
    than the servos' 461 deg/s (the limiter would clamp it); the switch is lengthened instead."""
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library

    lib = load_library(default_gait_library())
    rt, _ = _walking(lib, gait="bound")
    asked = []  # the controller's own commands, before the limiter
    rt.observers.append(lambda record: asked.append(rt.controller.last_q.copy()))
    lengths = []
    for gait in ("walk", "trot", "bound", "pace", "gallop", "walk", "bound"):
        lengths.append(rt.controller.switch_cycles(lib[gait]))
        rt.controller.request_gait(gait)
        rt.run(2.5)
    v, _ = _max_rates(asked)
    assert v <= robot.MAX_JOINT_SPEED_RAD_S * (1 + 1e-9)
    assert max(lengths) > rt.controller.config.blend_cycles  # some switch did need longer


def _clipped_by_the_limiter(rt):
    """Wrap the runtime's limiter: the ticks at which it had to change what the controller asked for."""
    clipped, limit = [], rt.safety.limit

    def watching(command, state, dt):
        asked = command.q.copy()
        out = limit(command, state, dt)
        if out.enabled and np.abs(out.q - asked).max() > 1e-9:
            clipped.append((rt.ticks, math.degrees(float(np.abs(out.q - asked).max()))))
        return out

    rt.safety.limit = watching
    return clipped


@pytest.mark.parametrize("after_ticks", [1, 20, 60])
def test_a_gait_switch_during_the_soft_start_moves_the_soft_start_to_the_new_stand(after_ticks):
    """A switch sent during the soft start had blended on top of it: when the move ended, the mix's pose was
    17-23 deg from where it had gone, and the limiter clipped the jump. Now the move is turned to the new gait's
    stand pose: the limiter never has to step in. (The shipped gaits: their stand poses differ.)"""
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library

    folded = np.radians([10.0, -40.0, -10.0, 40.0, 10.0, -40.0, -10.0, 40.0])
    rt, cmds = _runtime(load_library(default_gait_library()), initial_q=folded)
    clipped = _clipped_by_the_limiter(rt)
    rt.controller.request_mode(Mode.WALK)
    rt.run(after_ticks / RATE)
    assert rt.controller.status()["pose_move"]
    rt.controller.request_gait("bound")
    rt.run(4.0)
    assert clipped == [] and rt.controller.gait == "bound" and rt.controller.mode is Mode.WALK
    assert np.abs(np.diff(np.array(cmds), axis=0)).max() <= robot.MAX_JOINT_SPEED_RAD_S / RATE


def test_a_storm_of_gait_switches_blends_two_gaits_at_most_and_ends_on_the_last_asked(synthetic_library):
    """723 switches in 10 s (a client repeating `gait X`): each had started a switch from the present mix, so the
    mix grew to every gait and each switch's length was worked out anew (the tick's median 19 -> 584 us). Now a
    request during a switch waits for it to end, the latest replacing any before it."""
    rt, _ = _walking(synthetic_library)
    names = synthetic_library.names()
    rng = np.random.default_rng(3)
    widest = 0
    for _ in range(int(10 * RATE)):
        if rng.random() < 723 / (10 * RATE):
            last = str(rng.choice(names))
            rt.controller.request_gait(last)
        rt.tick()
        widest = max(widest, len(rt.controller._mix))
    assert widest <= 2 and rt.controller.gait == last
    rt.run(3.0)
    assert rt.controller.status()["gait"] == last and not rt.controller.status()["blending"]
