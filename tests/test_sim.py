"""The simulated Stoch (PyBullet DIRECT, lockstep): model, sensors, standing, walking, determinism."""

import math
import shutil

import numpy as np
import pytest

from stoch_pi.data import default_gait_library
from tests.conftest import needs_pybullet

pytestmark = [needs_pybullet, pytest.mark.sim]


@pytest.fixture
def sim():
    from sim_backend.backend import SimBackend

    with SimBackend(rate_hz=100.0) as b:
        yield b


def _hold(b, q, seconds):
    from stoch_pi.hal.base import Command

    for _ in range(round(seconds * b.rate_hz)):
        b.write(Command(q=q))


def test_the_model_matches_the_paper_table():
    import pybullet as pb

    from sim_backend.backend import SimBackend
    from stoch_pi import robot

    with SimBackend() as b:
        c, body = b.client, b.body
        mass = sum(
            pb.getDynamicsInfo(body, i, physicsClientId=c)[0]
            for i in range(-1, pb.getNumJoints(body, physicsClientId=c))
        )
        assert mass == pytest.approx(3.0, abs=1e-9)
        for name, j in zip(robot.JOINTS, b.joint_ids, strict=True):
            info = pb.getJointInfo(body, j, physicsClientId=c)
            assert info[1].decode() == name
            limit = robot.HIP_LIMIT_RAD if name.endswith("hip") else robot.KNEE_LIMIT_RAD
            assert (info[8], info[9]) == pytest.approx((-limit, limit))
            assert info[10] == pytest.approx(robot.MAX_JOINT_TORQUE_NM, abs=1e-3)
            assert info[11] == pytest.approx(robot.MAX_JOINT_SPEED_RAD_S, abs=1e-3)


def test_the_committed_urdf_is_the_generated_one():
    from sim_backend.model import URDF_PATH, urdf

    assert URDF_PATH.read_text() == urdf(), "regenerate with: stoch-pi write-urdf"


def test_urdf_joint_angles_follow_robot_py_kinematics(sim):
    """Put the joints somewhere, ask PyBullet where the foot is, compare with robot.joints_to_foot_xz."""
    import pybullet as pb

    from stoch_pi import robot

    q = np.array([0.3, -0.5, -0.2, 0.4, 0.1, 0.2, -0.35, -0.1])
    pb.resetBasePositionAndOrientation(sim.body, [0, 0, 1.0], [0, 0, 0, 1], physicsClientId=sim.client)
    for j, qj in zip(sim.joint_ids, q, strict=True):
        pb.resetJointState(sim.body, j, qj, physicsClientId=sim.client)
    hips = sim.spec.hip_positions()
    for leg, foot in zip(robot.LEGS, sim.foot_ids, strict=True):
        world = pb.getLinkState(sim.body, foot, computeForwardKinematics=1, physicsClientId=sim.client)[4]
        h, k = robot.leg_columns(leg)
        x, z = robot.joints_to_foot_xz(q[h], q[k])
        hx, hy, hz = hips[leg]
        assert world == pytest.approx((hx + x, hy, 1.0 + hz + z), abs=1e-6)


def test_it_stands_from_the_calibrated_zero(sim):
    _hold(sim, np.zeros(8), 3.0)
    gt = sim.ground_truth()
    assert gt.up_z > math.cos(math.radians(3)) and gt.position[2] > 0.18
    assert sim.feet_in_contact().all()
    assert np.degrees(np.abs(sim.true_joint_angles())).max() < 3.0  # sag under 3 deg at 3 kg


def test_sensors_report_like_the_real_parts(sim):
    import pybullet as pb

    _hold(sim, np.zeros(8), 2.0)
    state = sim.read()
    step = 2 * math.pi / 1024
    assert np.allclose(state.q / step, np.round(state.q / step))  # 10-bit encoder counts
    assert np.abs(state.q - sim.true_joint_angles()).max() <= step / 2 + 1e-12
    imu = state.imu
    w, x, y, z = imu.quaternion
    R = np.array(pb.getMatrixFromQuaternion([x, y, z, w])).reshape(3, 3)  # body -> world
    # gravity, seen from the body (the acceleration is a finite difference over one tick: a few cm/s^2 of settling)
    assert imu.accel == pytest.approx(R.T @ [0, 0, 9.80665], abs=0.2)
    assert np.abs(imu.gyro).max() < 1e-2
    assert sim.ground_truth().up_z > math.cos(math.radians(5))


def test_the_servo_never_drives_past_its_no_load_speed():
    from hypothesis import given
    from hypothesis import strategies as st

    from sim_backend.servo import ServoModel

    servo = ServoModel()

    @given(st.floats(-2, 2), st.floats(-2, 2), st.floats(-20, 20))
    def check(target, q, qd):
        tau = servo.torque([target] * 8, [q] * 8, [qd] * 8)[0]  # one model per joint: joint 0's
        assert abs(tau) <= servo.stall_torque + 1e-12
        if qd >= servo.no_load_speed:
            assert tau <= 1e-12  # no torque left to push faster forward
        if qd <= -servo.no_load_speed:
            assert tau >= -1e-12

    check()


def _walk(gait, seconds=10.0, **kw):
    from stoch_pi.run import RunOptions, run

    return run(RunOptions(backend="sim", gait=gait, seconds=seconds, **kw))


def test_the_shipped_trot_walks_forward_for_10_s():
    """Open loop it drifts (about 29 deg right in 10 s, as learned); with ``--turn 0`` it keeps its heading."""
    s = _walk("trot", seconds=10.5)
    assert not s["fell"] and s["walk_seconds"] >= 10.0 and s["faults"] == []
    assert s["walk_speed_mps"] >= 0.7, s
    held = _walk("trot", seconds=10.5, turn=0.0)
    assert not held["fell"] and held["walk_speed_mps"] >= 0.7 and abs(held["yaw_drift_deg"]) < 5.0, held


@pytest.mark.parametrize("gait", ["walk", "pace", "bound", "gallop", "trot-long", "trot-high"])
def test_every_shipped_gait_walks_10_s_without_falling(gait):
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library

    if gait not in load_library(default_gait_library()).names():
        pytest.skip(f"{gait} is not shipped (see the library's provenance)")
    s = _walk(gait, seconds=10.5)
    assert not s["fell"] and s["faults"] == [], s
    # the bound, from a separately learned gait's cycle over the trot's kMPs, is the slowest: 3.7 m (the gallop 5.2)
    assert s["distance_m"] > {"bound": 2.5}.get(gait, 3.0), s


@pytest.mark.parametrize("gait", ["trot", "walk", "pace", "bound", "gallop", "trot-long", "trot-high"])
def test_joint_tracking_stays_within_its_bound(gait):
    """Walking through the runtime: RMS tracking error under 5 deg, the worst tick under 27 deg (a touch-down;
    the safety layer's tracking fault takes 30 deg held for 0.5 s). (Measured: trot 2.5 / 11.0 deg, walk 3.4 /
    24.2, pace 2.8 / 14.7, bound 3.7 / 18.8, gallop 2.6 / 15.3, trot-long 3.1 / 20.8, trot-high 3.3 / 14.6.)"""
    from sim_backend.lab.foot_path_search import walk_gait
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library

    lib = load_library(default_gait_library())
    if gait not in lib.names():
        pytest.skip(f"{gait} is not shipped")
    g = lib[gait]
    s = walk_gait(lib.kmps.P, g.S, g.Z, g.frequency_hz, 6.0)
    assert s.rms_tracking_error_deg < 5.0 and s.max_tracking_error_deg < 27.0, s


def test_the_same_seed_gives_the_same_trajectory_twice():
    from sim_backend.backend import SimBackend
    from stoch_pi.hal.base import Command

    def trajectory(seed):
        out = []
        with SimBackend(seed=seed, encoder_noise_rad=0.002) as b:
            for k in range(150):
                s = b.read()
                b.write(Command(q=0.2 * np.sin(2 * np.pi * 2 * k / 100) * np.ones(8)))
                out.append(np.concatenate([b.ground_truth().position, s.q]))
        return np.array(out)

    a, b = trajectory(7), trajectory(7)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, trajectory(8))  # the seed drives the encoder noise


def test_a_randomised_foot_friction_reaches_the_physics():
    import dataclasses

    import pybullet as pb

    from sim_backend.backend import SimBackend
    from sim_backend.model import StochSpec

    def friction(spec):
        with SimBackend(spec=spec) as b:
            return [pb.getDynamicsInfo(b.body, f, physicsClientId=b.client)[1] for f in b.foot_ids]

    assert friction(StochSpec()) == [StochSpec.foot_friction] * 4
    assert friction(dataclasses.replace(StochSpec(), foot_friction=0.4)) == [0.4] * 4
    with pytest.raises(ValueError, match="its own URDF"):  # anything else would be silently ignored
        SimBackend(spec=dataclasses.replace(StochSpec(), body_mass_kg=3.0))


def test_a_nudged_robot_is_the_nominal_one_started_a_hair_off_its_pose():
    """``randomised.nudged``: what ``steering_bench hold`` and ``course`` draw a nominal run's spread from: the model
    itself (servos, friction, mass, calibration), only its start within 1e-5 rad, the same for the same draw."""
    import pybullet as pb

    from sim_backend.backend import SimBackend
    from sim_backend.lab.randomised import NUDGE_RAD, backend_for, nudged

    def start(b):
        with b:
            mass = pb.getDynamicsInfo(b.body, -1, physicsClientId=b.client)[0]
            model = (b.servo, b.spec, b.encoder_noise_rad, mass, b.calibration_error.tolist())
            return model, np.array([s[0] for s in pb.getJointStates(b.body, b.joint_ids, physicsClientId=b.client)])

    nominal, _ = start(SimBackend())
    model, q = start(nudged(3))
    assert model == nominal
    assert np.all(np.abs(q) <= NUDGE_RAD) and np.any(q != 0.0)
    assert np.array_equal(q, start(nudged(3))[1]) and not np.array_equal(q, start(nudged(4))[1])
    assert np.array_equal(q, start(backend_for(("nudged", 3)))[1])  # how the benches name it
    assert start(backend_for(None))[0] == nominal and start(backend_for(3))[0] != nominal


@pytest.mark.parametrize(
    "args", [["--trials", "0"], ["--trials", "2.5"], ["--nudges", "-1"], ["--seconds", "nan"], ["--gaits", "nope"]]
)
def test_the_randomised_bench_refuses_a_bad_flag_in_one_line_and_records_nothing(args, tmp_path, capsys):
    from stoch_pi.cli import main

    lib = tmp_path / "stoch.yaml"
    shutil.copy(default_gait_library(), lib)
    before = lib.read_bytes()
    code = main(["bench-randomised", str(lib), "--record", *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("stoch-pi: error: ") and lib.read_bytes() == before, err


def test_a_ground_slope_tilts_the_plane():
    import pybullet as pb

    from sim_backend.backend import SimBackend

    with SimBackend(ground_slope_rad=math.radians(5.0)) as b:
        _, orn = pb.getBasePositionAndOrientation(b.plane, physicsClientId=b.client)
        pitch = pb.getEulerFromQuaternion(orn)[1]
    assert pitch == pytest.approx(-math.radians(5.0))


def _ground_axes(b) -> np.ndarray:
    """The ground plane's axes in the world (columns: along, across, up), from its first tile."""
    import pybullet as pb

    _, orn = pb.getBasePositionAndOrientation(b.plane, physicsClientId=b.client)
    return np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)


def _ground_below(b, x: float, y: float):
    """The point (in the ground's axes) where a ray down the ground's normal at (x, y) meets a tile, or None."""
    import pybullet as pb

    R = _ground_axes(b)
    hit = pb.rayTest((R @ [x, y, 1.0]).tolist(), (R @ [x, y, -1.0]).tolist(), physicsClientId=b.client)[0]
    return R.T @ hit[3] if hit[0] in b.ground.values() else None


@pytest.mark.parametrize("slope_deg", [0.0, 5.0])
def test_the_ground_goes_on_past_the_plane_s_edge(slope_deg):
    """plane.urdf is a 200 x 200 m box: the trot reached its edge after 107 s and fell off the world. Tiles are
    laid around the robot's before it nears an edge, in the same plane; near the start there is one, as always."""
    from sim_backend.backend import SimBackend
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.control.odometry import TruthTracker
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library

    with SimBackend(ground_slope_rad=math.radians(slope_deg)) as b:
        assert len(b.ground) == 1 and _ground_below(b, 100.5, 0.0) is None  # the old world's end
        R, z = _ground_axes(b), b.ground_truth().position[2]
        b.reset_base((R @ [97.0, 0.0, 0.0] + [0.0, 0.0, z]).tolist())  # 3 m before it, standing on the ground
        truth = TruthTracker(b)
        controller = Controller(load_library(default_gait_library()), "trot")
        rt = Runtime(b, controller, observers=[lambda *_: truth.after_tick()])
        controller.request_mode(Mode.WALK)
        rt.run(6.0, until=lambda r: truth.fell)
        assert not truth.fell and (R.T @ truth.last.position)[0] > 100.3 and b.feet_in_contact().any()
        for x, y in ((100.5, 3.0), (100.5, 150.0), (299.0, -99.0), (-99.0, 0.0)):  # beside the robot: a ray hits it
            point = _ground_below(b, x, y)
            assert point is not None and np.allclose(point, [x, y, 0.0], atol=1e-6), (x, y, point)


def test_a_search_judged_on_randomised_robots_scores_by_the_mean_and_the_worst():
    """``judge`` with robots walks them as ``stoch-pi bench-randomised`` makes them, and a gait that fails one of
    them scores lower than its mean: the score is the mean of the mean and the worst."""
    from sim_backend.lab.foot_path_search import judge, score_summary, walk_gait
    from sim_backend.lab.randomised import options
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library

    lib = load_library(default_gait_library())
    trot = lib["trot"]
    args = (lib.kmps.P, trot.S, trot.Z, trot.frequency_hz, 0.5)
    scored = judge(*args, robots=(7,))
    assert scored.summary["robots"] == [7] and len(scored.summary["robots_speed_mps"]) == 1
    runs = [walk_gait(*args, payload_kg=0.0), walk_gait(*args, payload_kg=0.3), walk_gait(*args, **options(7))]
    each = [score_summary(r) for r in runs]
    assert scored.score == pytest.approx(0.5 * (np.mean(each) + min(each)))


def test_heading_wander_is_the_largest_one_second_turn_of_the_cycle_averaged_heading():
    """The stride's own yaw swing (a whole cycle) averages out; a turn of 3 deg/s for two seconds reads 3 deg;
    a trace too short for one cycle and a second reads 0."""
    from sim_backend.lab.evaluate import heading_wander_deg

    hz, f = 100.0, 2.5  # 40 ticks a cycle
    t = np.arange(1000) / hz
    swing = 10.0 * np.sin(2 * np.pi * f * t)
    turn = 3.0 * np.clip(t - 4.0, 0.0, 2.0)
    assert heading_wander_deg(swing, hz, f) == pytest.approx(0.0, abs=1e-9)
    assert heading_wander_deg(swing + turn, hz, f) == pytest.approx(3.0)
    assert heading_wander_deg((swing + turn)[:139], hz, f) == 0.0


def test_the_score_charges_heading_wander_beyond_the_free_allowance():
    from dataclasses import replace

    from sim_backend.lab.evaluate import WalkSummary
    from sim_backend.lab.foot_path_search import WANDER_FREE_DEG, score_summary

    s = WalkSummary(10.0, 5.0, 0.5, 0.0, False, None, 0.6, 0.05, 5.0, 2.0, 0.2, 100.0, WANDER_FREE_DEG + 5.0)
    assert score_summary(s) == pytest.approx(0.5)  # no weight: wander is not charged (the shipped searches)
    assert score_summary(s, 0.02) == pytest.approx(0.5 - 0.1)
    assert score_summary(replace(s, heading_wander_deg=WANDER_FREE_DEG), 0.02) == pytest.approx(0.5)
