"""What a person looks at after a run: the figures ``stoch-pi telemetry plot`` writes, from what the run recorded."""

import numpy as np
import pytest

from stoch_pi.control.telemetry import read_telemetry
from tests.conftest import needs_pybullet, needs_scipy, needs_sim_distribution, stoch_pi

pytestmark = [needs_scipy, needs_sim_distribution]  # matplotlib comes with scipy in the analysis extra


@needs_pybullet
def test_a_simulated_run_records_the_bodys_path_and_the_plot_draws_it(tmp_path):
    tel = tmp_path / "run.npz"
    assert stoch_pi("run", "--backend", "sim", "--seconds", "5", "--telemetry", tel).returncode == 0
    pose = read_telemetry(tel)["body_pose"]
    assert np.isfinite(pose).all() and pose[-1, 0] - pose[0, 0] > 2.0  # the trot walked on along x
    proc = stoch_pi("telemetry", "plot", tel, "--out", tmp_path / "plots", "--window", "1:2")
    assert proc.returncode == 0
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == ["joints.png", "path.png", "timeline.png",
                                                                       "timing.png"]  # fmt: skip
    proc = stoch_pi("telemetry", "plot", tel, "--out", tmp_path / "plots", "--window", "50:60")
    assert proc.returncode == 2 and "--window: 50:60 s holds no time of the run" in proc.stderr


def test_a_robots_telemetry_has_no_path_to_draw(tmp_path):
    tel = tmp_path / "run.npz"
    assert stoch_pi("run", "--backend", "null", "--seconds", "1", "--telemetry", tel).returncode == 0
    assert np.isnan(read_telemetry(tel)["body_pose"]).all()  # the robot does not know where it is
    assert stoch_pi("telemetry", "plot", tel, "--out", tmp_path / "plots").returncode == 0
    assert not (tmp_path / "plots" / "path.png").exists() and (tmp_path / "plots" / "joints.png").exists()


@pytest.mark.parametrize("text", ["2", "3:1", "a:b", "nan:2", "-1:2"])
def test_a_bad_window_is_one_line(tmp_path, text):
    proc = stoch_pi("telemetry", "plot", tmp_path / "none.npz", "--out", tmp_path / "plots", "--window", text)
    assert proc.returncode == 2 and "argument --window" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_the_joints_window_is_the_last_seconds_of_walking():
    from sim_backend.lab.telemetry_plot import joints_window

    t = np.arange(0, 20, 0.01)
    mode = np.where((t > 2) & (t < 15), 2, 1)  # walking from 2 to 15 s
    assert joints_window(t, mode, walk=2) == pytest.approx((15 - 4.0, 14.99), abs=0.011)
    assert joints_window(t, np.ones_like(mode), walk=2) == pytest.approx((20 - 4.0, 19.99), abs=0.011)
    assert joints_window(t[:100], mode[:100], walk=2) == (0.0, pytest.approx(0.99))  # never more than the run


@needs_pybullet
def test_a_recordings_frames_are_captioned(tmp_path):
    from PIL import Image

    gif = tmp_path / "run.gif"
    assert stoch_pi("run", "--backend", "sim", "--seconds", "1", "--record", gif).returncode == 0
    frame = np.asarray(Image.open(gif).convert("RGB"))
    band = frame[:16]  # a white band with dark text across the top
    assert (band > 200).all(axis=2).mean() > 0.8 and (band < 60).all(axis=2).any()
