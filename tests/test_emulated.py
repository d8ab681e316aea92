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


def _runtime():
    from sim_backend.emulated import EmulatedBackend
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait import load_library

    backend = EmulatedBackend()
    rt = Runtime(backend, Controller(load_library(default_gait_library()), "trot"))
    rt.controller.request_mode(Mode.WALK)
    rt.run(1.5)
    return rt


def test_a_wrong_calibration_is_caught_by_the_tracking_check():
    """Drivers given the wrong calibration command the wrong angles: the encoders see it, safety limps."""
    from sim_backend.emulated import EmulatedBackend
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.data import default_gait_library, shipped_dir
    from stoch_pi.gait import load_library

    backend = EmulatedBackend(calibration=shipped_dir("calibration") / "template.yaml")
    with backend:
        rt = Runtime(backend, Controller(load_library(default_gait_library()), "trot"))
        rt.controller.request_mode(Mode.WALK)
        rt.run(3.0)
    assert [f.kind for f in rt.safety.faults] == ["tracking"] and rt.controller.mode is Mode.FAULT


def test_an_i2c_write_that_fails_twice_is_a_fault_and_the_outputs_are_cut():
    from stoch_pi.errors import FaultError

    rt = _runtime()
    with rt.backend:
        rt.backend.i2c.fail_writes = 2
        with pytest.raises(FaultError, match="failed twice"):
            rt.tick()
        assert all(rt.backend.pca.pulse_us(c) is None for c in range(8))  # stop_outputs limped them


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


def test_an_imu_that_stops_answering_leads_to_rest():
    rt = _runtime()
    with rt.backend:
        rt.backend.smbus.stop_answering = True
        rt.run(0.5)
        assert [f.kind for f in rt.safety.faults] == ["sensor"] and "IMU" in rt.safety.faults[0].detail
