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


@pytest.fixture(scope="session")
def synthetic_library():
    """A gait library made by the pipeline from a synthetic log: trot plus derived walk and bound."""
    from stoch_pi.kmp.derive import DeriveSpec
    from stoch_pi.kmp.extract import extract_library
    from stoch_pi.kmp.log import check_log

    s = synthetic_log(steps=4800, rate_hz=100.0, seed=11)
    log = check_log(s.t, s.q, list(robot.JOINTS), "synthetic")
    derive = [DeriveSpec.canonical(g) for g in ("walk", "bound")]
    return extract_library(log, derive=derive).library
