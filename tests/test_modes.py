"""The mode machine on its own: every request from every mode, the fault rules, and how a move ends."""

import numpy as np
import pytest

from stoch_pi.control.modes import POWER_ON_S, Mode, Modes

STAND_POSE, REST_POSE = np.full(8, 0.1), np.full(8, -0.2)
SPEED = 1.0  # rad/s at a move's peak: a move of 0.6 rad takes 0.9 s


def _in(mode: Mode, move: bool = False) -> Modes:
    """A machine in ``mode``; with ``move`` a move toward its pose already under way."""
    m = Modes()
    if mode is Mode.FAULT:
        m.request(Mode.STAND, lambda: STAND_POSE, REST_POSE)
        m.start_move(np.zeros(8), 0.0, SPEED, measured=True)
        m.pose(10.0)  # standing
        m.fault(limp=False, outputs_off=False, rest_pose=REST_POSE)
    elif mode is not Mode.LIMP:
        m.request(Mode.STAND if mode is Mode.WALK else mode, lambda: STAND_POSE, REST_POSE)
        m.start_move(np.zeros(8), 0.0, SPEED, measured=True)
        if not move:
            m.pose(10.0)
        if mode is Mode.WALK:
            m.request(Mode.WALK, lambda: STAND_POSE, REST_POSE)
    return m


def _ask(m: Modes, mode: Mode) -> Modes:
    m.request(mode, lambda: STAND_POSE, REST_POSE)
    return m


@pytest.mark.parametrize("start", [Mode.LIMP, Mode.STAND, Mode.WALK, Mode.REST, Mode.FAULT])
def test_limp_is_at_once_from_anything(start):
    m = _ask(_in(start), Mode.LIMP)
    assert (m.mode, m.pose_move, m.limp, m.starting) == (Mode.LIMP, False, True, False)


@pytest.mark.parametrize("start", [Mode.LIMP, Mode.STAND, Mode.WALK, Mode.REST, Mode.FAULT])
def test_rest_is_a_move_to_the_rest_pose_from_anything(start):
    m = _ask(_in(start), Mode.REST)
    assert m.mode is Mode.REST and m.move is None and np.array_equal(m.goal, REST_POSE)


@pytest.mark.parametrize("start", [Mode.LIMP, Mode.REST, Mode.FAULT])
@pytest.mark.parametrize("asked", [Mode.STAND, Mode.WALK])
def test_stand_or_walk_from_limp_rest_or_fault_is_a_soft_start_that_ends_in_what_was_asked(start, asked):
    m = _ask(_in(start), asked)
    assert m.mode is Mode.STAND and np.array_equal(m.goal, STAND_POSE) and m.walk_after is (asked is Mode.WALK)
    m.start_move(np.full(8, -0.5), 1.0, SPEED, measured=True)  # 0.6 rad: 0.9 s
    assert m.starting and m.pose_move
    _, standing = m.pose(1.0 + 1.5 * POWER_ON_S)
    assert not m.starting and not standing  # powered on; still moving
    q, standing = m.pose(2.0)
    assert standing and np.allclose(q, STAND_POSE) and m.mode is asked and not m.pose_move


def test_stand_and_walk_during_a_soft_start_change_what_it_ends_in():
    m = _ask(_in(Mode.LIMP), Mode.WALK)
    m.start_move(np.zeros(8), 0.0, SPEED, measured=True)
    _ask(m, Mode.STAND)
    assert m.mode is Mode.STAND and not m.walk_after and m.move is not None  # the same move goes on
    _ask(m, Mode.WALK)
    assert m.walk_after and m.pose(5.0)[1] and m.mode is Mode.WALK


def test_stand_and_walk_switch_at_once_while_the_gait_plays():
    m = _ask(_in(Mode.STAND), Mode.WALK)
    assert m.mode is Mode.WALK and not m.pose_move
    assert _ask(m, Mode.STAND).mode is Mode.STAND and not m.pose_move


def test_a_crouching_fault_is_a_move_to_rest_and_not_restarted():
    m = _in(Mode.WALK)
    assert m.fault(limp=False, outputs_off=False, rest_pose=REST_POSE)
    assert m.mode is Mode.FAULT and not m.fault_limp and np.array_equal(m.goal, REST_POSE)
    m.start_move(np.zeros(8), 0.0, SPEED, measured=False)
    under_way = m.move
    assert m.fault(limp=False, outputs_off=False, rest_pose=REST_POSE) and m.move is under_way
    _, standing = m.pose(10.0)
    assert not standing and m.mode is Mode.FAULT and not m.limp  # held crouched


def test_a_fault_with_the_outputs_off_is_limp_and_a_limp_fault_absorbs_every_later_one():
    m = _in(Mode.LIMP)
    assert m.fault(limp=False, outputs_off=True, rest_pose=REST_POSE)  # a crouch would power it: limp instead
    assert m.mode is Mode.FAULT and m.fault_limp and m.limp and not m.pose_move
    assert not m.fault(limp=False, outputs_off=True, rest_pose=REST_POSE)
    assert not m.fault(limp=True, outputs_off=False, rest_pose=REST_POSE)
    assert m.mode is Mode.FAULT and m.limp
    assert _ask(m, Mode.STAND).mode is Mode.STAND  # only an operator's request leaves it


def test_a_limp_fault_drops_a_move_under_way():
    m = _ask(_in(Mode.LIMP), Mode.STAND)
    m.start_move(np.zeros(8), 0.0, SPEED, measured=True)
    assert m.fault(limp=True, outputs_off=False, rest_pose=REST_POSE)
    assert (m.mode, m.move, m.goal, m.starting) == (Mode.FAULT, None, None, False)


def test_a_gait_change_retargets_a_move_to_stand_only():
    goal = np.full(8, 0.3)
    waiting = _ask(_in(Mode.LIMP), Mode.STAND)
    waiting.retarget(goal, None, SPEED)
    assert np.array_equal(waiting.goal, goal) and waiting.goal is not goal
    moving = _ask(_in(Mode.LIMP), Mode.STAND)
    moving.start_move(np.zeros(8), 0.0, SPEED, measured=True)
    moving.retarget(goal, 0.1, SPEED)
    assert np.array_equal(moving.move.goal, goal) and moving.move.t0 == 0.1
    resting = _ask(_in(Mode.STAND), Mode.REST)
    resting.retarget(goal, None, SPEED)
    assert np.array_equal(resting.goal, REST_POSE)
