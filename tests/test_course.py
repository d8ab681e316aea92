"""``stoch-pi run --course``: a square walked by commanded velocity and heading only, scored by ground truth."""

import json

import pytest

from stoch_pi.course import Leg, parse_course
from stoch_pi.errors import InputError
from tests.conftest import needs_pybullet, stoch_pi


def test_a_square_is_four_sides_and_four_left_corners():
    legs, vx = parse_course("square:2")
    assert vx is None and legs == [Leg("straight", 2.0), Leg("turn", 90.0)] * 4  # None: the gait's own speed
    assert parse_course("square:1.5:0.5")[1] == 0.5


@pytest.mark.parametrize("spec", ["circle:2", "square", "square:x", "square:0", "square:2:9", "square:nan"])
def test_a_bad_course_is_one_line_of_error(spec):
    with pytest.raises(InputError, match="--course"):
        parse_course(spec)


def _run(*args):
    return stoch_pi("run", *args)


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (("--course", "square:-1"), "--course"),
        (("--course", "square:2:1.9"), "VX must be at most"),
        (("--turn", "1000"), "--turn"),
        (("--turn", "nan"), "--turn"),
        (("--speed", "3"), "--speed"),
    ],
)
def test_a_bad_initial_command_moves_nothing_and_exits_2(args, says):
    proc = _run("--backend", "null", "--seconds", "0.1", *args, "--json")
    assert proc.returncode == 2 and says in proc.stderr and "Traceback" not in proc.stderr, proc.stderr


def test_an_initial_turn_on_a_robot_that_cannot_turn_keeps_its_heading_error_bounded():
    """The null backend's IMU never turns: the reference runs ahead at the capped rate and is held 30 deg away."""
    proc = _run("--backend", "null", "--seconds", "6", "--turn", "-50", "--json")
    summary = json.loads(proc.stdout.splitlines()[-1])
    assert proc.returncode == 0, proc.stderr
    assert summary["heading_error_deg_max"] == pytest.approx(30.0) and summary["yaw_rate_deg_s"] == 0.0


@needs_pybullet
@pytest.mark.sim
def test_the_trot_goes_round_a_2_m_square_by_velocity_and_heading_alone():
    """Four corners of 90 deg each by the IMU's heading: the robot ends up turned a full turn, give or take less
    than half a corner (18 deg over today: one draw; over 20 randomised robots the median is 9 deg). The closing
    error is dead reckoning on the speed curve: 1.13 m today, but one draw (one joint's start nudged by 1e-5 rad
    spread it over 0.02-1.32 m; a change of how vel picks a turn's cadence moved it from 0.39 m), so the bound
    is above the worst of 30 randomised robots (2.99 m): it catches a broken course, not a new draw. The figures
    are the bench's: python -m sim_backend.steering_bench course."""
    proc = _run("--backend", "sim", "--gait", "trot", "--course", "square:2", "--json")
    summary = json.loads(proc.stdout.splitlines()[-1])
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert summary["course_done"] and summary["faults"] == [] and not summary["fell"]
    assert abs(summary["yaw_drift_deg"] - 360.0) < 45.0, summary
    assert summary["course_closing_error_m"] < 3.0, summary


def test_a_course_on_a_gait_that_makes_no_headway_is_refused_before_anything_moves(tmp_path):
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait import load_library

    lib = load_library(default_gait_library())
    lib["trot"].speed_curve.speed_mps = [-0.02] * len(lib["trot"].speed_curve.speed_mps)  # held, it stalls
    path = lib.save(tmp_path / "stalls.yaml")
    proc = _run("--backend", "sim", "--gait", "trot", "--library", str(path), "--course", "square:2", "--json")
    assert proc.returncode == 2 and "trot makes no headway with its heading held" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "mode walk" not in proc.stderr
