"""``stoch-pi adapt``: a library's gaits re-fitted over the same kMPs to the robot a profile describes."""

import numpy as np
import pytest

from tests.conftest import needs_pybullet, stoch_pi

pytestmark = needs_pybullet

SOFT_LATE = "format: stoch-robot/1\nservo: {kp: 12.0, kd: 0.1, latency_ms: 15}\npayload_kg: 0.4\n"


def _problem(tmp_path):
    from sim_backend.lab.adapt import AdaptProblem
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library
    from stoch_pi.robot_profile import load_profile

    (tmp_path / "robot.yaml").write_text(SOFT_LATE)
    lib = load_library(default_gait_library())
    return lib, AdaptProblem(lib.kmps.P, lib["bound"], load_profile(tmp_path / "robot.yaml"), 1.0)


def test_the_search_starts_from_the_gait_as_it_is_and_moves_only_s_z_and_the_cadence(tmp_path):
    lib, problem = _problem(tmp_path)
    S, Z, f = problem.decode(problem.start())
    gait = lib["bound"]
    assert np.array_equal(S, gait.S) and np.array_equal(Z, gait.Z) and f == gait.frequency_hz
    x = problem.start().copy()
    x[0], x[1:] = 1.1, 0.05
    S, Z, f = problem.decode(x)
    assert f == pytest.approx(1.1 * gait.frequency_hz) and S.shape == gait.S.shape
    fore, hind = [0, 1, 2, 3], [4, 5, 6, 7]  # the bound's fore legs fall together, and its hind legs: one step each
    assert len(problem.groups) == 2 and np.allclose((S - gait.S)[:, fore], 0.05)
    assert np.allclose((Z - gait.Z)[hind], 0.05)


def test_a_step_out_of_the_joint_limits_is_infeasible_and_never_walked(tmp_path):
    _, problem = _problem(tmp_path)
    x = problem.upper.copy()  # every entry at +span, the cadence at its fastest
    scored = problem.evaluate(x)
    assert scored.summary is None and scored.problems and ("deg" in scored.problems[0])


@pytest.mark.slow
def test_adapt_in_miniature_writes_a_library_over_the_same_kmps_that_names_the_robot_and_walks(tmp_path):
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library

    robot, out = tmp_path / "robot.yaml", tmp_path / "mine.yaml"
    robot.write_text(SOFT_LATE)
    proc = stoch_pi("adapt", "--robot", robot, "--out", out, "--gaits", "trot", "--iterations", "1", "--population",
                    "3", "--elites", "1", "--seconds", "2", "--robots", "", "--workers", "1", "--turning",
                    "--iterations 1 --population 2 --elites 1 --seconds 2.6 --measure-seconds 2.6 --robots= "
                    "--workers 1")  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    mine, shipped = load_library(out), load_library(default_gait_library())
    assert np.array_equal(mine.kmps.P, shipped.kmps.P)  # the paper's invariant
    adapted = mine["trot"].provenance["adapted"]
    assert adapted["robot"] == str(robot) and adapted["score_after"] >= adapted["score_before"]
    assert mine.provenance["command"].startswith("stoch-pi adapt") and mine.provenance["robot"] == str(robot)
    assert mine["trot"].turning is not None and mine["trot"].speed_curve is not None  # steered on that robot
    assert np.array_equal(mine["walk"].S, shipped["walk"].S)  # the gaits not asked for stay as they were
    walk = stoch_pi("run", "--backend", "sim", "--library", out, "--robot", robot, "--seconds", "2", "--json")
    assert walk.returncode == 0, walk.stderr
    doctor = stoch_pi("doctor", "--backend", "emulated", "--robot", robot, "--library", out)
    assert "only trot (adapted to it) verified on this robot; unverified: walk," in doctor.stdout


def test_adapt_refuses_an_unknown_gait_before_searching(tmp_path):
    (tmp_path / "robot.yaml").write_text(SOFT_LATE)
    proc = stoch_pi("adapt", "--robot", tmp_path / "robot.yaml", "--out", tmp_path / "o.yaml", "--gaits", "moonwalk")
    assert proc.returncode == 2 and "moonwalk" in proc.stderr and not (tmp_path / "o.yaml").exists()
