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
    from stoch_pi.gait_file import load_library

    backend = SimBackend(rate_hz=rate, initial_q=initial_q)
    truth = TruthTracker(backend)
    commands = []

    def observe(record):
        truth.after_tick()
        commands.append(rt.controller.last_q.copy())  # the controller's own output, before the safety limiter

    rt = Runtime(backend, Controller(load_library(default_gait_library()), gait, config), observers=[observe])
    return rt, truth, commands


def _walk_up(rt):
    from stoch_pi.control.controller import Mode

    rt.controller.request_mode(Mode.WALK)
    rt.run(until=lambda r: r.controller.mode is Mode.WALK)
    rt.run(1.0)


def test_switching_from_the_fast_trot_into_the_bound_stands_at_any_phase():
    """The trot at 0.9 m/s into the bound at 0.35: a bound searched with its knees 23 deg more folded than the
    trot's (the posture blended in one cycle) fell in 5 of 12 switch phases, 0 to 33 ticks after walking up."""
    for late in (0, 6, 30):
        rt, truth, _ = _runtime()
        with rt.backend:
            _walk_up(rt)
            rt.run(late / rt.backend.rate_hz)
            rt.controller.request_gait("bound")
            rt.run(3.0)
        assert not truth.fell and rt.safety.faults == [], late


@pytest.mark.parametrize("turn", [0.0, 8.0])
def test_switching_trot_bound_walk_trot_while_walking(turn):
    """The controller's blend itself is continuous (checked before the limiter, which would clamp any jump),
    with a yaw-rate command held through every switch."""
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
    if turn == 0:
        assert truth.distance() > 1.5 and abs(math.degrees(truth.yaw_unwrapped)) < 10.0  # on, and on heading
    else:
        assert math.degrees(truth.yaw_unwrapped) > 30.0  # it kept turning left through the switches


@pytest.mark.parametrize("command", [5.0, -5.0, 10.0, -10.0, "max", "-max"])
def test_the_trot_tracks_a_yaw_rate_command_in_both_directions(command):
    """Steady state (5..11 s after the command, given with walk) within 20 % of the command: measured 15, 11, 2, 8,
    12 and 1 %, and over the nominal robot nudged 10 times at worst 13, 15, 21, 9, 8 and 5 % (``steering_bench
    tracking``: a draw on another machine may land near the bound). The trot's cap is about 24 deg/s."""
    from stoch_pi.control.controller import Mode

    rt, truth, _ = _runtime(gait="trot")
    cap = rt.controller.library["trot"].turning.max_yaw_rate_deg_s
    command = {"max": cap, "-max": -cap}.get(command, command)
    with rt.backend:
        rt.controller.request_mode(Mode.WALK)
        assert rt.controller.request_turn(command) == command
        rt.run(5.0)
        yaw0 = truth.yaw_unwrapped
        rt.run(6.0)
        rate = math.degrees(truth.yaw_unwrapped - yaw0) / 6.0
    assert not truth.fell and rt.safety.faults == []
    assert cap >= 20.0 and abs(rate - command) < 0.2 * abs(command), rate


def test_turn_0_holds_the_trots_heading_for_30_s():
    from stoch_pi.control.controller import Mode

    rt, truth, _ = _runtime(gait="trot")
    worst = []
    rt.observers.append(lambda record: worst.append(abs(math.degrees(truth.yaw_unwrapped))))
    with rt.backend:
        rt.controller.request_mode(Mode.WALK)
        rt.controller.request_turn(0.0)
        rt.run(31.0)
    assert not truth.fell and rt.safety.faults == [] and max(worst) <= 5.0, max(worst)
    assert truth.distance() / 31.0 > 0.6  # and it keeps walking while it holds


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


def test_a_trace_shows_a_turn_second_by_second(capsys):
    """``steering_bench trace``: one row per second, u within its row's least and most, the heading turning the
    commanded way (the trot told +10 deg/s turns at least 15 deg in seconds 2..5), and the table printed."""
    from sim_backend.lab.steering_bench import TRACE_COLUMNS, main, trace_rows

    rows = trace_rows("trot", None, 6.0, turn_deg_s=10.0)
    assert [r[0] for r in rows] == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    assert all(len(r) == len(TRACE_COLUMNS) and -1.0 <= r[2] <= r[1] <= r[3] <= 1.0 for r in rows)
    assert rows[5][6] - rows[1][6] > 15.0 and rows[5][7] > 0.2  # still walking on
    assert main(["trace", "--gaits", "trot", "--nudge", "3", "--seconds", "2", "--workers", "1"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("| t_s | u_mean") and len(out) == 2 + 2


def test_hold_per_robot_lists_every_robot_it_walked(capsys):
    from sim_backend.lab.steering_bench import main

    args = ["hold", "--gaits", "trot", "--trials", "2", "--nudges", "1", "--seconds", "2", "--per-robot"]
    assert main([*args, "--workers", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    held = lines.index(next(line for line in lines if "| held |" in line))
    assert [line.split("|")[2].strip() for line in lines[held + 1 : held + 5]] == [
        "nominal", "nudged 0", "robot 0", "robot 1"
    ]  # fmt: skip
