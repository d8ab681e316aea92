"""A robot profile makes the simulated robot that robot: its servos, their latency and offsets, its payload."""

import json

import numpy as np
import pytest
import yaml

from stoch_pi.control.telemetry import read_telemetry
from tests.conftest import needs_pybullet, needs_sim_distribution, stoch_pi

pytestmark = [needs_pybullet, needs_sim_distribution]


def _profile(tmp_path, name="robot.yaml", **data):
    path = tmp_path / name
    path.write_text(yaml.safe_dump({"format": "stoch-robot/1", **data}))
    return path


def _walk(tmp_path, *flags, backend="sim"):
    tel = tmp_path / f"t{len(list(tmp_path.glob('t*.npz')))}.npz"
    proc = stoch_pi("run", "--backend", backend, "--seconds", "4", "--json", "--telemetry", tel, *flags)
    assert proc.returncode == 0, proc.stderr
    d = read_telemetry(tel)
    walking = d["enabled"].astype(bool) & (d["t"] > 1.0)
    rms = float(np.degrees(np.sqrt(np.mean((d["q"] - d["q_commanded"])[walking] ** 2))))
    return json.loads(proc.stdout.splitlines()[-1]), rms


def test_the_models_own_profile_is_the_model_to_the_bit_and_a_file_round_trips(tmp_path):
    from stoch_pi.robot_profile import RobotProfile, load_profile, save_profile

    nominal = save_profile(RobotProfile(), tmp_path / "nominal.yaml")
    assert load_profile(save_profile(load_profile(nominal), tmp_path / "again.yaml")).kp == RobotProfile().kp
    plain, _ = _walk(tmp_path)
    profiled, _ = _walk(tmp_path, "--robot", nominal)
    assert profiled["distance_m"] == plain["distance_m"] and profiled["yaw_drift_deg"] == plain["yaw_drift_deg"]


def test_soft_laggy_servos_track_worse_and_a_payload_slows_the_robot(tmp_path):
    _, nominal_rms = _walk(tmp_path)
    soft = _profile(tmp_path, "soft.yaml", servo={"kp": 15.0, "latency_ms": 20})
    _, soft_rms = _walk(tmp_path, "--robot", soft)
    assert soft_rms > 1.3 * nominal_rms, (soft_rms, nominal_rms)
    offset = _profile(tmp_path, "offset.yaml", joints={"LF_knee": {"offset_deg": 5.0}})
    from stoch_pi.robot_profile import load_profile

    assert load_profile(offset).offset_rad[1] == pytest.approx(np.radians(5.0))
    heavy = _profile(tmp_path, "heavy.yaml", payload_kg=1.5)
    summary, _ = _walk(tmp_path, "--robot", heavy, backend="emulated")  # the real drivers, the same robot
    assert not summary["fell"] and summary["backend"] == "emulated"


def test_a_profiles_offset_is_the_servos_the_encoder_reads_where_the_servo_went(tmp_path):
    """Unlike a calibration offset (the randomised robots': encoder and servo zero both off, invisible to the
    encoders), a servo offset shows in the readings: what identification measures."""
    from sim_backend.backend import SimBackend
    from stoch_pi.hal.base import Command

    offset = _profile(tmp_path, "offset.yaml", joints={"LF_knee": {"offset_deg": 5.0}})
    held = {}
    calibration_off = {"calibration_error_rad": np.radians([0, 5.0, 0, 0, 0, 0, 0, 0])}
    for name, options in (("servo", {"robot_profile": offset}), ("calibration", calibration_off)):
        sim = SimBackend(on_stand=True, encoder_counts=None, **options)
        for _ in range(100):
            sim.write(Command(q=np.zeros(8), enabled=True))
        held[name] = np.degrees(sim.read().q[1])
        sim.close()
    assert held["servo"] == pytest.approx(5.0, abs=0.3) and held["calibration"] == pytest.approx(0.0, abs=0.3)


@pytest.mark.parametrize(
    ("data", "says"),
    [({"servo": {"kp": 0}}, "servo.kp: must be"), ({"servo": {"kpp": 3}}, "did you mean 'kp'"),
     ({"joints": {"LF_hipp": {}}}, "joints.LF_hipp: unknown key"), ({"payload_kg": "nan"}, "payload_kg"),
     ({"joints": {"RH_knee": {"offset_deg": 45}}}, "joints.RH_knee.offset_deg"), ({"uncertainty": {"x": 1}}, "x"),
     ({"uncertainty": {"payload_kg": 3.5}}, "uncertainty.payload_kg: must be a number in 0..3")],
)  # fmt: skip
def test_a_bad_profile_is_one_line_naming_the_field(tmp_path, data, says):
    proc = stoch_pi("run", "--backend", "sim", "--seconds", "1", "--robot", _profile(tmp_path, **data))
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and says in lines[-1] and "robot.yaml" in lines[-1] and "Traceback" not in proc.stderr


def test_a_profile_is_refused_for_a_backend_that_simulates_nothing(tmp_path):
    proc = stoch_pi("run", "--backend", "null", "--seconds", "1", "--robot", _profile(tmp_path))
    assert proc.returncode == 2 and "--robot: a profile makes a simulated robot" in proc.stderr


def test_the_randomised_bench_walks_the_profiles_robot_and_robots_around_it(tmp_path):
    from sim_backend.lab.randomised import options
    from stoch_pi.robot_profile import load_profile

    soft = load_profile(_profile(tmp_path, "soft.yaml", servo={"kp": 15.0, "latency_ms": 20}, payload_kg=0.5))
    model, around = options(3), options(3, soft)
    assert around["servo"].kp[0] == pytest.approx(model["servo"].kp[0] / 2)  # the same draw, about the profile
    assert around["payload_kg"] == pytest.approx(model["payload_kg"] + 0.5) and around["latency_s"][0] == 0.02
    args = ["--trials", "2", "--seconds", "2", "--nominal-seconds", "2", "--nudges", "0", "--gaits", "trot",
            "--workers", "1"]  # fmt: skip
    proc = stoch_pi("bench-randomised", *args, "--robot", tmp_path / "soft.yaml")
    assert proc.returncode == 0 and proc.stdout.startswith("trot    nominal"), proc.stderr
    proc = stoch_pi("bench-randomised", *args, "--robot", tmp_path / "soft.yaml", "--record")
    assert proc.returncode == 2 and "not with --robot" in proc.stderr


def test_the_profiles_model_values_are_the_simulators():
    from sim_backend.model import StochSpec
    from sim_backend.servo import ServoModel
    from stoch_pi.robot_profile import RobotProfile

    p, servo = RobotProfile(), ServoModel()
    assert (p.kp[0], p.kd[0], p.no_load_speed[0]) == (servo.kp, servo.kd, servo.no_load_speed)
    assert p.foot_friction == StochSpec.foot_friction


def test_a_profiles_uncertainty_sets_the_widths_its_robots_are_drawn_within(tmp_path):
    from sim_backend.lab.randomised import options
    from stoch_pi.robot_profile import load_profile

    sure = load_profile(_profile(tmp_path, "sure.yaml", servo={"latency_ms": 10},
                                 uncertainty={"kp": 3.0, "latency_ms": 2.0, "payload_kg": 0.05}))  # fmt: skip
    for k in range(5):
        model, around = options(k), options(k, sure)
        quantile = (model["servo"].kp[0] / 30.0 - 0.6) / 0.8  # robot k: the same quantile of each range
        assert around["servo"].kp[0] / 30.0 == pytest.approx(0.8 + 0.4 * quantile)  # 30 +- 2 x 3
        assert all(0.006 <= v <= 0.014 for v in around["latency_s"]) and len(set(around["latency_s"])) > 1
        assert 0.0 <= around["payload_kg"] <= 0.1
        assert around["servo"].kd == model["servo"].kd  # no uncertainty given: the measured robots' range


def test_the_reshape_and_turning_searches_walk_the_profiles_robot(tmp_path):
    """Both searches walk the robot a profile describes (and the robots drawn about it), and say so."""
    heavy = _profile(tmp_path, "heavy.yaml", payload_kg=1.5, uncertainty={"payload_kg": 0.1})
    tiny = ["--iterations", "1", "--population", "2", "--elites", "1", "--seconds", "2", "--workers", "1"]
    speeds = {}
    for name, extra in (("model", []), ("heavy", ["--robot", heavy])):
        out = tmp_path / f"walk-{name}.yaml"
        proc = stoch_pi("reshape", "gaits/stoch.yaml", "--gait", "walk", *tiny, *extra, "--out", out)
        assert proc.returncode == 0, proc.stderr
        record = yaml.safe_load(out.read_text())
        speeds[name] = record["evaluation"]["speed_mps"]
        assert ("on the robot of" in record["provenance"]["method"]) == bool(extra)
    assert speeds["heavy"] < speeds["model"] - 0.02, speeds
    out = tmp_path / "steered.yaml"
    proc = stoch_pi("search-turning", "gaits/stoch.yaml", "--gaits", "trot", "--measure-only", "--measure-seconds",
                    "1", "--workers", "1", "--robot", heavy, "--out", out)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    from stoch_pi.gait_file import load_library

    turning = load_library(out)["trot"].turning
    assert turning.provenance["response"]["robot"] == f"the robot of {heavy}"


def test_a_fitted_profile_that_could_not_pin_a_servos_speed_loads_its_sigma_as_wide_as_the_fields_range(tmp_path):
    """A servo whose steps never reached its torque-speed line: the fit states a no-load sigma wider than any
    other field's, and the profile it writes loads (adapt reads it)."""
    from stoch_pi.robot_profile import load_profile

    wide = load_profile(_profile(tmp_path, "wide.yaml", uncertainty={"no_load_speed_deg_s": 1381.35, "kp": 8.4}))
    assert wide.uncertainty["no_load_speed_deg_s"] == 1381.35
