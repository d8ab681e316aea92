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


def with_test_steering(library, response=(-12.0, -5.0, 0.0, 6.0, 13.0)):
    """A copy of ``library`` whose gaits have turning synergies and a speed curve: made-up numbers for unit tests
    of the steering maths (the shipped library's come from ``sim_backend.steering``)."""
    import copy

    from stoch_pi.gait import GaitLibrary, SpeedCurve, Synergy, Turning, TurnSide

    lib = GaitLibrary(library.kmps, {}, source="<test>")
    for gait in library:
        g = copy.copy(gait)
        sides = []
        for inside in ("L", "R"):
            hips = np.array([j.startswith(inside) and j.endswith("hip") for j in robot.JOINTS])
            sides.append(
                TurnSide(Synergy(g.S * np.where(hips, 0.5, 1.0), 1.0), Synergy(g.S * np.where(hips, -1.0, 1.0), 0.9))
            )
        g.turning = Turning(*sides, [-1.0, -0.5, 0.0, 0.5, 1.0], list(response), [0.02, 0.2, 0.4, 0.2, 0.02], 10.0)
        g.speed_curve = SpeedCurve([0.5, 1.0, 1.2], [0.2, 0.4, 0.45])
        lib.add(g)
    return lib


@pytest.fixture(scope="session")
def steerable_library(synthetic_library):
    return with_test_steering(synthetic_library)
