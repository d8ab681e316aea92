"""The identification routine (runtime: ``stoch-pi identify --record``) and the fit of a robot profile to it (the
lab: ``stoch-pi identify TELEMETRY --out``)."""

import json
import math

import numpy as np
import pytest

from stoch_pi import robot
from stoch_pi.identify import Excitation
from tests.conftest import needs_pybullet, needs_scipy, needs_sim_distribution, stoch_pi


def test_the_schedule_moves_one_joint_at_a_time_within_its_amplitude_and_speed():
    ex = Excitation()
    t = np.arange(0.0, ex.duration_s, 0.002)
    offsets = np.array([ex.offset(u) for u in t])
    moving = np.abs(offsets) > 1e-12
    assert moving.sum(axis=1).max() == 1  # never two joints at once
    for k, j in enumerate(ex.joints):
        a, b = ex.segment(k)
        inside = (t >= a) & (t < b)
        assert moving[inside, j].any() and not moving[~inside, j].any()
    assert np.abs(offsets).max() == pytest.approx(ex.step_rad)
    chirp = [u for u in t[: int(ex.joint_s / 0.002)] if ex.settle_s + 4 * ex.hold_s < u < ex.joint_s - ex.settle_s]
    speed = np.abs(np.diff([ex.joint_offset(u) for u in chirp])) / 0.002
    assert speed.max() <= ex.speed_share * robot.MAX_JOINT_SPEED_RAD_S * 1.01
    assert ex.offset(ex.duration_s) is None and ex.offset(-0.01) is None


def test_an_operators_command_stops_the_routine_and_the_joints_return_to_the_stand_pose():
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library
    from stoch_pi.hal.null import NullBackend
    from stoch_pi.identify import ExcitationDriver

    controller = Controller(load_library(default_gait_library()), "trot")
    driver = ExcitationDriver(Excitation(joints=(3,)), controller, 0.01)
    runtime = Runtime(NullBackend(), controller, observers=[driver])
    runtime.tick()
    runtime.request_mode(Mode.STAND)
    runtime.run(4.0)
    assert driver.t0 is not None and controller.pose_offset is not None and not driver.over
    runtime.request_mode(Mode.REST)
    runtime.run(0.05)
    assert driver.over and "stopped in rest" in driver.aborted and controller.pose_offset is None


@needs_sim_distribution
def test_the_routine_runs_through_the_runtime_on_the_emulated_stand_and_records_its_schedule(tmp_path):
    from stoch_pi.control.telemetry import read_telemetry

    out = tmp_path / "id.npz"
    proc = stoch_pi("identify", "--record", out, "--backend", "emulated", "--joints", "RF_knee")
    assert proc.returncode == 0 and "faults                 none" in proc.stdout, proc.stderr
    d = read_telemetry(out)
    notes = json.loads(str(d["notes"]))
    assert notes["routine"] == "identify" and notes["joints"] == ["RF_knee"]
    c, modes = d["q_commanded"], list(d["modes"])
    stand = d["mode"] == modes.index("stand")
    swing = np.ptp(c[stand], axis=0)
    assert math.degrees(swing[3]) == pytest.approx(24.0, abs=0.5)  # +-12 deg about the stand angle
    assert math.degrees(np.delete(swing, 3).max()) < 15.0  # the others: the soft start only
    rate = np.abs(np.diff(c, axis=0)).max() / 0.01
    assert rate <= robot.MAX_JOINT_SPEED_RAD_S * 1.001  # every command through the limiter


@needs_sim_distribution
def test_the_ground_part_squats_every_leg_along_its_radius_and_says_so(tmp_path):
    from stoch_pi.control.telemetry import read_telemetry

    out = tmp_path / "ground.npz"
    proc = stoch_pi("identify", "--record", out, "--backend", "sim", "--ground")
    assert proc.returncode == 0 and "fell                   False" in proc.stdout, proc.stderr
    d = read_telemetry(out)
    notes = json.loads(str(d["notes"]))
    assert notes["part"] == "ground" and not notes["legs_free"]
    c = d["q_commanded"][d["mode"] == list(d["modes"]).index("stand")]
    c = c[np.flatnonzero(np.all(c == np.median(c, axis=0), axis=1))[0] :]  # after the soft start
    r, alpha = robot.joints_to_polar(c[:, 0::2], c[:, 1::2])
    assert np.ptp(r, axis=0) == pytest.approx([0.03] * 4, abs=1e-3) and np.ptp(alpha, axis=0).max() < 1e-6


@pytest.mark.parametrize(
    ("args", "says"),
    [([], "give --record FILE"), (["--record", "x.npz", "--backend", "hardware"], "--legs-free"),
     (["x.npz"], "give --out PROFILE"), (["--record", "x.npz", "--backend", "sim", "--joints", "LF_elbow"],
                                          "--joints: LF_elbow"),
     (["--record", "x.npz", "--backend", "sim", "--ground", "--joints", "LF_hip"], "leave --joints out")],
)  # fmt: skip
def test_a_wrong_identify_call_is_one_line(tmp_path, monkeypatch, args, says):
    monkeypatch.chdir(tmp_path)
    proc = stoch_pi("identify", *args)
    assert proc.returncode == 2 and says in proc.stderr and "Traceback" not in proc.stderr, proc.stderr


@needs_sim_distribution
@needs_scipy
def test_the_fit_refuses_telemetry_that_is_not_the_routines(tmp_path):
    tel = tmp_path / "walk.npz"
    assert stoch_pi("run", "--backend", "null", "--seconds", "0.5", "--telemetry", tel).returncode == 0
    proc = stoch_pi("identify", tel, "--out", tmp_path / "robot.yaml")
    assert proc.returncode == 2 and "not the identification routine's telemetry" in proc.stderr
    assert not (tmp_path / "robot.yaml").exists()


@needs_pybullet
@needs_scipy
@pytest.mark.slow
def test_the_whole_chain_in_miniature_identifies_a_soft_late_offset_servo_and_adapts_the_trot_to_it(tmp_path):
    """The whole chain in miniature: one joint's short routine on the emulated robot (the real drivers) made
    to be a robot that differs from the model, then the fit, the profile written and loadable, and the trot
    adapted to it for an iteration."""
    import argparse

    from sim_backend.lab.identify_fit import fit_main
    from stoch_pi.gait_file import load_library
    from stoch_pi.identify import record_routine
    from stoch_pi.robot_profile import load_profile

    truth = tmp_path / "truth.yaml"
    truth.write_text("format: stoch-robot/1\nservo: {kp: 18.0, kd: 0.1, latency_ms: 10}\n"
                     "joints: {LF_hip: {offset_deg: 3.0}}\n")  # fmt: skip
    tel = tmp_path / "id.npz"
    args = argparse.Namespace(joints="LF_hip", backend="emulated", gait="trot", record=tel, calibration=None,
                              robot=truth, library=None, seed=0, realtime=False)  # fmt: skip
    summary = record_routine(args, Excitation(joints=(0,), hold_s=0.3, chirp_s=2.0))
    assert summary["faults"] == [] and "routine_stopped" not in summary
    assert fit_main([tel], tmp_path / "robot.yaml", tmp_path / "report") == 0
    fitted = load_profile(tmp_path / "robot.yaml")
    assert fitted.kp[0] == pytest.approx(18.0, rel=0.15) and fitted.kd[0] == pytest.approx(0.1, rel=0.15)
    assert abs(fitted.latency_s[0] - 0.010) <= 0.005
    assert abs(math.degrees(fitted.offset_rad[0]) - 3.0) <= 0.5
    assert fitted.provenance["command"].startswith("stoch-pi identify")
    assert (tmp_path / "report" / "identify.png").stat().st_size > 10_000
    mine = tmp_path / "mine.yaml"
    proc = stoch_pi("adapt", "--robot", tmp_path / "robot.yaml", "--out", mine, "--gaits", "trot", "--iterations",
                    "1", "--population", "2", "--elites", "1", "--seconds", "1", "--robots", "", "--workers", "1",
                    "--turning", "--iterations 1 --population 2 --elites 1 --seconds 2.6 --measure-seconds 2.6 "
                    "--robots= --workers 1")  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert load_library(mine)["trot"].provenance["adapted"]["robot"] == str(tmp_path / "robot.yaml")
    assert load_library(mine).provenance["adapted_from"] == "gaits/stoch.yaml"  # no machine's path in it


def test_the_benchs_robots_are_files_a_profile_loads_the_drawn_ones_within_the_issues_ranges(tmp_path):
    import yaml

    from sim_backend.lab.identify_bench import robots
    from stoch_pi.robot_profile import NOMINAL_KP, load_profile

    made = robots(12, 0)
    assert [name for name, _ in made[:6]][1:] == ["stiffness x0.5", "no-load speed x0.7", "latency 20 ms",
                                                   "offsets to 5 deg", "payload 0.6 kg"]  # fmt: skip
    for k, (_, data) in enumerate(made):
        path = tmp_path / f"robot-{k}.yaml"
        path.write_text(yaml.safe_dump({"format": "stoch-robot/1", **data}))
        profile = load_profile(path)
        assert all(0.45 * NOMINAL_KP <= kp <= 1.55 * NOMINAL_KP for kp in profile.kp)
        assert max(profile.latency_s) <= 0.020 and max(abs(math.degrees(o)) for o in profile.offset_rad) <= 5.0
        assert 0.0 <= profile.payload_kg <= 0.6
    assert robots(12, 0) == made and robots(12, 1)[6:] != made[6:]  # seeded


@needs_pybullet
@needs_scipy
@pytest.mark.slow
def test_the_payload_is_found_from_the_squat_with_the_servos_known_and_a_latency_of_none_is_not_certain(tmp_path):
    """The ground part's payload (its cost over payloads is rough: the fit must not take a noise minimum for
    it), and a servo with no latency: fitted at the bound, its stated sigma still says how well it is known."""
    import argparse

    from sim_backend.lab.identify_fit import Replay, fit_joint, fit_payload, ground_rows, spans
    from stoch_pi.control.telemetry import read_telemetry
    from stoch_pi.identify import record_routine
    from stoch_pi.robot_profile import load_profile

    truth = tmp_path / "truth.yaml"
    truth.write_text("format: stoch-robot/1\npayload_kg: 0.4\n")
    runs = {}
    for part, excitation in (("ground", None), ("stand", Excitation(joints=(0,), hold_s=0.3, chirp_s=2.0))):
        runs[part] = tmp_path / f"{part}.npz"
        args = argparse.Namespace(joints=None, backend="sim", gait="trot", record=runs[part], calibration=None,
                                  robot=truth, library=None, seed=0, realtime=False,
                                  ground=part == "ground")  # fmt: skip
        assert "routine_stopped" not in record_routine(args, excitation)
    ground = read_telemetry(runs["ground"])
    payload, sd, _ = fit_payload(ground, ground_rows(ground, "ground"), load_profile(truth))
    assert abs(payload - 0.4) <= 0.1 and abs(payload - 0.4) <= 2.0 * sd and sd < 0.3
    stand = read_telemetry(runs["stand"])
    replay = Replay(stand, spans(stand, "stand")[0])
    try:
        latency, latency_sd = fit_joint(replay)["latency"]
    finally:
        replay.close()
    assert latency <= 0.002 and 0.0 < latency_sd < 0.005
