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


def test_the_turning_synergies_move_with_the_step_so_the_candidate_holds_its_heading(tmp_path):
    lib, problem = _problem(tmp_path)
    x = problem.start().copy()
    x[1:] = 0.02
    gait, shipped = problem.candidate(x), lib["bound"]
    dS = gait.S - shipped.S
    for side in ("left", "right"):
        for new, old in zip(getattr(gait.turning, side).knots(), getattr(shipped.turning, side).knots(), strict=True):
            assert np.allclose(new.S - old.S, dS) and new.frequency_scale == old.frequency_scale
    assert gait.speed_curve is None and gait.measured is None  # the figures of the gait it was


def test_the_robots_judged_are_the_profiles_own_then_draws_about_it_calibrated_as_it_found(tmp_path):
    from sim_backend.lab.adapt import judged_robots
    from sim_backend.lab.randomised import options
    from stoch_pi.robot_profile import load_profile

    (tmp_path / "robot.yaml").write_text(SOFT_LATE + "joints: {LF_hip: {offset_deg: 4.0}}\n")
    profile = load_profile(tmp_path / "robot.yaml")
    own, drawn = judged_robots(profile, (100,))
    assert own["servo"].kp == profile.kp and own["payload_kg"] == 0.4 and own["latency_s"] == profile.latency_s
    assert own["servo_offset_rad"][0] == pytest.approx(np.radians(4.0))
    assert drawn["calibration_error_rad"] is None and options(100, profile)["calibration_error_rad"] is not None
    assert drawn["servo"].kp != profile.kp  # drawn within the default stiffness spread


def test_the_search_starts_from_the_gait_of_its_family_that_walks_best_on_this_robot(tmp_path, capsys):
    import argparse

    from sim_backend.lab.adapt import best_start

    lib, problem = _problem(tmp_path)
    args = argparse.Namespace(seconds=1.5, robots=(), span=0.1)
    gaits = [lib[n] for n in lib.names()]
    chosen, own, start = best_start(lib.kmps.P, lib["trot"], gaits, problem.around, args)
    assert chosen.gait.name in ("trot", "trot-long", "trot-high") and start.score >= own.score
    said = capsys.readouterr().out
    assert "trot: trot-long scores" in said and "trot: trot-high scores" in said and "bound" not in said
    alone, own, start = best_start(lib.kmps.P, lib["bound"], gaits, problem.around, args)
    assert alone.gait.name == "bound" and start is own  # no other gait has the bound's footfalls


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


def test_bench_adapts_marks_are_the_issues_speed_gain_fall_and_turning_marks():
    from sim_backend.lab.adapt_bench import row

    speeds = {
        ("trot", "shipped"): (0.5, False),
        ("trot", "adapted"): (0.8, False),
        ("trot", "wrong"): (0.3, True),
        ("bound", "shipped"): (0.2, False),
        ("bound", "adapted"): (0.25, False),
        ("bound", "wrong"): (0.1, False),
    }
    line, ok, n = row(3, ["trot", "bound"], speeds, (9.0, -7.0))
    # trot: >= 0.75 without a fall, and 1.3x a shipped trot under 0.6; bound 0.25 < 1.3 x 0.2; turns 10 % and 30 % off
    assert (ok, n) == (3, 5) and line.startswith("| 3 | 0.50 | 0.80 | 0.30 fell | 0.20 | 0.25 | 0.10 | +9.0 / -7.0")
    speeds["trot", "adapted"] = (0.8, True)
    assert row(3, ["trot"], speeds, None)[1:] == (1, 2)  # a fall fails the floor, not the gain


@pytest.mark.slow
def test_bench_adapt_walks_each_robots_adapted_gaits_beside_the_shipped_and_another_robots(tmp_path):
    folder = tmp_path / "identification"
    folder.mkdir()
    stiffer = SOFT_LATE.replace("kp: 12.0", "kp: 20.0")
    for k, text in enumerate((SOFT_LATE, stiffer)):
        for which in ("true", "fitted"):
            (folder / f"robot-{k}-{which}.yaml").write_text(text)
    adapt_flags = ("--iterations 1 --population 2 --elites 1 --seconds 1 --robots= --turning '--iterations 1 "
                   "--population 2 --elites 1 --seconds 2.6 --measure-seconds 2.6 --robots= --workers 1'")  # fmt: skip
    proc = stoch_pi("bench-adapt", folder, "--out", tmp_path, "--gaits", "trot", "--seconds", "2", "--workers", "1",
                    "--adapt", adapt_flags)  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    page = (tmp_path / "adaptation.md").read_text()
    rows = [line for line in page.splitlines() if line.startswith("| 0 ") or line.startswith("| 1 ")]
    assert len(rows) == 2 and all(len(r.split("|")) == 8 for r in rows)  # robot, 3 speeds, turns, marks
    assert (tmp_path / "adaptation" / "robot-0.yaml").exists() and (tmp_path / "adaptation" / "robot-1.yaml").exists()
    again = stoch_pi("bench-adapt", folder, "--out", tmp_path, "--gaits", "trot", "--seconds", "2", "--workers", "1")
    assert again.returncode == 0 and "its synergy and cadence" not in again.stdout  # resumed: walked, not searched
