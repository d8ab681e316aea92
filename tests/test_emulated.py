"""The whole hardware path (real drivers, emulated chips) walking the simulated robot; its faults."""

import numpy as np
import pytest

from tests.conftest import needs_pybullet

pytestmark = [needs_pybullet, pytest.mark.sim]


def _run(backend, gait="trot", seconds=10.5):
    from stoch_pi.run import RunOptions, run

    return run(RunOptions(backend=backend, gait=gait, seconds=seconds))


def test_emulated_walks_like_sim_through_a_non_trivial_calibration():
    from sim_backend.emulated import true_mounting

    mounting = true_mounting()
    gains = [j.us_per_rad for j in mounting.joints.values()]
    assert min(gains) < 0 < max(gains)  # mirrored servos
    assert any(abs(j.zero_us - 1500) > 50 for j in mounting.joints.values())  # offsets
    emulated, sim = _run("emulated"), _run("sim")
    assert not emulated["fell"] and emulated["faults"] == []
    assert emulated["walk_speed_mps"] == pytest.approx(sim["walk_speed_mps"], rel=0.2), (emulated, sim)


def _runtime(calibration=None, walk_s=1.5, gait="trot", safety=None, **backend_options):
    from sim_backend.emulated import EmulatedBackend
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.control.safety import Safety
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library

    backend = EmulatedBackend(calibration=calibration, **backend_options)
    rt = Runtime(backend, Controller(load_library(default_gait_library()), gait), Safety(safety))
    rt.controller.request_mode(Mode.WALK)
    rt.run(walk_s)
    return rt


def _edited_calibration(**changes):
    """The emulated robot's own calibration with some joints' fields changed: {joint: {field: value}}."""
    import dataclasses

    from stoch_pi.calibration import Calibration, load_calibration
    from stoch_pi.data import emulated_calibration

    cal = load_calibration(emulated_calibration())
    joints = {n: dataclasses.replace(j, **changes.get(n, {})) for n, j in cal.joints.items()}
    return Calibration(joints, cal.frequency_hz, cal.reference_clock_hz, source="edited")


def _outputs_off(backend) -> bool:
    return all(backend.pca.pulse_us(c) is None for c in range(16))


def test_a_wrong_calibration_is_caught_before_anything_moves():
    """The template's encoder zeros are not this robot's: the joints read angles the legs cannot have. The soft
    start has no pose to start from, so no servo is ever powered; a sensor fault says which joints."""
    from stoch_pi.control.controller import Mode
    from stoch_pi.data import shipped_dir

    rt = _runtime(shipped_dir("calibration") / "template.yaml", walk_s=0.0)
    with rt.backend:
        for _ in range(100):
            rt.tick()
            assert _outputs_off(rt.backend)
        assert [f.kind for f in rt.safety.faults] == ["sensor"] and rt.controller.mode is Mode.FAULT


def test_an_encoder_zero_off_by_half_a_turn_never_powers_up_and_walk_is_refused():
    from sim_backend.emulated import true_mounting
    from stoch_pi.control.controller import Mode
    from stoch_pi.errors import InputError

    zero = true_mounting().joints["LH_knee"].encoder_zero_count
    rt = _runtime(_edited_calibration(LH_knee={"encoder_zero_count": (zero + 512) % 1024}), walk_s=0.0)
    with rt.backend:
        for _ in range(100):
            rt.tick()
            assert _outputs_off(rt.backend)
        assert rt.safety.faults[0].kind == "sensor" and "LH_knee" in rt.safety.faults[0].detail
        with pytest.raises(InputError, match="refused: sensor: LH_knee invalid"):
            rt.request_mode(Mode.WALK)
        rt.request_mode(Mode.LIMP)  # always accepted
        rt.run(0.5)
        assert _outputs_off(rt.backend)


def test_a_servo_zero_35_deg_off_is_caught_in_the_soft_start():
    """The servo jumps toward its true pulse at power-on; the reading shows it at the next tick and the outputs
    are cut (it had walked on to a tracking fault)."""
    from stoch_pi.control.controller import Mode

    cal = _edited_calibration()
    knee = cal.joints["RF_knee"]
    rt = _runtime(_edited_calibration(RF_knee={"zero_us": knee.zero_us + knee.us_per_rad * np.radians(35)}), 3.0)
    with rt.backend:
        first = rt.safety.faults[0]  # (a limp robot may then tip over: a tilt fault after it is right too)
        assert first.kind == "calibration" and "RF_knee" in first.detail and first.t <= 0.05, first
        assert rt.controller.mode is Mode.FAULT and _outputs_off(rt.backend)


BENT = np.radians([5.0, -30.0, -5.0, 30.0, 5.0, -30.0, -5.0, 30.0])  # a limp robot's legs, folded
ENCODER_FAULTS = {  # the encoder mounted wrong (-25 deg had walked with no fault): joint, edit, start pose, by
    "LF_knee 25 deg off": ("LF_knee", {"encoder_zero_count": -71}, None, 0.05),  # at power-on: the servo's jump
    "LF_hip 25 deg off": ("LF_hip", {"encoder_zero_count": -71}, None, 0.05),
    "LF_knee 12 deg off": ("LF_knee", {"encoder_zero_count": 34}, None, 0.15),  # (under 10 deg: a jump that small)
    "LH_knee mirrored, folded": ("LH_knee", {"encoder_direction": -1}, BENT, 0.05),  # reads -30 for 30: jumps 60
    "RF_knee mirrored, folded": ("RF_knee", {"encoder_direction": -1}, BENT, 0.05),
    "RF_knee mirrored": ("RF_knee", {"encoder_direction": -1}, None, 2.5),  # reads right at the zero pose: no
    "RF_hip mirrored": ("RF_hip", {"encoder_direction": -1}, None, 2.5),  # jump; walking, it reads against
}  # fmt: skip


@pytest.mark.parametrize("case", list(ENCODER_FAULTS))
@pytest.mark.parametrize("on_stand", [False, True])
def test_an_encoder_off_or_mirrored_is_a_calibration_fault(case, on_stand):
    """A pose read wrong shows at power-on, in the soft start, as the servo's jump toward its true pulse (each
    reading is held within 10 deg of its command there): cut at the next tick. A mirrored encoder that reads right
    at the pose it starts in is found walking, as a reading that moves against its command."""
    from stoch_pi.calibration import ENCODER_COUNTS
    from stoch_pi.control.controller import Mode

    joint, edit, start, by = ENCODER_FAULTS[case]
    j = _edited_calibration().joints[joint]
    change = {"encoder_zero_count": (j.encoder_zero_count + edit.get("encoder_zero_count", 0)) % ENCODER_COUNTS,
              "encoder_direction": j.encoder_direction * edit.get("encoder_direction", 1)}  # fmt: skip
    options = {} if start is None else {"initial_q": start}
    rt = _runtime(_edited_calibration(**{joint: change}), walk_s=by + 0.5, on_stand=on_stand, **options)
    with rt.backend:
        first = rt.safety.faults[0] if rt.safety.faults else None
        assert first is not None and first.kind == "calibration" and joint in first.detail, rt.safety.faults
        assert first.t <= by and rt.controller.mode is Mode.FAULT and _outputs_off(rt.backend), first


def test_a_sound_robot_passes_the_soft_start_on_the_ground_on_the_stand_and_folded():
    from stoch_pi.control.controller import Mode

    for options in ({}, {"on_stand": True}, {"initial_q": BENT}):
        rt = _runtime(walk_s=4.0, **options)
        with rt.backend:
            assert rt.safety.faults == [] and rt.controller.mode is Mode.WALK


def test_swapped_hip_and_knee_channels_are_caught_in_the_soft_start():
    from sim_backend.emulated import true_mounting

    m = true_mounting().joints
    swapped = {"LH_hip": {"channel": m["LH_knee"].channel}, "LH_knee": {"channel": m["LH_hip"].channel}}
    rt = _runtime(_edited_calibration(**swapped), walk_s=1.0)
    with rt.backend:
        first = rt.safety.faults[0] if rt.safety.faults else None
        assert first is not None and first.kind == "calibration" and "LH_" in first.detail, rt.safety.faults
        assert _outputs_off(rt.backend)


def test_swapped_hip_and_knee_channels_are_a_wiring_fault_when_walking():
    """The LH pair, in the gallop. In most legs of every shipped gait hip and knee commands move nearly together
    (the learned trot's r ~0.85, the gallop's front legs 0.9), so a swapped pair follows either command almost
    equally well and the correlation check stays silent rather than guess (it does, for LF in the trot, the
    bound and the gallop); the gallop's hind legs move theirs apart (r = 0.14 and 0.19). So did the bound's (r = -0.39)
    until its synergy was searched: at r = -0.29 its LH swap went unreported over 10 s (its RH swap is found)."""
    from sim_backend.emulated import true_mounting
    from stoch_pi.control.controller import Mode
    from stoch_pi.control.safety import SafetyConfig

    m = true_mounting().joints
    swapped = {"LH_hip": {"channel": m["LH_knee"].channel}, "LH_knee": {"channel": m["LH_hip"].channel}}
    past_start = SafetyConfig(start_tracking_deg=45.0, offset_limit_deg=45.0)  # (these would catch it first)
    rt = _runtime(_edited_calibration(**swapped), walk_s=6.0, gait="gallop", safety=past_start)
    with rt.backend:
        first = rt.safety.faults[0] if rt.safety.faults else None
        assert first is not None and first.kind == "wiring" and "LH_" in first.detail, rt.safety.faults
        assert rt.controller.mode is Mode.FAULT and _outputs_off(rt.backend)


@pytest.mark.parametrize("bus", ["i2c write", "i2c read", "spi"])
def test_a_bus_that_fails_for_good_cuts_every_output_in_that_tick(bus):
    from stoch_pi.errors import BusError

    rt = _runtime()
    with rt.backend:
        assert not _outputs_off(rt.backend)  # walking
        if bus == "i2c write":
            rt.backend.i2c.fail_writes = 10**9
        elif bus == "i2c read":
            rt.backend.smbus.stop_answering = True
        else:
            rt.backend.spi.fail = True
        with pytest.raises(BusError, match="failed twice"):
            rt.tick()
        assert _outputs_off(rt.backend)  # over a dead I2C bus only /OE can do this: the chip's pin says so
        assert rt.safety.faults[-1].kind == "bus"


def test_a_single_i2c_failure_is_absorbed_by_the_retry():
    rt = _runtime()
    with rt.backend:
        rt.backend.i2c.fail_writes = 1
        rt.run(0.5)
        assert rt.safety.faults == [] and rt.backend.hardware.servos.write_failures == 1


def test_an_encoder_frame_storm_leads_to_rest():
    from stoch_pi.control.controller import Mode

    rt = _runtime()
    with rt.backend:
        for chip in rt.backend.chain[:3]:
            chip.corrupt_parity = True
        rt.run(0.5)
        assert [f.kind for f in rt.safety.faults] == ["sensor"]
        assert rt.controller.mode is Mode.FAULT and rt.backend.hardware.encoders.rejected["parity"] >= 15
        rt.run(2.0)
        assert np.all(np.isfinite(rt.controller.last_q))


def test_a_frozen_encoder_is_invalid_data_and_leads_to_rest():
    from stoch_pi.control.controller import Mode

    rt = _runtime()
    with rt.backend:
        chip = rt.backend.chain[2]  # RF_hip
        chip.stuck_count = chip.count
        rt.run(1.0)
        kinds = [f.kind for f in rt.safety.faults]  # judged afresh while the crouch moves it: it may fire again
        assert kinds and set(kinds) == {"sensor"} and "RF_hip" in rt.safety.faults[0].detail
        assert rt.controller.mode is Mode.FAULT


def test_an_imu_frozen_at_level_while_the_robot_is_shoved_over_is_a_fault():
    rt = _runtime()
    with rt.backend:
        rt.backend.mpu.frozen = True  # the registers keep saying "level, still"
        rt.backend.sim.push([0.0, 120.0, 0.0], duration_s=0.15)
        rt.run(1.0)
        assert rt.safety.faults and rt.safety.faults[0].kind == "sensor", rt.safety.faults
        assert "IMU" in rt.safety.faults[0].detail and rt.backend.hardware.imu.frozen > 0


def test_the_gyro_offset_is_measured_at_start_and_taken_out():
    """The emulated MPU-9150 has a zero-rate offset, as a real one does; held still, the heading must not creep."""
    from sim_backend.emulated import EmulatedBackend

    with EmulatedBackend() as backend:
        offset = np.degrees(backend.hardware.gyro_bias)
        assert offset == pytest.approx(backend.mpu.gyro_offset_dps, abs=0.05)
        rates = [np.degrees(backend.read().imu.gyro) for _ in range(100)]
    assert np.abs(np.mean(rates, axis=0)).max() < 0.05  # what the steering integrates: no offset left


def test_heading_hold_through_the_real_imu_driver_keeps_the_true_heading():
    """The steering holds the IMU's heading; with the gyro offset left in, the true heading would turn 1.3 deg/s
    (26 deg in 20 s) while the IMU's stood still. Scored on the simulator's ground truth."""
    import math

    from sim_backend.emulated import EmulatedBackend
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.control.odometry import TruthTracker
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library

    backend = EmulatedBackend()
    truth = TruthTracker(backend.sim)
    worst = []

    def observe(*_):
        truth.after_tick()
        worst.append(abs(math.degrees(truth.yaw_unwrapped)))

    rt = Runtime(backend, Controller(load_library(default_gait_library()), "trot"), observers=[observe])
    rt.controller.request_mode(Mode.WALK)
    rt.controller.request_turn(0.0)
    with backend:
        rt.run(20.0)
    assert not truth.fell and rt.safety.faults == []
    assert max(worst) < 10.0, max(worst)


def test_a_gyro_offset_that_could_not_be_measured_leaves_the_heading_unsteered(caplog):
    """A robot that moves while the offset is measured (here: a gyro noisier than a still robot's) keeps a zero
    offset, which may be 20 deg/s on an MPU-9150: held on that heading it would turn. Its samples say the heading
    is not to be steered by, so walking goes open loop (u stays 0) and nothing else changes (no fault)."""
    from sim_backend.chips.mpu9150 import MPU9150Chip
    from sim_backend.emulated import EmulatedBackend
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library

    shaky = MPU9150Chip(noise_lsb=(30.0, 300.0), gyro_offset_dps=(0.4, -0.7, 1.3))  # ~2.3 deg/s RMS
    backend = EmulatedBackend(mpu=shaky)
    assert not backend.hardware.heading_valid and "steering open loop" in caplog.text
    rt = Runtime(backend, Controller(load_library(default_gait_library()), "trot"))
    rt.controller.request_mode(Mode.WALK)
    with backend:
        rt.run(until=lambda r: r.controller.mode is Mode.WALK and not r.controller.status()["pose_move"])
        rt.run(0.5)  # walking, its heading not held
        state = backend.read()
    assert state.imu.valid and not state.imu.heading_valid
    assert rt.controller.mode is Mode.WALK and rt.safety.faults == [] and rt.controller.steering.u == 0.0
    assert rt.controller.status()["heading_feedback"] is False  # and the status says so


def test_a_bus_fault_is_the_telemetrys_last_row_with_the_outputs_off(tmp_path):
    """The last row had said the servos were on: the failing tick never reached the observers."""
    from stoch_pi.control.telemetry import Telemetry, read_telemetry
    from stoch_pi.errors import BusError

    rt = _runtime()
    tel = Telemetry(tmp_path / "run.npz", rt.controller.library.names())
    rt.observers.append(tel)
    with rt.backend:
        rt.run(0.5)
        rt.backend.i2c.fail_writes = 10**9
        with pytest.raises(BusError):
            rt.tick()
    data = read_telemetry(tel.close())
    assert data["enabled"][-2] == 1 and data["enabled"][-1] == 0
    assert data["fault_kinds"][data["fault"][-1] - 1] == "bus"


def test_a_brownout_reset_of_the_pca9685_is_found_within_0_1_s_and_a_stand_sets_it_up_again():
    """The servos pull the supply down and the PCA9685 resets (MODE1 asleep, prescale default, outputs off): the
    loop had gone on writing into the sleeping chip, caught 0.6-0.95 s later as a tracking fault, and after
    limp -> stand wrote into the still sleeping chip again."""
    from sim_backend.chips.pca9685 import MODE1, PRE_SCALE, SLEEP
    from stoch_pi.control.controller import Mode

    rt = _runtime(walk_s=2.0)
    with rt.backend:
        t_reset = rt.t
        rt.backend.pca.power_on_reset()
        rt.run(0.5)
        power = [f for f in rt.safety.faults if f.kind == "power"]
        assert len(power) == 1 and power[0].t - t_reset <= 0.1 and "PCA9685 reset" in power[0].detail
        assert not [f for f in rt.safety.faults if f.kind == "tracking"]
        assert rt.controller.mode is Mode.FAULT and _outputs_off(rt.backend)
        assert rt.backend.pca.regs[MODE1] & SLEEP  # nothing has woken it: the outputs count as off
        rt.request_mode(Mode.STAND)
        rt.run(3.0)
        assert not rt.backend.pca.regs[MODE1] & SLEEP and not _outputs_off(rt.backend)
        assert rt.backend.pca.regs[PRE_SCALE] == rt.backend.hardware.calibration.prescale
        assert rt.controller.mode is Mode.STAND and [f.kind for f in rt.safety.faults] == ["power"]
        assert rt.backend.hardware.servos.resets == 1
