import contextlib
import importlib.util
import io
import logging
import subprocess
import sys
import traceback

import numpy as np
import pytest

from sim_backend.lab.kmp.synthetic import synthetic_log
from stoch_pi import robot
from stoch_pi.cli import lab_commands

HAVE_PYBULLET = importlib.util.find_spec("pybullet") is not None
needs_pybullet = pytest.mark.skipif(not HAVE_PYBULLET, reason="pybullet not installed (stoch-pi-sim's dependency)")
# the simulator's distribution installed: its backends and the lab's commands are registered
HAVE_SIM_DISTRIBUTION = bool(lab_commands())
needs_sim_distribution = pytest.mark.skipif(not HAVE_SIM_DISTRIBUTION, reason="stoch-pi-sim not installed (pip "
                                            "install -e ./sim_backend)")  # fmt: skip
# The lab's parts: the runtime's own tests run without them, on the robot's packages (.ci/run does so)
needs_scipy = pytest.mark.skipif(importlib.util.find_spec("scipy") is None, reason="scipy not installed (the kMP "
                                 "pipeline: stoch-pi-sim[analysis])")  # fmt: skip
needs_hatchling = pytest.mark.skipif(importlib.util.find_spec("hatchling") is None, reason="hatchling not installed")


def stoch_pi(*args) -> subprocess.CompletedProcess:
    """``stoch-pi ARGS`` as a user runs it, in this process: the same ``main``, exit code and output, without
    the ~0.4 s a new interpreter spends importing (the suite runs the command line ~100 times). An exception
    that escapes ``main`` is what a user would see as a traceback: exit 1 and the traceback on stderr. What needs
    a process of its own (signals, environment, a terminal, a missing module) uses ``stoch_pi_process``."""
    from stoch_pi.cli import main

    argv = [str(a) for a in args]
    out, err = io.StringIO(), io.StringIO()
    logger = logging.getLogger("stoch_pi")  # run's logging setup replaces these: put them back after
    saved = logger.handlers[:], logger.level, logger.propagate, sys.argv
    sys.argv = ["stoch-pi", *argv]  # what provenance records as the command
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse: usage errors and --help; sys.exit("why") prints why, exit 1
                code = exc.code if isinstance(exc.code, int) else 0 if exc.code is None else 1
                if not isinstance(exc.code, (int, type(None))):
                    print(exc.code, file=sys.stderr)
            except Exception:
                traceback.print_exc()
                code = 1
    finally:
        logger.handlers[:], logger.level, logger.propagate, sys.argv = saved
    return subprocess.CompletedProcess(["stoch-pi", *argv], code, out.getvalue(), err.getvalue())


def stoch_pi_process(*args, timeout=60, **kwargs) -> subprocess.CompletedProcess:
    """``python -m stoch_pi ARGS`` in a new process (stdin closed unless given)."""
    kwargs.setdefault("stdin", subprocess.DEVNULL)
    return subprocess.run([sys.executable, "-m", "stoch_pi", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, **kwargs)  # fmt: skip


@pytest.fixture(autouse=True)
def own_robot_lock(tmp_path_factory, monkeypatch):
    """Each test its own robot lock (robot_lock.py): tests on the emulated robot run side by side, each with
    its own emulated robot; a test of the lock shares one directory between its processes on purpose."""
    monkeypatch.setenv("STOCH_PI_LOCK_DIR", str(tmp_path_factory.mktemp("lock")))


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
    """A gait library made by the pipeline from a synthetic log: trot plus derived walk and bound, loaded from the
    shipped file (tests/fixture_library.py makes it), so no test needs scipy to have one."""
    from stoch_pi.gait_file import load_library
    from tests.fixture_library import PATH

    return load_library(PATH)


def with_test_steering(library, response=(-12.0, -5.0, 0.0, 6.0, 13.0)):
    """A copy of ``library`` whose gaits have turning synergies and a speed curve: made-up numbers for unit tests
    of the steering maths (the shipped library's come from ``stoch-pi search-turning``)."""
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


def peaked_off_the_cadence_grid(library):
    """A controller of a steerable copy of ``library`` whose trot's speed curve peaks at cadence 1.0 (0.45 m/s),
    and whose cadence range puts 1.0 between two of the cadences ``vel`` picks among: it takes a little less."""
    from stoch_pi.control.controller import Controller, ControllerConfig
    from stoch_pi.gait import SpeedCurve

    lib = with_test_steering(library)
    lib["trot"].speed_curve = SpeedCurve([0.5, 1.0, 1.2], [0.2, 0.45, 0.3])
    return Controller(lib, "trot", ControllerConfig(speed_range=(0.31, 1.5)))


@pytest.fixture(scope="session")
def steerable_library(synthetic_library):
    return with_test_steering(synthetic_library)
