"""A robot profile read by the runtime: whether the gaits were verified on a robot like it (no simulator needed)."""

import pytest
import yaml

from stoch_pi.doctor import FAIL, OK, WARN, robot_check
from stoch_pi.robot_profile import RobotProfile, load_profile, outside_measured


def _profile(tmp_path, **data):
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump({"format": "stoch-robot/1", **data}))
    return path


def test_the_model_and_robots_like_those_measured_are_inside():
    assert outside_measured(RobotProfile()) == []


@pytest.mark.parametrize(
    ("data", "says"),
    [({"servo": {"kp": 15.0}}, "kp x0.50"), ({"joints": {"RH_knee": {"kd": 0.3}}}, "kd x2.50"),
     ({"foot_friction": 0.2}, "foot_friction x0.25"), ({"payload_kg": 0.6}, "payload 0.6 kg"),
     ({"servo": {"latency_ms": 20}}, "latency 20 ms"), ({"servo": {"no_load_speed_deg_s": 320}}, "no-load speed 320"),
     ({"joints": {"LF_hip": {"offset_deg": -5}}}, "an offset of 5.0 deg")],
)  # fmt: skip
def test_each_way_a_robot_lies_outside_the_measured_ones_is_named(tmp_path, data, says):
    outside = outside_measured(load_profile(_profile(tmp_path, **data)))
    assert len(outside) == 1 and says in outside[0], outside


def test_doctor_says_whether_the_gaits_are_verified_on_this_robot(tmp_path):
    assert robot_check(_profile(tmp_path, payload_kg=0.3)).verdict == OK
    check = robot_check(_profile(tmp_path, payload_kg=0.6, servo={"latency_ms": 12}))
    assert check.verdict == WARN and "no gait verified on this robot; unverified: trot, walk" in check.detail
    assert "stoch-pi adapt --robot" in check.advice
    broken = robot_check(_profile(tmp_path, servo={"kp": -1}))
    assert broken.verdict == FAIL and "servo.kp" in broken.detail
