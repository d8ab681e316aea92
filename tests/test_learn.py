"""Learning: the Gymnasium environment (the paper's state, action, reward), ARS through `stoch-pi learn`."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import needs_pybullet, stoch_pi

pytestmark = [needs_pybullet, pytest.mark.sim]
gym = pytest.importorskip("gymnasium")

TINY = ["--iterations", "2", "--directions", "2", "--top", "1", "--episode-steps", "40", "--eval-every", "1",
        "--eval-seconds", "1.0", "--eval-robots", "1", "--log-steps", "300"]  # fmt: skip


def test_the_environment_passes_gymnasiums_checker():
    from gymnasium.utils.env_checker import check_env

    from sim_backend.lab.gym_env import StochEnv

    for gait, dims in (("trot", 4), ("bound", 4), ("free", 8)):
        env = StochEnv(gait, randomise=True)
        assert env.action_space.shape == (dims,) and env.observation_space.shape == (28,)
        check_env(env, skip_render_check=True)
        env.close()
    assert gym.make("StochPi/Stoch-v0").unwrapped.gait == "trot"  # registered on import


def test_a_gallop_is_the_bounds_pairs_with_each_right_leg_a_tenth_of_a_cycle_behind():
    from sim_backend.lab.learn import rollout, warm_start
    from stoch_pi import robot

    source = Path(__file__).resolve().parents[1] / "gaits" / "sources" / "trot.yaml"
    policy = warm_start("gallop", source, harmonics=3)
    assert policy.W.shape == (4, 7)  # one motion per pair, as the bound's
    cycle = policy.joint_cycle(100)  # LF RF LH RH, hip and knee each
    lagged = np.roll(cycle, 10, axis=0)  # the cycle a tenth later
    for left, right in (("LF", "RF"), ("LH", "RH")):
        (lh, lk), (rh, rk) = robot.leg_columns(left), robot.leg_columns(right)
        assert np.allclose(cycle[:, [rh, rk]], lagged[:, [lh, lk]])
        assert not np.allclose(cycle[:, [rh, rk]], cycle[:, [lh, lk]], atol=0.05)  # not simply in step
    bound = warm_start("bound", source, harmonics=3)
    assert np.array_equal(bound.W, policy.W)  # the gallop starts as the bound
    assert policy.actions(np.zeros(1)).shape == (1, 8)  # and acts in 8-D: every leg its own
    assert math.isfinite(rollout(policy, robot_seed=1, steps=20, w_energy=0.005))


def test_the_reward_is_the_papers():
    from sim_backend.lab.gym_env import reward

    assert reward(0.007, 0.3) == pytest.approx(0.1 - 0.05 * 0.3)  # below the floor: the floor, with the sign
    assert reward(-0.007, 0.0) == pytest.approx(-0.1)
    assert reward(0.25, 2.0) == pytest.approx(0.25 - 0.1)
    assert reward(0.0, 1.0) == pytest.approx(-0.05)  # no motion: no speed term either way
    assert reward(0.007, 0.3, w_energy=0.005, floor_m=0.0) == pytest.approx(0.007 - 0.0015)


def test_a_steps_energy_is_the_sum_of_torque_times_speed_over_its_substeps():
    from dataclasses import dataclass

    from sim_backend.lab.gym_env import StochEnv
    from sim_backend.servo import ServoModel

    @dataclass(frozen=True)
    class Watched(ServoModel):
        seen: list = None

        def torque(self, q_target, q, qdot):
            tau = super().torque(q_target, q, qdot)
            self.seen.append(sum(abs(t * w) for t, w in zip(tau, qdot, strict=True)))
            return tau

    env = StochEnv("trot")
    env.reset(seed=1)
    seen = []
    env.backend.servo = Watched(seen=seen)
    for a in ([0.0, 0.6, 0.0, -0.6], [0.3, -0.5, -0.3, 0.5]):
        seen.clear()
        _, r, *_, info = env.step(np.array(a, dtype=np.float32))
        assert len(seen) == env.backend.substeps
        assert info["energy_j"] == pytest.approx(sum(seen) * env.backend.dt, rel=1e-12) and info["energy_j"] > 0.0
        assert r == pytest.approx(math.copysign(max(abs(info["dx_m"]), 0.1), info["dx_m"]) - 0.05 * info["energy_j"])
    env.close()


def test_a_seed_is_one_robot_and_another_seed_another():
    from sim_backend.lab.gym_env import StochEnv

    env = StochEnv("pace", randomise=["payload", "friction", "slope"])
    a, _ = env.reset(seed=5)
    opts = dict(env.robot_options)
    b, _ = env.reset(seed=5)
    assert np.array_equal(a, b) and env.robot_options["payload_kg"] == opts["payload_kg"]
    env.reset(seed=6)
    assert env.robot_options["payload_kg"] != opts["payload_kg"]
    assert "calibration_error_rad" not in opts and "ground_slope_rad" in opts  # only what was asked for
    env.close()
    with pytest.raises(ValueError, match="unknown"):
        StochEnv(randomise=["gravity"])


def _policy(out):
    return json.loads((out / "policy.json").read_text())


def test_learn_runs_end_to_end_and_ends_as_the_paper_did(tmp_path, capsys):
    from stoch_pi.cli import main
    from stoch_pi.gait_file import load_library

    out = tmp_path / "trot"
    assert main(["learn", *TINY, "--workers", "1", "--out", str(out)]) == 0
    assert "learned trot" in capsys.readouterr().out
    policy = _policy(out)
    assert policy["gait"] == "trot" and np.array(policy["W"]).shape == (4, 7)
    assert policy["provenance"]["seed"] == 0 and policy["provenance"]["config"]["iterations"] == 2
    with np.load(out / "trot_log.npz") as log:
        assert log["q"].shape == (300, 8)
    lib = load_library(out / "library.yaml")
    assert lib.names() == ["trot"] and lib.kmps.components == 4
    assert (out / "reward.png").stat().st_size > 0
    with np.load(out / "checkpoint.npz") as z:
        assert int(z["iteration"]) == 2


def test_the_same_seed_gives_the_same_policy_for_any_worker_count_and_after_a_resume(tmp_path):
    from stoch_pi.cli import main

    one, resumed = tmp_path / "one", tmp_path / "resumed"
    assert main(["learn", *TINY, "--workers", "1", "--out", str(one)]) == 0
    short = [a if a != "2" or TINY[i - 1] != "--iterations" else "1" for i, a in enumerate(TINY)]
    assert main(["learn", *short, "--workers", "2", "--out", str(resumed)]) == 0  # 2 workers, then resumed on 1
    assert main(["learn", *TINY, "--workers", "1", "--resume", "--out", str(resumed)]) == 0
    theta = {}
    for d in (one, resumed):
        with np.load(d / "checkpoint.npz") as z:
            theta[d.name] = z["theta"]
    assert np.array_equal(theta["one"], theta["resumed"])
    assert _policy(one)["W"] == _policy(resumed)["W"]
    assert _policy(one)["provenance"]["resumed_at_iteration"] is None  # a resumed run's wall time is its own part
    assert _policy(resumed)["provenance"]["resumed_at_iteration"] == 1
    main(["learn", *TINY, "--seed", "1", "--workers", "1", "--out", str(tmp_path / "other")])
    with np.load(tmp_path / "other" / "checkpoint.npz") as z:
        assert not np.array_equal(z["theta"], theta["one"])


@pytest.mark.parametrize(
    "args, message",
    [
        (["--top", "3", "--directions", "2"], "--top must be in 1..2"),
        (["--iterations", "0"], "--iterations must be at least 1"),
        (["--eval-seconds", "nan"], "--eval-seconds must be positive"),
    ],
)
def test_bad_learning_options_are_one_line_and_start_nothing(tmp_path, capsys, args, message):
    from stoch_pi.cli import main

    out = tmp_path / "x"
    assert main(["learn", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_a_drawn_push_shoves_the_robot():
    from sim_backend.lab.gym_env import StochEnv

    def sideways(randomise):
        env = StochEnv("trot", max_steps=300, randomise=randomise, push_n=40.0)
        env.reset(seed=2)
        pushes = dict(env._pushes)
        vy = []
        for _ in range(env.max_steps):
            env.step(np.zeros(4, dtype=np.float32))
            vy.append(env.backend.ground_truth().velocity[:2])
        env.close()
        return pushes, np.array(vy)

    pushes, pushed = sideways(["pushes"])
    _, still = sideways(False)
    assert pushes and all(math.hypot(*f[:2]) == pytest.approx(40.0) for f in pushes.values())
    k = min(pushes)
    assert np.abs(pushed[k : k + 20] - still[k : k + 20]).max() > 0.05  # m/s: the push moved the body
    assert np.array_equal(pushed[:k], still[:k])  # and nothing before it differed


def test_a_finished_run_is_not_overwritten_and_a_resume_must_keep_its_settings(tmp_path):
    """learn --out over a finished run had replaced it without asking; --resume had taken changed settings
    silently (more iterations is what a resume is for, and stays allowed)."""
    from stoch_pi.cli import main

    out = tmp_path / "run"
    assert main(["learn", *TINY, "--workers", "1", "--out", str(out)]) == 0
    before = (out / "policy.json").read_text()
    assert main(["learn", *TINY, "--workers", "1", "--out", str(out)]) == 2
    assert (out / "policy.json").read_text() == before
    changed = [a if a != "40" else "50" for a in TINY]  # --episode-steps 40 -> 50
    assert main(["learn", *changed, "--workers", "1", "--resume", "--out", str(out)]) == 2
    assert (out / "policy.json").read_text() == before


def test_learns_help_gives_its_defaults_and_its_source_outside_a_checkout_is_one_line(tmp_path, monkeypatch):
    from tests.conftest import stoch_pi

    helped = " ".join(stoch_pi("learn", "--help").stdout.split())  # (argparse wraps its lines)
    assert "(default: 150)" in helped and "(default: gaits/sources/trot.yaml)" in helped
    monkeypatch.chdir(tmp_path)  # an installed stoch-pi, run anywhere but a checkout
    proc = stoch_pi("learn", *TINY, "--out", tmp_path / "run")
    assert proc.returncode == 2 and "run learn from a checkout" in proc.stderr and len(proc.stderr.splitlines()) == 1


def test_fewer_directions_than_the_default_top_need_no_top(tmp_path):
    """--directions 2 alone had failed on --top's default (more than 2): top is then all the directions."""
    from stoch_pi.cli import main

    no_top = [a for i, a in enumerate(TINY) if a != "--top" and TINY[i - 1] != "--top"]
    assert main(["learn", *no_top, "--workers", "1", "--out", str(tmp_path / "run")]) == 0


def test_ctrl_c_in_a_two_worker_learn_is_one_line_that_says_how_to_resume(tmp_path):
    """Ctrl-C reaches the whole process group: each rollout worker had printed a ForkPoolWorker traceback."""
    import os
    import signal
    import subprocess
    import sys

    long = [a if a != "2" or TINY[i - 1] != "--iterations" else "200" for i, a in enumerate(TINY)]
    cmd = [sys.executable, "-m", "stoch_pi", "learn", *long, "--workers", "2", "--out", str(tmp_path / "run")]
    # started as from a shell, Ctrl-C at its default: an ignored SIGINT is inherited across exec, and a Python
    # started with it ignored keeps ignoring it (whatever this test process was left with)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # fmt: skip
    try:
        while "1/200" not in (line := proc.stderr.readline()):  # an iteration is done: the pool is busy
            assert line, "learn never got going"
        os.killpg(proc.pid, signal.SIGINT)  # what the terminal's Ctrl-C does
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130 and "Traceback" not in err, err[-3000:]
    assert "--resume to go on" in err and (tmp_path / "run" / "checkpoint.npz").exists()


def test_learning_on_a_profiles_robot_walks_that_robot_and_a_resume_must_keep_it(tmp_path):
    """``--robot PROFILE``: the environment is that robot (and robots drawn about it): the same rollouts score
    otherwise than on the model's; a resumed run refuses another robot."""
    from sim_backend.lab.gym_env import StochEnv
    from stoch_pi.cli import main
    from stoch_pi.robot_profile import load_profile

    heavy = tmp_path / "heavy.yaml"
    heavy.write_text("format: stoch-robot/1\nservo: {kp: 15.0, latency_ms: 10}\npayload_kg: 1.0\n")
    env = StochEnv("trot", around=load_profile(heavy), randomise=False)
    env.reset(seed=0)
    assert env.backend.servo.kp[0] == 15.0 and env.backend._delays[0] == 5
    env.close()
    model, profiled = tmp_path / "model", tmp_path / "profiled"
    assert main(["learn", *TINY, "--workers", "1", "--out", str(model)]) == 0
    assert stoch_pi("learn", *TINY, "--workers", "1", "--robot", heavy, "--out", profiled).returncode == 0

    def rewards(out):
        with np.load(out / "checkpoint.npz") as z:
            return [h["reward_mean"] for h in json.loads(str(z["history"])) if "reward_mean" in h]

    assert rewards(model) != rewards(profiled)  # the same draws of directions and robots, on another robot
    assert "--robot" in _policy(profiled)["provenance"]["command"]
    (profiled / "policy.json").unlink()
    args = ["learn", *TINY, "--workers", "1", "--resume", "--out", str(profiled)]
    assert main(args) == 2  # the checkpoint was learned on the profile's robot
