"""Bad input of every kind: one line on stderr, exit 2, no traceback, fast, small, and nothing moves.

First the cases an attack on the runtime found, one by one; then a seeded fuzz that feeds mutated versions of
every shipped file type (gait library, calibration, run configuration, console token) to the loaders.
"""

import math
import random
import resource
import time
from pathlib import Path

import pytest
import yaml

from stoch_pi.calibration import load_calibration
from stoch_pi.config import load_config
from stoch_pi.console.tcp import read_token
from stoch_pi.data import default_gait_library, shipped_dir
from stoch_pi.errors import InputError
from stoch_pi.fileio import dump_yaml
from stoch_pi.gait_file import load_library
from stoch_pi.install import CONFIG
from tests.conftest import stoch_pi

LIBRARY = default_gait_library().read_text()
CALIBRATION = (shipped_dir("calibration") / "emulated.yaml").read_text()
TOKEN = "0123456789abcdef-token"


def _one_line_exit_2(proc, *expect):
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    assert len(lines) == 1 and lines[0].startswith("stoch-pi: error: "), lines
    for text in expect:
        assert text in lines[0], lines[0]


def _write(tmp_path, name, text_or_bytes):
    path = tmp_path / name
    if isinstance(text_or_bytes, bytes):
        path.write_bytes(text_or_bytes)
    else:
        path.write_text(text_or_bytes)
    return path


# -------------------------------------------------------------------------------------- the found cases

NOT_UTF8 = b"\xff\xfe not utf-8 \x80\n"


def test_non_utf8_files_are_one_line_each(tmp_path):
    bad = _write(tmp_path, "bad.yaml", NOT_UTF8)
    _one_line_exit_2(stoch_pi("gaits", "list", "--library", bad), "not UTF-8")
    _one_line_exit_2(stoch_pi("calibrate", "--check", bad), "not UTF-8")
    _one_line_exit_2(stoch_pi("run", "--backend", "null", "--config", bad), "not UTF-8")
    token = _write(tmp_path, "token", NOT_UTF8)
    token.chmod(0o600)
    _one_line_exit_2(stoch_pi("run", "--backend", "null", "--listen", "0.0.0.0:7699", "--token-file", token), "UTF-8")


@pytest.mark.parametrize("key", ["1", "null", "[LF]"])
def test_phase_offsets_with_a_non_leg_key(tmp_path, key):
    lib = _write(
        tmp_path,
        "lib.yaml",
        LIBRARY.replace("phase_offsets:\n      LF:", f"phase_offsets:\n      {key}: 0.0\n      LF:", 1),
    )
    _one_line_exit_2(stoch_pi("gaits", "show", "trot", "--library", lib), "phase_offsets")


@pytest.mark.parametrize(
    ("config", "field"),
    [
        ("controller: {blend_cycles: 0}", "controller.blend_cycles"),
        ("controller: {soft_start_speed_deg_s: 0}", "controller.soft_start_speed_deg_s"),
        ("safety: {tilt_limit_deg: 180}", "safety.tilt_limit_deg"),
        ("safety: {tilt_limit_deg: 4000}", "safety.tilt_limit_deg"),
        ("safety: {tracking_limit_deg: 1.0e9}", "safety.tracking_limit_deg"),
        ("safety: {overrun_limit: 1000000000}", "safety.overrun_limit"),
        ("safety: {tracking_window_s: -1}", "safety.tracking_window_s"),
        ("safety: {stale_ticks: 0}", "safety.stale_ticks"),
        ("safety: {stale_ticks: .nan}", "safety.stale_ticks"),
        ("rate_hz: .nan", "rate_hz"),
        ("mode: dance", "mode"),
        ("controller: {hold_heading: 1}", "controller.hold_heading"),
        ("safety: {}\nsafety: {}", "duplicate key 'safety'"),
    ],
)
def test_config_ranges_and_choices(tmp_path, config, field):
    path = _write(tmp_path, "c.yaml", config + "\n")
    _one_line_exit_2(stoch_pi("run", "--backend", "null", "--seconds", "1", "--config", path), field)


def test_the_configuration_can_turn_heading_hold_off(tmp_path):
    path = _write(tmp_path, "c.yaml", "controller: {hold_heading: false, heading_gain: 2.0}\n")
    steering = load_config(path).controller.steering
    assert steering.hold_heading is False and steering.heading_gain == 2.0


@pytest.mark.parametrize(
    ("flag", "value"), [("--seconds", "nan"), ("--seconds", "inf"), ("--deadman", "nan"), ("--rate", "-inf")]
)
def test_flags_go_through_the_same_ranges(flag, value):
    _one_line_exit_2(stoch_pi("run", "--backend", "null", flag, value), flag)


def _bomb(levels=9, width=9):
    lines = ["a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    return lines, f"*a{levels - 1}"


def test_an_alias_bomb_is_refused_fast_and_small(tmp_path):
    defs, top = _bomb()
    lib = LIBRARY.replace("description: ", f"description: {top}\n    x_desc: ", 1)
    lib = "\n".join(defs) + "\n" + lib
    cal = "\n".join(defs) + "\n" + CALIBRATION.replace("channel: 0", f"channel: {top}", 1)
    for cmd, path in ((("gaits", "show", "trot", "--library"), _write(tmp_path, "lib.yaml", lib)),
                      (("calibrate", "--check"), _write(tmp_path, "cal.yaml", cal))):  # fmt: skip
        t0 = time.monotonic()
        _one_line_exit_2(stoch_pi(*cmd, path), "aliases")
        assert time.monotonic() - t0 < 2.0 + 1.5  # + slack for a busy machine


def test_huge_and_special_files_are_refused_before_reading(tmp_path):
    huge = tmp_path / "huge.yaml"
    with open(huge, "wb") as f:
        f.truncate(200 << 20)  # 200 MB (sparse)
    _one_line_exit_2(stoch_pi("gaits", "list", "--library", huge), "at most")
    _one_line_exit_2(stoch_pi("gaits", "list", "--library", "/dev/zero"), "not a regular file")


def test_a_synergy_that_overflows_to_nan_is_refused(tmp_path):
    i = LIBRARY.index("  P:\n") + len("  P:\n")
    j = LIBRARY.index("\n", i)
    lib = _write(tmp_path, "lib.yaml", LIBRARY[:i] + "  - [1.0e+308, 1.0e+308, 1.0e+308, 1.0e+308]" + LIBRARY[j:])
    _one_line_exit_2(stoch_pi("run", "--backend", "null", "--seconds", "1", "--library", lib), "overflows")


# ------------------------------------------------------------------------------------------------- fuzz

VALUES = [".nan", ".inf", "-.inf", "-1", "0", "1.0e+308", "x", "null", "true", "[]", "{}", "1.0", "99999999",
          "'1'", "[1, 2]", "-0.0", "1e9"]  # fmt: skip


def _mutate(text: str, rng: random.Random) -> bytes:
    """One seeded mutation of a YAML file: values, keys, types, structure, encodings, aliases, duplicates."""
    lines = text.splitlines()
    k = rng.randrange(len(lines))
    line = lines[k]
    kind = rng.randrange(10)
    if kind == 0 and ":" in line:  # a value
        key, _, _ = line.partition(":")
        lines[k] = f"{key}: {rng.choice(VALUES)}"
    elif kind == 1 and ":" in line:  # a key renamed
        lines[k] = line.replace(":", rng.choice(["x:", "_:", " :", "::"]), 1)
    elif kind == 2:  # a line duplicated (a duplicate key, or a list one longer)
        lines.insert(k, line)
    elif kind == 3:  # a line dropped
        del lines[k]
    elif kind == 4:  # a number inside a row changed
        lines[k] = line.replace(",", f", {rng.choice(VALUES)},", 1)
    elif kind == 5:  # an alias
        lines[k] = line.replace(": ", ": &x ", 1) + "\nzz: *x"
    elif kind == 6:  # indentation
        lines[k] = rng.choice(["  ", "\t", " "]) + line
    elif kind == 7:  # truncated
        lines = lines[:k]
    elif kind == 8:  # an element turned into a list
        lines[k] = line.replace(": ", ": [", 1) + "]" if ": " in line else line
    out = "\n".join(lines) + "\n"
    if kind == 9:
        data = out.encode()
        cut = rng.randrange(len(data))
        return data[:cut] + rng.choice([b"\xff", b"\xc3", b"\x00", b"\xef\xbb\xbf", b"\x80\x80"]) + data[cut:]
    if rng.random() < 0.05:
        return out.encode("utf-16")
    return out.encode()


def _token_file(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    path.chmod(0o600)
    return path


FUZZ_GAITS = ("trot", "walk", "bound")  # between them, every field a shipped gait has (the walk: a turning re-searched)


def _lean(text: str) -> str:
    """The shipped library with three of its gaits and without their optional ``reference_cycle`` rows: every
    field a gait may have, at a quarter of the load time (PyYAML builds floats in Python; most are those rows)."""
    data = yaml.safe_load(text)
    data["gaits"] = {n: {k: v for k, v in data["gaits"][n].items() if k != "reference_cycle"} for n in FUZZ_GAITS}
    return dump_yaml(data)


KINDS = {
    "gait library": (_lean(LIBRARY), load_library),
    "calibration": (CALIBRATION, load_calibration),
    "configuration": (CONFIG, load_config),
    "token": (TOKEN + "\n", read_token),
}


def _fields(x, at="") -> set[str]:
    """Every key path in a mapping, nested ones included."""
    if not isinstance(x, dict):
        return set()
    return set().union(*(_fields(v, f"{at}/{k}") | {f"{at}/{k}"} for k, v in x.items()))


def _gait_fields(library: dict) -> set[str]:
    return set().union(*(_fields(g) for g in library["gaits"].values()))


def test_the_fuzzed_library_has_every_field_a_shipped_gait_has_but_its_optional_rows():
    shipped, lean = yaml.safe_load(LIBRARY), yaml.safe_load(KINDS["gait library"][0])
    assert _gait_fields(lean) == _gait_fields(shipped) - {"/reference_cycle"}
    assert {k: v for k, v in lean.items() if k != "gaits"} == {k: v for k, v in shipped.items() if k != "gaits"}
    full, loaded = load_library(default_gait_library()), load_library_text(KINDS["gait library"][0])
    assert loaded.names() == list(FUZZ_GAITS) and all(g.reference_cycle is None for g in loaded)
    assert all((loaded[n].S == full[n].S).all() and (loaded[n].Z == full[n].Z).all() for n in FUZZ_GAITS)


def load_library_text(text: str):
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "lib.yaml"
        path.write_text(text)
        return load_library(path)


# 500 mutations of each small file; 300 of the lean library and 60 of the full one (PyYAML's construction is
# two thirds of a library's load: the full library's 360 loads had been a sixth of the suite's time)
@pytest.mark.parametrize(
    ("kind", "count"), [*((k, 300 if k == "gait library" else 500) for k in KINDS), ("full gait library", 60)]
)
def test_fuzzed_files_load_or_give_one_input_error(tmp_path, kind, count):
    text, loader = KINDS.get(kind, (LIBRARY, load_library))
    rng = random.Random(f"fuzz-{kind}")
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    outcomes = {"loaded": 0, "refused": 0}
    slowest = 0.0
    for i in range(count):
        data = _mutate(text, rng)
        path = _token_file(tmp_path / f"{i}.yaml", data)
        t0 = time.perf_counter()
        try:
            loader(path)
            outcomes["loaded"] += 1
        except InputError as exc:
            message = str(exc)
            assert "\n" not in message and str(path) in message and len(message) < 400, message
            outcomes["refused"] += 1
        slowest = max(slowest, time.perf_counter() - t0)
        path.unlink()
    grown_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0) / 1024
    assert outcomes["refused"] >= count // 5, outcomes  # the mutations do break things
    assert slowest < 2.0 and grown_mb < 200, (slowest, grown_mb)


def test_fuzzed_files_through_the_command_line_never_trace_back(tmp_path):
    """A sample of the same mutations through ``stoch-pi`` itself: exit 0 or 2, nothing else."""
    rng = random.Random("fuzz-cli")
    for i in range(60):
        kind = rng.choice(["library", "calibration"])
        path = tmp_path / f"{i}.yaml"
        path.write_bytes(_mutate(LIBRARY if kind == "library" else CALIBRATION, rng))
        argv = ["gaits", "list", "--library", str(path)] if kind == "library" else ["calibrate", "--check", str(path)]
        proc = stoch_pi(*argv)
        assert proc.returncode in (0, 2) and (proc.returncode == 0 or len(proc.stderr.strip().splitlines()) == 1), (
            proc.stderr
        )


@pytest.mark.parametrize(
    "text", ["x: [&a 1.5, *a]", "x: &a 1.5\ny: [1.0, *a]", "x: [1.0, &a 2.0]\ny: *a", "x: &l [1.0, 2.0]\ny: *l"]
)
def test_an_alias_into_or_out_of_a_number_list_is_refused(tmp_path, text):
    from stoch_pi.fileio import load_yaml

    path = tmp_path / "f.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match="aliases"):
        load_yaml(path, "test")


def test_number_lists_read_as_yaml_reads_them(tmp_path):
    import yaml

    from stoch_pi.fileio import load_yaml

    text = "x: [.inf, -.inf, 0x1F, 017, 1_000, -0.0, 1e3, 6.8e-05, .5, 190:20:30.15, true, ~, 2]\n"
    path = tmp_path / "f.yaml"
    path.write_text(text)
    ours, theirs = load_yaml(path, "test")["x"], yaml.safe_load(text)["x"]
    assert ours == theirs and [type(v) for v in ours] == [type(v) for v in theirs]
    assert math.copysign(1.0, ours[5]) == -1.0


@pytest.mark.parametrize(("text", "match"), [
    ("", "got an empty file"),
    ("backend: null\n", "for the null backend write backend: 'null'"),  # YAML's null: it had run the sim
])  # fmt: skip
def test_an_empty_configuration_and_a_bare_null_backend_say_what_they_are(tmp_path, text, match):
    from stoch_pi.config import load_config

    path = tmp_path / "c.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match=match):
        load_config(path)


def test_seconds_is_a_configuration_key_as_it_is_a_flag(tmp_path):
    from stoch_pi.config import load_config

    path = tmp_path / "c.yaml"
    path.write_text("backend: 'null'\nseconds: 0.2\n")
    assert load_config(path).seconds == 0.2
