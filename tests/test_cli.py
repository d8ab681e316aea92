"""The ``stoch-pi`` command line as a user runs it: exit codes, output, one-line errors."""

import json
from pathlib import Path

import numpy as np
import pytest

from stoch_pi import robot
from tests.conftest import needs_sim_distribution, stoch_pi


def run(*args, check=True):
    proc = stoch_pi(*args)
    if check and proc.returncode != 0:
        raise AssertionError(f"exit {proc.returncode}: {proc.stderr}")
    return proc


@pytest.fixture(scope="module")
def extracted(tmp_path_factory):
    from sim_backend.lab.kmp.synthetic import synthetic_log

    pytest.importorskip("scipy", reason="kmp extract needs the analysis extra")
    d = tmp_path_factory.mktemp("cli")
    s = synthetic_log(seed=5)
    np.savez(d / "log.npz", t=s.t, q=s.q, joints=np.array(robot.JOINTS))
    out = d / "lib.yaml"
    proc = run("kmp", "extract", d / "log.npz", "--components", "4", "--out", out, "--derive", "walk,pace")
    return d, out, proc


def test_extract_writes_a_library_with_provenance(extracted):
    _, out, proc = extracted
    assert "cycles" in proc.stdout and out.exists()
    shown = json.loads(run("gaits", "show", "trot", "--library", out, "--json").stdout.splitlines()[-1])
    assert shown["name"] == "trot" and shown["components"] == 4
    assert len(shown["cumulative_variance"]) == 4 and shown["cumulative_variance"][-1] > 0.999
    assert "kmp extract" in shown["library_provenance"]["command"]
    assert "numpy" in shown["library_provenance"]["versions"]


def test_gaits_list_json_is_an_array_of_named_objects(extracted):
    _, out, _ = extracted
    rows = json.loads(run("gaits", "list", "--library", out, "--json").stdout.splitlines()[-1])
    assert [r["name"] for r in rows] == ["trot", "walk", "pace"]


def test_csv_logs_extract_the_same_kmps(extracted):
    d, out, _ = extracted
    with np.load(d / "log.npz") as z:
        t, q = z["t"], z["q"]
    csv = d / "log.csv"
    np.savetxt(csv, np.column_stack([t, q]), delimiter=",", header="t," + ",".join(robot.JOINTS), comments="")
    run("kmp", "extract", csv, "--out", d / "csv.yaml")
    table = json.loads(run("kmp", "compare", out, d / "csv.yaml", "--json").stdout.splitlines()[-1])
    assert all(row["covariance"] > 0.9999 and abs(row["delay"]) < 1e-3 for row in table)


def test_compare_prints_a_table_of_cross_covariance_and_delay(extracted):
    _, out, _ = extracted
    text = run("kmp", "compare", f"{out}:trot", f"{out}:walk").stdout
    assert "cross-cov" in text and "delay" in text


def test_report_writes_the_figures(extracted, tmp_path):
    _, out, _ = extracted
    paths = run("kmp", "report", out, "--out", tmp_path).stdout.split()
    names = {p.rsplit("/", 1)[-1] for p in paths}
    assert {"kmps.png", "variance.png", "reconstruction_trot.png", "foot_paths_walk.png"} <= names
    for p in paths:
        assert Path(p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "args",
    [
        ["gaits", "list", "--library", "/nonexistent/lib.yaml"],
        ["kmp", "extract", "/nonexistent/log.npz", "--out", "x.yaml"],
        ["kmp", "extract", "log.npz"],  # --out missing
        ["gaits", "show"],
        ["no-such-command"],
    ],
)
def test_bad_input_is_one_line_on_stderr_and_exit_2(args):
    proc = run(*args, check=False)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_unknown_gait_and_a_log_of_the_wrong_shape_exit_2(extracted, tmp_path):
    _, out, _ = extracted
    proc = run("gaits", "show", "moonwalk", "--library", out, check=False)
    assert proc.returncode == 2 and "known: trot, walk, pace" in proc.stderr
    np.savez(tmp_path / "bad.npz", t=np.arange(5.0), q=np.zeros((5, 3)))
    proc = run("kmp", "extract", tmp_path / "bad.npz", "--out", tmp_path / "o.yaml", check=False)
    assert proc.returncode == 2 and "bad.npz" in proc.stderr and not (tmp_path / "o.yaml").exists()


def test_every_runtime_subcommand_has_help():
    for args in (["--help"], ["gaits", "list", "--help"], ["bench", "--help"], ["run", "--help"]):
        assert run(*args).stdout.startswith("usage: stoch-pi")


@needs_sim_distribution
def test_every_lab_command_has_help_under_its_own_name():
    from stoch_pi.cli import lab_commands

    for name in lab_commands():
        assert run(name, "--help").stdout.startswith(f"usage: stoch-pi {name}"), name


def test_extract_reads_the_footfall_phases_of_a_gait_it_has_no_name_for(extracted):
    d, _, proc = extracted
    assert "footfall phases read from the log: LF 0.00" in proc.stdout and "trot's are canonical's" in proc.stdout
    out = d / "other.yaml"
    proc = run("kmp", "extract", d / "log.npz", "--gait-name", "amble", "--out", out)
    assert "the amble's are the log's" in proc.stdout
    shown = json.loads(run("gaits", "show", "amble", "--library", out, "--json").stdout.splitlines()[-1])
    assert shown["phase_offsets"]["LF"] == 0.0 and len(set(shown["phase_offsets"].values())) > 1


def test_gaits_show_gives_every_shipped_gait_its_steering():
    for gait in ("trot", "walk", "pace", "bound", "gallop"):
        shown = json.loads(run("gaits", "show", gait, "--json").stdout.splitlines()[-1])
        turning = shown["turning"]
        assert set(turning["synergies"]) == {"left_arc", "left_spin", "right_arc", "right_spin"}
        assert turning["response"]["u"][0] == -1.0 and turning["max_yaw_rate_deg_s"] > 0
        assert len(shown["speed_curve"]["speed_mps"]) == len(shown["speed_curve"]["frequency_scale"]) >= 2
        command = turning["provenance"]["command"]  # the turning search, by its name then or now
        assert "python -m sim_backend.steering " in command or command.startswith("stoch-pi search-turning ")
    text = run("gaits", "show", "trot").stdout
    assert "capped at" in text and "S_left_spin" in text and "speed curve" in text


def test_the_small_answers_a_newcomer_asked_for(synthetic_library, tmp_path):
    """gaits list names each gait's speed and turn limits; calibrate --check of the uncalibrated template says
    so; bench ends in a verdict; `walk` from rest says it walks after the soft start."""
    from stoch_pi.bench import tick_verdict
    from stoch_pi.console.protocol import in_tick, parse
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.data import shipped_dir
    from stoch_pi.hal.null import NullBackend

    rows = json.loads(run("gaits", "list", "--json").stdout)
    trot = next(r for r in rows if r["name"] == "trot")
    assert trot["fastest_mps"] > 0.5 and trot["max_yaw_rate_deg_s"] > 5
    assert (
        "not made by stoch-pi calibrate"
        in run("calibrate", "--check", shipped_dir("calibration") / "template.yaml").stdout
    )
    assert tick_verdict(0.01, 100.0).startswith("fits the 10 ms tick") and "does not fit" in tick_verdict(0.9, 100.0)
    rt = Runtime(NullBackend(rate_hz=100.0), Controller(synthetic_library, "trot"))
    rt.request_mode(Mode.REST)
    rt.run(2.0)
    reply = in_tick(parse("walk"))(rt)
    assert reply["mode"] == "stand" and reply["then"] == "walk"
