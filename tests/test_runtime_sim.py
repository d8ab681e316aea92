"""The runtime loop driving the simulated robot: gait switching, turning, soft start, a shove."""

import math

import numpy as np
import pytest

from tests.conftest import needs_pybullet

pytestmark = [needs_pybullet, pytest.mark.sim]


def _runtime(initial_q=None, gait="trot", rate=100.0, config=None):
    from sim_backend.backend import SimBackend
    from stoch_pi.control.controller import Controller
    from stoch_pi.control.loop import Runtime
    from stoch_pi.control.odometry import TruthTracker
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait import load_library

    backend = SimBackend(rate_hz=rate, initial_q=initial_q)
    truth = TruthTracker(backend)
    commands = []

    def observe(rt, state, command):
        truth.after_tick()
        commands.append(rt.controller.last_q.copy())  # the controller's own output, before the safety limiter

    rt = Runtime(backend, Controller(load_library(default_gait_library()), gait, config), observers=[observe])
    return rt, truth, commands


def _walk_up(rt):
    from stoch_pi.control.controller import Mode

    rt.controller.request_mode(Mode.WALK)
    rt.run(until=lambda r: r.controller.mode is Mode.WALK)
    rt.run(1.0)


@pytest.mark.parametrize("turn", [0.0, 0.5])
def test_switching_trot_bound_walk_trot_while_walking(turn):
    """The controller's blend itself is continuous (checked before the limiter, which would clamp any jump)."""
    from stoch_pi import robot

    rt, truth, cmds = _runtime()
    rt.controller.request_turn(turn)
    with rt.backend:
        _walk_up(rt)
        for gait in ("bound", "walk", "trot"):
            rt.controller.request_gait(gait)
            rt.run(3.0)
        q = np.array(cmds)
    assert not truth.fell
    step = np.abs(np.diff(q, axis=0)).max()
    assert step <= robot.MAX_JOINT_SPEED_RAD_S / rt.backend.rate_hz + 1e-9  # continuous, never above 461 deg/s
    assert rt.safety.faults == []
    assert truth.distance() > (2.0 if turn == 0 else 1.0)  # turning, less of it is along the start heading


@pytest.mark.parametrize("turn", [1.0, -1.0])
def test_turning_yaws_the_robot_in_the_commanded_direction(turn):
    """In the walk (the trot of this model does not turn reliably: its loaded feet slip; see the notes)."""
    rt, truth, _ = _runtime(gait="walk")
    with rt.backend:
        _walk_up(rt)
        rt.controller.request_turn(turn)
        rt.run(2.0)  # turn ramps in
        yaw0 = truth.yaw_unwrapped
        rt.run(6.0)
        rate = math.degrees(truth.yaw_unwrapped - yaw0) / 6.0
    assert not truth.fell
    assert math.copysign(1.0, rate) == math.copysign(1.0, turn) and abs(rate) > 2.0, rate


def test_soft_start_from_a_random_pose_respects_the_rate_limit():
    from stoch_pi.control.controller import Mode

    rng = np.random.default_rng(4)
    initial = rng.uniform(-0.5, 0.5, 8)
    rt, truth, cmds = _runtime(initial_q=initial)
    with rt.backend:
        measured = rt.backend.read().q
        rt.controller.request_mode(Mode.STAND)
        rt.run(3.0)
        q = np.array([measured, *cmds])
    speed = np.abs(np.diff(q, axis=0)).max() * rt.backend.rate_hz
    assert speed <= rt.controller.config.soft_start_speed * 1.0001
    assert not truth.fell


def test_a_shove_that_tips_the_robot_triggers_the_safe_action():
    from stoch_pi.control.controller import Mode

    rt, _, _ = _runtime()
    with rt.backend:
        _walk_up(rt)
        rt.backend.push([0.0, 120.0, 0.0], duration_s=0.15)
        rt.run(2.0)
        enabled = rt.backend._enabled
    kinds = [f.kind for f in rt.safety.faults]
    assert "tilt" in kinds
    assert rt.controller.mode is Mode.FAULT and not enabled  # limp after a tilt
