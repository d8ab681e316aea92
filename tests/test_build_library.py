"""The gait build (``stoch-pi build-library``) end to end, in miniature: every tool of the chain runs, nothing is
written outside ``--out-dir``, and the same seed builds the same library twice, once stopped and resumed."""

import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from sim_backend.lab.build_library import Ledger
from tests.conftest import needs_pybullet, needs_scipy, needs_sim_distribution

pytestmark = [needs_pybullet, needs_scipy]  # the lab
ROOT = Path(__file__).resolve().parents[1]


def _tracked_gaits() -> dict[str, str]:
    return {str(p): hashlib.sha256(p.read_bytes()).hexdigest() for p in (ROOT / "gaits").rglob("*") if p.is_file()}


def _without_run_details(path: Path, out_dir: Path) -> str:
    """The file's text less what differs between two runs by design: where they wrote, when, how long it took."""
    text = path.read_text().replace(str(out_dir), "OUT")
    return re.sub(r'^(\s*"?(?:date|\w*wall_s)"?: ).*$', r"\1-", text, flags=re.MULTILINE)


def _stopped_at(command: list[str], step: str) -> str:
    """Run a build and stop it (SIGTERM to all its processes) as it starts ``step``; its output so far."""
    proc = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)  # fmt: skip
    seen = []
    for line in proc.stdout:
        seen.append(line)
        if line.startswith("$ ") and step in line:
            os.killpg(proc.pid, signal.SIGTERM)
            break
    proc.wait(timeout=60)
    return "".join(seen)


@pytest.mark.slow  # ~46 s: the suite's default run leaves it to its own step (.ci/run runs it)
def test_a_miniature_build_runs_every_step_into_its_own_folder_and_repeats_exactly_stopped_or_not(tmp_path):
    from stoch_pi.gait_file import load_library

    before = _tracked_gaits()
    outs = [tmp_path / "a", tmp_path / "b"]
    command = [sys.executable, "-m", "stoch_pi", "build-library", "--scale", "miniature", "--seed", "0", "--out-dir"]
    pipe = {"stdout": subprocess.PIPE, "stderr": subprocess.STDOUT, "text": True}
    whole = subprocess.Popen([*command, str(outs[0])], cwd=ROOT, **pipe)  # side by side: a core each
    stopped = _stopped_at([*command, str(outs[1])], "--gait pace")
    assert "--gait pace" in stopped and (outs[1] / "build-steps.txt").exists()
    resumed = subprocess.run([*command, str(outs[1]), "--resume"], cwd=ROOT, timeout=600, **pipe)
    logs = [whole.communicate(timeout=600)[0], resumed.stdout]
    assert [whole.returncode, resumed.returncode] == [0, 0], logs[0][-2000:] + logs[1][-2000:]
    assert _tracked_gaits() == before  # the tracked library and its sources untouched
    finished = [line for line in logs[1].splitlines() if line.endswith("(finished by an earlier run)")]
    started = [line for line in stopped.splitlines() if line.startswith("$ ")]
    assert len(finished) == len(started) - 1 and "--gait walk" in finished[-1]  # every step before the pace's
    assert not any(d.joinpath("build-steps.txt").exists() for d in outs)  # a finished build leaves no ledger

    lib = load_library(outs[0] / "stoch.yaml")
    assert lib.names() == ["trot", "walk", "pace", "bound", "gallop", "trot-long", "trot-high"]
    assert lib["trot"].turning is not None and lib["trot"].speed_curve is not None  # the miniature steers the trot
    again = lib["walk"].turning.provenance  # and the walk, its right arc searched again with the others kept
    assert "--search right_arc" in again["command"] and again["kept"] == ["left_arc", "left_spin", "right_spin"]
    assert all(lib[g].measured is not None for g in lib.names())  # and measures every gait
    for step in ("search-foot-path", "learn --gait bound", "reshape ", "kmp extract",
                 "search-turning", "bench-randomised"):  # fmt: skip
        assert step in logs[0]
    assert "synergy_step:" in (outs[0] / "sources" / "bound.yaml").read_text()  # its synergy searched after its
    assert "synergy_step_max_rad" in lib["bound"].provenance  # shape, and the step carried into the gait
    walk = (outs[0] / "sources" / "walk.yaml").read_text()  # the walk's synergy searched from its shape's own file
    assert "--from-spec" in walk and "synergy_step:" in walk and (outs[0] / "sources" / "walk-shape.yaml").exists()
    assert "--own-footfalls" in (outs[0] / "sources" / "gallop.yaml").read_text()  # about its learned footfalls
    a, b = (_without_run_details(d / "stoch.yaml", d) for d in outs)
    assert a == b
    for gait in ("trot", "bound", "gallop"):
        policies = [json.loads((d / "sources" / f"learned-{gait}" / "policy.json").read_text())["W"] for d in outs]
        assert policies[0] == policies[1]


def _record_args(out: Path) -> list[str]:
    """A step that records its arguments: a real process, as the build runs every step."""
    return [sys.executable, "-c", f"import sys; open({str(out)!r}, 'a').write(' '.join(sys.argv[1:]) + '\\n')"]


def test_a_resumed_build_runs_from_its_first_unfinished_step_and_every_one_after(tmp_path):
    calls = tmp_path / "calls.txt"
    first = Ledger(tmp_path, resume=False)
    for step in ("one", "two", "three"):
        first.run(*_record_args(calls), step)
    assert len((tmp_path / "build-steps.txt").read_text().splitlines()) == 3
    calls.unlink()
    again = Ledger(tmp_path, resume=True)
    for step in ("one", "changed", "three"):  # "three" was finished, but after a step that ran again
        again.run(*_record_args(calls), step)
    assert calls.read_text().split() == ["changed", "three"]
    again.close()
    assert not (tmp_path / "build-steps.txt").exists()


def test_an_interrupted_learn_continues_from_its_checkpoint_a_finished_or_later_one_does_not(tmp_path):
    calls, learned = tmp_path / "calls.txt", tmp_path / "learned"
    learned.mkdir()
    (learned / "checkpoint.npz").write_bytes(b"")
    build = Ledger(tmp_path, resume=False)
    build.run(*_record_args(calls), "search")
    resumed = Ledger(tmp_path, resume=True)
    resumed.run(*_record_args(calls), "search")
    resumed.run(*_record_args(calls), "learn", "--out", str(learned))  # the first step it had not finished
    resumed.run(*_record_args(calls), "learn", "--out", str(learned), "--gait", "bound")  # a later one: afresh
    fresh = Ledger(tmp_path, resume=False)
    fresh.run(*_record_args(calls), "learn", "--out", str(learned))  # not resuming: afresh
    assert calls.read_text().splitlines() == [
        "search",
        f"learn --out {learned} --resume",
        f"learn --out {learned} --gait bound",
        f"learn --out {learned}",
    ]


def test_a_turning_searched_again_takes_its_own_flags_over_the_gaits_as_the_steering_tool_reads_them(monkeypatch):
    from sim_backend.lab import build_library
    from sim_backend.lab import turning_search as steering

    def parsed(gait):
        return steering.parser().parse_args(["lib.yaml", "--out", "lib.yaml", *build_library.again_flags(gait)])

    pace = parsed("pace")  # the shipped entry: its search, and the pace's own walks and robot
    assert (pace.search, pace.iterations, pace.seconds, pace.robots) == (("left_arc", "right_arc"), 16, 8.0, [100])
    monkeypatch.setitem(build_library.STEERING_AGAIN, "pace", ("--search", "right_arc", "--robots", "100,109"))
    assert parsed("pace").robots == [100, 109] and parsed("pace").seconds == 8.0  # (the gait's robot was 100)


@needs_sim_distribution
def test_the_check_finds_the_shipped_library_as_its_pipeline_makes_it_and_names_what_a_rebuild_would_change(
    tmp_path, capsys
):
    from stoch_pi.cli import main
    from stoch_pi.gait_file import load_library

    assert main(["check-library", "--gaits", str(ROOT / "gaits")]) == 0
    assert capsys.readouterr().out.count("as the pipeline makes it") == 6
    shutil.copytree(ROOT / "gaits", tmp_path / "gaits", ignore=shutil.ignore_patterns("checkpoint.npz", "*.png"))
    lib = load_library(tmp_path / "gaits" / "stoch.yaml")
    lib["pace"].S[0, 0] += 1e-3  # a synergy the extraction would not make: as if the pipeline had changed
    lib.save(tmp_path / "gaits" / "stoch.yaml")
    assert main(["check-library", "--gaits", str(tmp_path / "gaits")]) == 1
    out = capsys.readouterr().out
    assert "stoch.yaml: a rebuild would change pace: S" in out and out.count("as the pipeline makes it") == 5


def test_a_build_over_an_earlier_one_is_refused_up_front_and_a_failed_step_is_one_line(tmp_path, capsys):
    from stoch_pi.cli import main
    from stoch_pi.errors import InputError

    (tmp_path / "sources" / "learned-trot").mkdir(parents=True)
    (tmp_path / "sources" / "learned-trot" / "policy.json").write_text("{}")
    assert main(["build-library", "--out-dir", str(tmp_path), "--skip-search"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds an earlier build's learned gaits" in err[0] and "--resume" in err[0]
    assert not (tmp_path / "build-steps.txt").exists()  # refused before any step
    ledger = Ledger(tmp_path, resume=False)
    with pytest.raises(InputError, match=r"the build stopped at a failed step \(python -c .*\).*--resume"):
        ledger.run(sys.executable, "-c", "raise SystemExit(3)")


def test_a_builds_own_outputs_leave_its_commit_clean_and_a_code_change_does_not(tmp_path):
    """Provenance's commit: a build writes into gaits/ (tracked), and that is not a change to the code that made
    it; a changed code file is."""
    import subprocess

    from stoch_pi.fileio import source_commit

    def git(*args):
        subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True)

    (tmp_path / "gaits").mkdir()
    (tmp_path / "gaits" / "stoch.yaml").write_text("a\n")
    (tmp_path / "code.py").write_text("x = 1\n")
    git("init", "-q")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "start")
    (tmp_path / "gaits" / "stoch.yaml").write_text("b\n")
    clean = source_commit.__wrapped__(tmp_path)
    assert clean is not None and not clean.endswith("-dirty")
    (tmp_path / "code.py").write_text("x = 2\n")
    assert source_commit.__wrapped__(tmp_path) == clean + "-dirty"
