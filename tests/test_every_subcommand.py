"""Every subcommand's user errors are one line: each path argument given a directory, a missing file, or (for
an output) the wrong kind of thing that exists, and each subcommand without the lab's extras. Walked from the
parsers themselves (the runtime's and each lab command's own), so a new subcommand or path flag is covered
without a new case."""

import argparse
import subprocess
import sys
from importlib import import_module
from pathlib import Path

import numpy as np
import pytest

from stoch_pi import robot
from stoch_pi.cli import build_parser, lab_commands, output_dir, output_file
from stoch_pi.data import emulated_calibration, shipped_dir
from tests.conftest import stoch_pi


def _leaves(parser, prefix=(), lab=None):
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield prefix, parser
        return
    for name, sub in subs[0].choices.items():
        if lab and name in lab:  # the runtime lists a lab command; the command parses its own arguments
            sub = import_module(lab[name][0]).parser()
        yield from _leaves(sub, (*prefix, name))


def _path_args(parser):
    return [a for a in parser._actions if a.type in (Path, output_file, output_dir)]


@pytest.fixture(scope="module")
def files(tmp_path_factory, synthetic_library):
    d = tmp_path_factory.mktemp("every")
    lib = synthetic_library.save(d / "lib.yaml")
    from sim_backend.lab.kmp.synthetic import synthetic_log

    s = synthetic_log(steps=1200, seed=2)
    np.savez(d / "log.npz", t=s.t, q=s.q, joints=np.array(robot.JOINTS))
    tel = d / "tel.npz"
    assert stoch_pi("run", "--backend", "null", "--seconds", "0.5", "--telemetry", tel).returncode == 0
    (d / "adir").mkdir()
    (d / "afile").write_text("x")
    return {"lib": lib, "log": d / "log.npz", "tel": tel, "dir": d / "adir", "file": d / "afile",
            "missing": d / "missing.yaml", "out": d}  # fmt: skip


BASE = {  # a valid call of each subcommand, from which one argument at a time is made wrong
    ("gaits", "list"): ["--library", "{lib}"],
    ("gaits", "show"): ["trot", "--library", "{lib}"],
    ("kmp", "extract"): ["{log}", "--out", "{out}/x.yaml"],
    ("kmp", "derive"): ["{lib}", "--derive-spec", "{missing}", "--out", "{out}/d.yaml"],
    ("kmp", "compare"): ["{lib}", "{lib}"],
    ("kmp", "report"): ["{lib}", "--out", "{out}/report"],
    ("kmp", "paper"): ["{lib}", "--trot", "{lib}", "--pace", "{lib}", "--bound", "{lib}", "--out", "{out}/paper"],
    ("run",): ["--backend", "null", "--seconds", "0.1"],
    ("calibrate",): ["--backend", "emulated", "--out", "{out}/cal.yaml"],  # no terminal here: refused, one line
    ("console",): ["127.0.0.1:1"],
    ("install-service",): ["--dry-run", "--root", "{out}/root"],
    ("doctor",): ["--backend", "emulated", "--calibration", str(emulated_calibration())],
    ("telemetry", "plot"): ["{tel}", "--out", "{out}/plot"],
    ("learn",): ["--out", "{out}/learned"],
    ("search-foot-path",): ["--out", "{out}/path.yaml"],
    ("log-source",): ["{missing}", "--out", "{out}/log.npz"],
    ("reshape",): ["{lib}", "--gait", "walk", "--out", "{out}/walk.yaml"],
    ("search-turning",): ["{lib}", "--out", "{out}/steered.yaml"],
    ("bench-randomised",): ["{missing}"],
    ("bench-steering",): ["tracking", "--gaits", "nosuchgait"],
    ("bench-stanford",): ["{dir}"],
    ("build-library",): ["--out-dir", "{out}/build", "--scale", "nosuchscale"],
    ("check-library",): ["--gaits", "{dir}"],
    ("emulated-calibration",): ["--write-calibration", "{out}/emulated.yaml"],
    ("bench",): ["--repeats", "1", "--jitter-seconds", "0.2"],
    ("identify",): ["{tel}", "--out", "{out}/robot.yaml"],
    ("bench-identify",): ["--robots", "1", "--out", "{out}/identify"],
    ("bench-adapt",): ["{dir}", "--out", "{out}/adapted"],
    ("adapt",): ["--robot", "{missing}", "--out", "{out}/mine.yaml", "--gaits", "nosuchgait"],
}


def _cases():
    for path, parser in _leaves(build_parser(), lab=lab_commands()):
        for action in _path_args(parser):
            flag = action.option_strings[0] if action.option_strings else None
            kinds = ["dir", "missing"] if action.type is Path else ["wrong kind"]
            for kind in kinds:
                name = f"{' '.join(path)} {flag or action.dest} {kind}"
                yield pytest.param(path, flag, action.type, kind, id=name)


def _one_line(proc):
    lines = proc.stderr.strip().splitlines()
    return "Traceback" not in proc.stderr and len([line for line in lines if "error" in line]) == 1


@pytest.mark.parametrize(("path", "flag", "kind_of_path", "kind"), list(_cases()))
def test_a_wrong_path_is_one_line(files, path, flag, kind_of_path, kind):
    base = [a.format(**files) for a in BASE[path]]
    if kind == "wrong kind":  # an output: a directory where a file goes, a file where a directory goes
        wrong = str(files["file"] if kind_of_path is output_dir else files["dir"])
    else:
        wrong = str(files["dir"] if kind == "dir" else files["missing"])
    if flag is None:  # a positional: the first one that is a path
        first = next(i for i, a in enumerate(base) if not a.startswith("-") and not (i and base[i - 1].startswith("-")))
        base[first] = wrong
    elif flag in base:
        base[base.index(flag) + 1] = wrong
    else:
        base += [flag, wrong]
    proc = stoch_pi(*path, *base)
    if path == ("doctor",) and proc.returncode == 1:  # doctor reports a bad file as its FAIL verdict line
        check = {
            "--calibration": "calibration",
            "--robot": "robot profile",
            "--config": "configuration",
            "--library": "gait library",
        }[flag]
        assert "Traceback" not in proc.stderr and f"[FAIL] {check}" in proc.stdout
        return
    assert proc.returncode == 2 and _one_line(proc), (proc.returncode, proc.stderr, proc.stdout[-500:])


BLOCK = (
    "import sys\nfor m in {mods!r}:\n    sys.modules[m] = None\nfrom stoch_pi.cli import main\nsys.exit(main({argv!r}))"
)


@pytest.mark.parametrize("path", list(BASE), ids=lambda p: " ".join(p))
def test_without_the_labs_extras_every_subcommand_is_one_line_or_works(files, path):
    argv = [*path, *(a.format(**files) for a in BASE[path])]
    code = BLOCK.format(mods=["scipy", "matplotlib", "pybullet", "gymnasium"], argv=argv)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          stdin=subprocess.DEVNULL, cwd=shipped_dir("calibration").parent)  # fmt: skip
    assert "Traceback" not in proc.stderr, proc.stderr[-2000:]
    assert proc.returncode in (0, 1, 2), proc.returncode


@pytest.mark.parametrize("argv", [["console", "127.0.0.1:7600"], ["run", "--backend", "null", "--keyboard"]])
def test_a_screen_without_a_terminal_is_one_line(argv):
    """``console </dev/null`` had ended in a _curses.error, ``run --keyboard`` in a thread's traceback."""
    from tests.conftest import stoch_pi_process

    proc = stoch_pi_process(*argv)
    assert proc.returncode == 2 and "needs a terminal" in proc.stderr and _one_line(proc), proc.stderr
