import importlib.util

import numpy as np
import pytest

from stoch_pi import robot
from stoch_pi.kmp.synthetic import synthetic_log

HAVE_PYBULLET = importlib.util.find_spec("pybullet") is not None
needs_pybullet = pytest.mark.skipif(not HAVE_PYBULLET, reason="pybullet not installed (the sim extra)")


@pytest.fixture
def synth():
    return synthetic_log(steps=4800, rate_hz=100.0, seed=3)


@pytest.fixture
def synth_npz(tmp_path, synth):
    path = tmp_path / "log.npz"
    np.savez(path, t=synth.t, q=synth.q, joints=np.array(robot.JOINTS))
    return path
