"""``stoch-pi run --course``: a square walked by dead reckoning on velocity and heading, scored by ground truth."""

import dataclasses
import json
import math

import numpy as np
import pytest

from stoch_pi.control.controller import Controller, Mode
from stoch_pi.control.loop import Runtime
from stoch_pi.course import CourseDriver, DeadReckoning, near, parse_course
from stoch_pi.errors import InputError
from stoch_pi.hal.base import ImuSample
from stoch_pi.hal.null import NullBackend
from tests.conftest import needs_pybullet, peaked_off_the_cadence_grid, stoch_pi, with_test_steering


def test_a_square_is_four_waypoints_turning_left_back_to_the_start():
    course = parse_course("square:2")
    assert course.vx is None and course.waypoints == [(2.0, 0.0), (2.0, 2.0), (0.0, 2.0), (0.0, 0.0)]
    assert parse_course("square:1.5:0.5").vx == 0.5  # None above: the gait's own speed


def test_dead_reckoning_integrates_the_speed_along_the_heading():
    position = DeadReckoning()
    for _ in range(100):
        position.update(0.5, 0.0, 0.01)  # 0.5 m ahead
    for _ in range(100):
        position.update(0.25, math.pi / 2, 0.01)  # then 0.25 m to the left
    assert (position.x, position.y) == (pytest.approx(0.5), pytest.approx(0.25))
    bearing, distance = position.towards((0.5, 1.25))
    assert bearing == pytest.approx(math.pi / 2) and distance == pytest.approx(1.0)


def test_an_angle_is_taken_within_half_a_turn_of_another():
    assert near(-math.pi / 2, 3 * math.pi / 2 + 0.1) == pytest.approx(3 * math.pi / 2)
    assert near(0.3, 0.0) == pytest.approx(0.3) and near(0.3 + 4 * math.pi, 0.0) == pytest.approx(0.3)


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
def test_the_trot_goes_round_a_2_m_square_by_dead_reckoning():
    """Three left corners by the IMU's heading, back to the start by dead reckoning: the robot ends up turned
    three quarters, give or take half a corner, and near where it began. The closing error is 0.23 m here, but
    one draw (the nominal robot nudged by 1e-5 rad spreads it over 0.09-0.65 m, median 0.29), so the bound is
    above the worst of 30 randomised robots (1.77 m): it catches a broken course, not a new draw (timed legs,
    before the dead reckoning, closed within 1.13 m and 2.99 at worst). The figures are the bench's: python -m
    sim_backend.lab.steering_bench course."""
    proc = _run("--backend", "sim", "--gait", "trot", "--course", "square:2", "--json")
    summary = json.loads(proc.stdout.splitlines()[-1])
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert summary["course_done"] and summary["faults"] == [] and not summary["fell"]
    assert abs(summary["yaw_drift_deg"] - 270.0) < 45.0, summary
    assert summary["course_closing_error_m"] < 2.0, summary


def test_a_course_on_a_gait_that_makes_no_headway_is_refused_before_anything_moves(tmp_path):
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library

    lib = load_library(default_gait_library())
    lib["trot"].speed_curve.speed_mps = [-0.02] * len(lib["trot"].speed_curve.speed_mps)  # held, it stalls
    path = lib.save(tmp_path / "stalls.yaml")
    proc = _run("--backend", "sim", "--gait", "trot", "--library", str(path), "--course", "square:2", "--json")
    assert proc.returncode == 2 and "trot makes no headway with its heading held" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "mode walk" not in proc.stderr


class ObedientRobot(NullBackend):
    """A robot that does just what the gait's measurements say: it yaws at the turning response at the steering's
    u (times ``turn_gain``) and walks at ``expected_forward_mps`` along its heading, exactly (the plant of
    ``test_steering``, moving), plus a veer of its own."""

    def __init__(self, controller, veer_deg_s: float = 0.0, turn_gain: float = 1.0):
        super().__init__(rate_hz=100.0)
        self.controller, self.veer, self.gain = controller, veer_deg_s, turn_gain
        self.yaw, self.x, self.y = 0.0, 0.0, 0.0

    def read(self):
        state = super().read()
        state.imu = ImuSample(np.array([math.cos(self.yaw / 2), 0.0, 0.0, math.sin(self.yaw / 2)]), np.zeros(3),
                              np.array([0.0, 0.0, 9.81]))  # fmt: skip
        return state

    def write(self, command):
        super().write(command)
        c = self.controller
        turning = c.library[c.gait].turning
        rate = float(np.interp(c.steering.u, turning.response_u, turning.response_yaw_rate_deg_s))
        self.yaw += math.radians(self.gain * rate + self.veer) * self.period
        v = c.expected_forward_mps()
        self.x += v * math.cos(self.yaw) * self.period
        self.y += v * math.sin(self.yaw) * self.period


def test_a_robot_that_walks_as_measured_goes_round_the_square_and_back_to_its_start(steerable_library):
    """The course's geometry alone: each side's waypoint reached, three left corners, the start found again."""
    controller = Controller(steerable_library, "trot")
    robot = ObedientRobot(controller)
    course = CourseDriver(parse_course("square:2:0.3"), controller, 0.01)
    corners = []
    rt = Runtime(robot, controller, observers=[course, lambda *_: corners.append((course.index, robot.x, robot.y))])
    controller.request_mode(Mode.WALK)
    rt.run(400.0, until=lambda r: course.done)
    rt.run(2.0)  # the fade to stand
    assert course.done and controller.mode is Mode.STAND and controller.expected_forward_mps() == 0.0
    reached = {}
    for i, x, y in corners:  # where each side began: at the waypoint before it
        reached.setdefault(i, (x, y))
    for i, corner in ((1, (2.0, 0.0)), (2, (2.0, 2.0)), (3, (0.0, 2.0))):
        assert math.dist(reached[i], corner) < 0.1, (i, reached[i])
    assert math.hypot(robot.x, robot.y) < 0.1 and math.degrees(robot.yaw) == pytest.approx(270.0, abs=20.0)


def test_a_gait_whose_speed_peaks_at_its_own_cadence_walks_the_course_at_the_most_vel_takes(synthetic_library):
    """Without VX a side is walked at the gait's speed at cadence 1.0; ``vel`` picks among a grid of cadences
    that need not hold 1.0, so where the curve peaks there (a steered bound's did) that speed is more than
    ``vel`` takes, and the course asked for it: a traceback, not a walk."""
    controller = peaked_off_the_cadence_grid(synthetic_library)
    assert controller.fastest_mps() < controller.library["trot"].speed_curve.speed(1.0)
    course = CourseDriver(parse_course("square:2"), controller, 0.01)
    rt = Runtime(ObedientRobot(controller), controller, observers=[course])
    controller.request_mode(Mode.WALK)
    rt.run(10.0, until=lambda r: controller.velocity is not None)  # the first side begun
    assert controller.velocity == (pytest.approx(controller.fastest_mps()), 0.0) and not course.over


def test_a_course_whose_waypoint_is_not_reached_is_given_up_and_the_robot_stands():
    """The null backend's IMU never sees a turn: after the first corner the robot (by its heading) never nears
    the next waypoint; the side is given up after 10x its time at VX, plus 10 s, and the run ends."""
    proc = _run("--backend", "null", "--gait", "trot", "--course", "square:2", "--json")
    summary = json.loads(proc.stdout.splitlines()[-1])
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert summary["course_done"] is False and summary["mode_at_end"] == "limp" and summary["seconds"] < 60.0


def test_a_side_not_walked_in_time_is_given_up_and_the_robot_stands(steerable_library):
    """A robot veering left at 30 deg/s (more than its turning corrects) circles within 0.6 m of where it is:
    inside the fence, never at its waypoint; after 10x the side's time at VX, plus 10 s, it is stood."""
    controller = Controller(steerable_library, "trot")
    course = CourseDriver(parse_course("square:2:0.3"), controller, 0.01)
    rt = Runtime(ObedientRobot(controller, veer_deg_s=30.0), controller, observers=[course])
    controller.request_mode(Mode.WALK)
    rt.run(300.0, until=lambda r: course.over)
    limit = 10.0 * 2.0 / 0.3 + 10.0  # the side's 2 m at 0.3 m/s
    assert course.abandoned and course.index == 0 and limit < rt.t < limit + 5.0  # (+ the soft start)
    rt.run(2.0)
    assert controller.mode is Mode.STAND


def test_a_robot_that_wanders_off_its_fence_is_stood(synthetic_library):
    """A gait that turns only in an arc (its response peaks at u = 0.5, walking on at half speed: the bound's
    corners are 3 m arcs), on a robot that turns a fifth as hard as measured, walks wide loops (without the fence
    it gets round, from far off); once it is (dead reckoned) two sides further from the start than any waypoint,
    6.8 m for square:2, the course stands it, long before any side's time is up."""
    controller = Controller(with_test_steering(synthetic_library, response=(-3.9, -3.9, 0.0, 11.6, 2.7)), "trot")
    robot = ObedientRobot(controller, turn_gain=0.2)
    course = CourseDriver(parse_course("square:2:0.3"), controller, 0.01)
    rt = Runtime(robot, controller, observers=[course])
    controller.request_mode(Mode.WALK)
    rt.run(300.0, until=lambda r: course.over)
    reckoned = math.hypot(course.position.x, course.position.y)
    assert course.abandoned and reckoned == pytest.approx(2.0 * math.sqrt(2.0) + 4.0, abs=0.05), reckoned
    assert math.hypot(robot.x, robot.y) == pytest.approx(reckoned, abs=0.1)  # it walked as measured


@pytest.mark.parametrize("other", ["walk", "plain"])
def test_a_gait_switch_ends_the_course_standing(synthetic_library, other):
    """The course's speed and dead reckoning are its gait's: the walk may not reach it (vel would refuse it), and a
    gait without turning has no dead reckoning at all. Nothing may raise out of the observer: the loop cuts the
    outputs on any exception."""
    lib = with_test_steering(synthetic_library)  # a copy of its own: a gait is added below
    lib["walk"].speed_curve = dataclasses.replace(lib["walk"].speed_curve, speed_mps=[0.1, 0.2, 0.25])  # slower
    lib.add(dataclasses.replace(synthetic_library["walk"], name="plain"))  # no turning, no speed curve
    controller = Controller(lib, "trot")
    course = CourseDriver(parse_course("square:2"), controller, 0.01)
    rt = Runtime(NullBackend(rate_hz=100.0), controller, observers=[course])
    controller.request_mode(Mode.WALK)
    rt.run(5.0)
    controller.request_gait(other)  # as a console may
    rt.run(3.0)
    assert course.abandoned and controller.mode is Mode.STAND


def test_a_course_ends_when_walking_does(steerable_library):
    controller = Controller(steerable_library, "trot")
    course = CourseDriver(parse_course("square:2"), controller, 0.01)
    rt = Runtime(NullBackend(rate_hz=100.0), controller, observers=[course])
    controller.request_mode(Mode.WALK)
    rt.run(5.0)
    assert not course.over
    controller.request_mode(Mode.STAND)  # a console's stop
    rt.run(0.1)
    assert course.abandoned and course.over and not course.done
    rt.run(5.0)
    assert controller.mode is Mode.STAND  # and it is left standing: nothing is commanded after


def test_a_course_on_a_gait_that_cannot_turn_is_refused_before_anything_moves(tmp_path):
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library

    lib = load_library(default_gait_library())
    lib["trot"].turning.max_yaw_rate_deg_s = 0.0  # measured: it turns neither way
    path = lib.save(tmp_path / "straight.yaml")
    proc = _run("--backend", "sim", "--gait", "trot", "--library", str(path), "--course", "square:2", "--json")
    assert proc.returncode == 2 and "trot cannot turn" in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "mode walk" not in proc.stderr


@pytest.mark.slow  # ~8 s of rendering
def test_a_course_may_be_recorded_since_it_ends_by_itself(tmp_path):
    """--course ... --record had been refused for want of --seconds, though a course ends by itself."""
    gif = tmp_path / "square.gif"
    proc = stoch_pi("run", "--backend", "sim", "--course", "square:0.2", "--record", gif, "--json")
    assert proc.returncode == 0 and gif.stat().st_size > 0, proc.stderr[-2000:]
    assert "course_closing_error_m" in json.loads(proc.stdout.strip().splitlines()[-1])  # it ended by itself
