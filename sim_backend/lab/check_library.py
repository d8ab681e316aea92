"""Which shipped artefacts a rebuild would change: the build's deterministic steps run again on the committed
sources, compared with the shipped files. Run it before landing a change to the lab.

Checked (seconds): every ``kmp extract`` of the build, from the committed logs and derive specs: each learned
gait's library (``gaits/sources/learned-*/library.yaml``), the phase-shifted one (``sources/phase_shifted.yaml``)
and the shipped library's kMPs and every gait's synergy, posture, cadence, footfalls and cycle
(``gaits/stoch.yaml``). Not checked (the full build, hours here): the learned policies and their logs, the
foot-path, reshape and turning searches, and the measured turning responses, speed curves and speeds; those
change only when their commands are run again (``stoch-pi build-library``).
"""

from __future__ import annotations

import contextlib
import io
import tempfile
from pathlib import Path

import numpy as np

from sim_backend.lab.build_library import DERIVED, MODIFIED
from stoch_pi.cli import Parser
from stoch_pi.errors import InputError
from stoch_pi.gait_file import load_library

GAIT_FIELDS = ("S", "Z", "frequency_hz", "phase_offsets", "reference_cycle")


def parser() -> Parser:
    p = Parser(prog="stoch-pi check-library", description=__doc__.split("\n\n")[0])
    p.add_argument("--gaits", type=Path, default=Path("gaits"), help="the shipped gaits folder (default gaits)")
    return p


def _extract(args: list[str], out: Path) -> Path:
    from sim_backend.lab.kmp.cli import main as kmp_main

    with contextlib.redirect_stdout(io.StringIO()):
        if kmp_main(["extract", *args, "--components", "4", "--out", str(out)]) != 0:
            raise InputError(f"kmp extract {' '.join(args)}: failed")
    return out


def _same(a, b) -> bool:
    """Equal to the file's precision (9 significant digits: a gait spliced in by ``kmp derive`` starts from the
    stored, rounded cycle, and differs from a whole extraction's in the last digit)."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if a is None or b is None:
        return a is b
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= 1e-8 * max(1.0, float(np.abs(a).max()))))


def differences(shipped: Path, rebuilt: Path) -> list[str]:
    """What differs between two libraries in what the extraction makes (empty: nothing)."""
    a, b = load_library(shipped), load_library(rebuilt)
    found = []
    if not _same(a.kmps.P, b.kmps.P) or not _same(list(a.kmps.cumulative_variance), list(b.kmps.cumulative_variance)):
        found.append("kmps")
    if a.names() != b.names():
        found.append(f"gaits: {', '.join(a.names())} -> {', '.join(b.names())}")
    for name in (n for n in a.names() if n in b.gaits):
        changed = [f for f in GAIT_FIELDS if not _same(getattr(a[name], f), getattr(b[name], f))]
        if changed:
            found.append(f"{name}: {', '.join(changed)}")
    return found


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    src = args.gaits / "sources"
    if not (src / "learned-trot" / "trot_log.npz").is_file():
        raise InputError(f"{args.gaits}: no sources/learned-trot/trot_log.npz: give the shipped gaits folder")
    checks = []  # (shipped file, extract arguments)
    for learned in sorted(src.glob("learned-*")):
        gait = learned.name.removeprefix("learned-")
        checks.append((learned / "library.yaml", [str(learned / f"{gait}_log.npz"), "--gait-name", gait]))
    trot_log = str(src / "learned-trot" / "trot_log.npz")
    checks.append((src / "phase_shifted.yaml", [trot_log, "--derive", ",".join(DERIVED)]))
    specs = [arg for g in (*DERIVED, *MODIFIED) for arg in ("--derive-spec", str(src / f"{g}.yaml"))]
    checks.append((args.gaits / "stoch.yaml", [trot_log, *specs]))
    changed = 0
    with tempfile.TemporaryDirectory() as d:
        for k, (shipped, extract_args) in enumerate(checks):
            found = differences(shipped, _extract(extract_args, Path(d) / f"{k}.yaml"))
            changed += bool(found)
            print(f"{shipped}: {'a rebuild would change ' + '; '.join(found) if found else 'as the pipeline makes it'}")
    print("not checked (the full build): policies, searches, turning responses, speed curves, measured speeds")
    return 1 if changed else 0
