"""What a new user meets first: one-line errors that say what to do, help that answers, a sim that keeps time."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from stoch_pi import robot
from stoch_pi.data import emulated_calibration
from tests.conftest import needs_pybullet, needs_scipy, stoch_pi, stoch_pi_process


def _one_line(proc, *expect):
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr[-1500:]
    assert lines[-1].startswith("stoch-pi: error: ") and "stoch-pi: error: stoch-pi" not in lines[-1]
    assert all(e in lines[-1] for e in expect), lines[-1]


def test_usage_errors_name_the_program_once_and_the_choices():
    _one_line(stoch_pi("gaits"), "gaits:", "{list,show}")
    _one_line(stoch_pi("run", "--seconds", "x"), "run: argument --seconds")


@needs_pybullet
def test_calibrate_without_a_terminal_says_so_before_anything_moves():
    _one_line(stoch_pi_process("calibrate", "--backend", "emulated", "--out", "x.yaml"), "needs a terminal", "--check")


@needs_pybullet
def test_gui_without_a_display_says_what_to_do_instead():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = stoch_pi_process("run", "--backend", "sim", "--gui", "--seconds", "1", env=env)
    _one_line(proc, "needs a display", "--record")


def test_calibrate_check_takes_many_files(tmp_path):
    from stoch_pi.data import shipped_dir

    proc = stoch_pi("calibrate", "--check", shipped_dir("calibration") / "template.yaml", emulated_calibration())
    assert proc.returncode == 0 and proc.stdout.count("LF_hip") == 2, proc.stderr


def test_help_answers():
    run_help = stoch_pi("run", "--help").stdout
    for word in ("trot", "gallop", "emulated", "hardware", "--seed", "simulation seed", "real time"):
        assert word in run_help, word
    console_help = stoch_pi("console", "--help").stdout
    for word in ("w walk", "left/right yaw rate", "vel VX WZ", "status", "speed X", "0.3..1.5", '"ok": false'):
        assert word in console_help, word
    assert "positional arguments" in stoch_pi("gaits", "show", "--help").stdout
    assert "gait name" in stoch_pi("gaits", "show", "--help").stdout


def test_install_service_dry_run_prints_what_it_would_write(tmp_path):
    proc = stoch_pi("install-service", "--dry-run", "--root", tmp_path)
    assert proc.returncode == 0 and "[Service]" in proc.stdout and "backend: hardware" in proc.stdout
    assert not any(tmp_path.iterdir())  # a dry run writes nothing


@needs_pybullet
def test_a_plain_sim_run_keeps_real_time():
    cmd = [sys.executable, "-m", "stoch_pi", "run", "--backend", "sim", "--json"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        while "mode stand" not in (line := proc.stderr.readline()):
            assert line, "the run never ticked"
        time.sleep(2.0)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    summary = json.loads(out.splitlines()[-1])
    assert summary["seconds"] < 6.0, summary["seconds"]  # lockstep would be tens of seconds ahead
    assert proc.returncode in (0, 1), err  # 1 only if this shared machine made it overrun: a fault is a fault


@needs_pybullet
def test_a_recording_says_where_it_went_and_stays_out_of_the_loop_time(tmp_path, monkeypatch):
    gif = tmp_path / "run.gif"
    _one_line(stoch_pi("run", "--backend", "sim", "--record", gif), "--record needs --seconds")
    proc = stoch_pi("run", "--backend", "sim", "--record", gif, "--seconds", "1.0", "--json")
    summary = json.loads(proc.stdout.splitlines()[-1])
    assert proc.returncode == 0 and gif.exists() and f"recording written to {gif.resolve()}" in proc.stderr
    assert summary["ticks"] >= 100

    # rendering is not the loop's own time: on a loop clock that only the renderer moves (30 ms a frame), every
    # compute sample is exactly 0; drawn inside the timed part, the frame ticks would measure 30 ms
    from types import SimpleNamespace

    from sim_backend.backend import SimBackend
    from stoch_pi.control import loop
    from stoch_pi.control.controller import Controller
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library

    elapsed = [0.0]

    def frame():
        elapsed[0] += 0.03

    monkeypatch.setattr(loop, "time", SimpleNamespace(perf_counter=lambda: elapsed[0], monotonic=time.monotonic))
    with SimBackend(rate_hz=100.0, record=tmp_path / "slow.gif") as backend:
        backend._recorder.tick = frame
        rt = loop.Runtime(backend, Controller(load_library(default_gait_library()), "trot"))
        rt.run(0.6)
        compute = rt.clock.stats.snapshot().compute
    assert elapsed[0] > 1.0 and compute.size == 60 and compute.max() == 0.0


@pytest.mark.parametrize("text", ["speed_mps", "walk_speed_mps", "distance_m", "pose_move", "auth TOKEN"])
def test_the_readme_documents_the_names_scripts_read(text):
    from pathlib import Path

    readme = Path(__file__).resolve().parents[1] / "README.md"
    assert text in readme.read_text()


def test_the_bench_times_the_whole_tick_and_says_what_it_timed():
    from stoch_pi.bench import bench_gait_eval, bench_tick

    figures = bench_tick(None, repeats=1, ticks=600)
    assert set(figures) == {"tick_us_p50", "tick_us_p99", "tick_walking_us_p50", "tick_blending_us_p50",
                            "tick_no_steering_us_p50", "tick_steering_cost_us_p50", "tick_blend_fraction",
                            "tick_walking_steering_cost_us_p50", "tick_blending_steering_cost_us_p50",
                            "tick_parts_us_p50"}  # fmt: skip
    assert 0.35 <= figures["tick_blend_fraction"] <= 0.65  # "half of the ticks inside a blend", measured
    assert figures["tick_us_p50"] > figures["tick_parts_us_p50"] > 0  # the whole tick costs more than a part
    assert figures["tick_blending_us_p50"] > figures["tick_walking_us_p50"] > 0  # two gaits cost more than one
    gait_figures = bench_gait_eval(None, repeats=1)
    assert gait_figures["gait_pose_us"] > 0
    assert all(gait_figures[f"vel_{k}_command_us"] > 0 for k in ("first", "new", "repeated"))  # a console vel, timed


@needs_pybullet
@needs_scipy
def test_the_shipped_trots_own_telemetry_extracts(tmp_path):
    """The paper's workflow on a user's own run: 30 s of the shipped trot's telemetry, then kmp extract. Its
    measured angles overshoot (the cycle needs ~468 deg/s of the servos' 461): it had been refused; now the gait
    is kept at the frequency where it fits, and the note says so. --angles commanded takes what was sent."""
    from stoch_pi.gait_file import load_library

    tel = tmp_path / "trot30.npz"
    assert stoch_pi("run", "--backend", "sim", "--gait", "trot", "--seconds", "30", "--telemetry", tel).returncode == 0
    measured = stoch_pi("kmp", "extract", tel, "--out", tmp_path / "measured.yaml")
    assert measured.returncode == 0, measured.stderr
    assert "note: the logged trot at" in measured.stdout and "kept at" in measured.stdout
    lib = load_library(tmp_path / "measured.yaml")
    assert lib["trot"].peak_speed() <= robot.MAX_JOINT_SPEED_RAD_S
    assert "frequency_lowered_to_fit_servo_speed" in lib["trot"].provenance
    commanded = stoch_pi("kmp", "extract", tel, "--angles", "commanded", "--out", tmp_path / "commanded.yaml")
    assert commanded.returncode == 0 and "note:" not in commanded.stdout, commanded.stdout + commanded.stderr


@needs_scipy
def test_commanded_angles_of_a_log_that_has_none_is_one_line(tmp_path, synth_npz):
    for log in (synth_npz, tmp_path):
        proc = stoch_pi("kmp", "extract", log, "--angles", "commanded", "--out", tmp_path / "lib.yaml")
        assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "is a directory" in proc.stderr


def test_a_refused_run_prints_its_error_alone_and_the_summary_reads_plainly():
    """`run --backend hardware` off a Pi had printed a ~1,400-character settings dump before its error; the
    human summary had shown np.float64(10000.0) and internal keys."""
    refused = stoch_pi("run", "--backend", "hardware", "--calibration", emulated_calibration(), "--seconds", "1")
    assert refused.returncode == 2 and len(refused.stderr.strip().splitlines()) == 1, refused.stderr
    ran = stoch_pi("run", "--backend", "null", "--seconds", "0.2")
    assert ran.returncode == 0 and "np.float64" not in ran.stdout and "first_tick_monotonic" not in ran.stdout
    assert "period_us_p50 10000" in ran.stdout and "starting on the null backend" in ran.stderr


def test_every_relative_link_in_the_readme_and_docs_resolves():
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    dangling = []
    for page in [root / "README.md", *sorted((root / "docs").rglob("*.md"))]:
        text = page.read_text(encoding="utf-8")
        for target in re.findall(r"\]\(([^)#\s]+)", text) + re.findall(r'src="([^"]+)"', text):
            if "://" not in target and not (page.parent / target).exists():
                dangling.append(f"{page.relative_to(root)}: {target}")
    assert not dangling
