"""How much adapting the gaits to a robot gains there: the robots bench-identify identified, their gaits adapted to
the fitted profiles, walked on the true robots.

    stoch-pi bench-identify --out docs/results                          # each robot's true and fitted profile
    stoch-pi bench-adapt docs/results/identification --out docs/results # adaptation.md

Per robot K (``robot-K-true.yaml``, ``robot-K-fitted.yaml``): ``stoch-pi adapt --robot robot-K-fitted.yaml`` for
the gaits asked (kept as ``adaptation/robot-K.yaml``; one already there is walked again, not searched again, so a
long run resumes), then on the true robot each gait walks 20 s as ``walk`` walks it (the heading held): shipped,
adapted, and adapted to the wrong profile (the next robot's); and the adapted trot turns at +-10 deg/s (the yaw
rate over 6 s after 5 s of walking). Pass marks: the adapted trot at least 0.75 m/s without a fall, and 1.3x the
shipped trot where that is under 0.6 m/s; the adapted bound 1.3x the shipped bound; both turns within 20 %.
"""

from __future__ import annotations

import multiprocessing as mp
import re
import shlex
from pathlib import Path

from sim_backend.backend import SimBackend, profile_options
from sim_backend.lab import adapt
from sim_backend.lab.randomised import trial
from sim_backend.lab.turning_search import walk
from stoch_pi.cli import Parser, output_dir
from stoch_pi.data import default_gait_library
from stoch_pi.errors import InputError
from stoch_pi.fileio import invoked_command, provenance
from stoch_pi.gait_file import load_library
from stoch_pi.robot_profile import load_profile
from stoch_pi.validate import flag_number

SECONDS = 20.0
TURN_DEG_S, TURN_SETTLE_S, TURN_SECONDS = 10.0, 5.0, 6.0
TROT_FLOOR_MPS, GAIN, SLOW_MPS, TURN_ERROR = 0.75, 1.3, 0.6, 0.2


def identified(folder: Path) -> list[int]:
    """The robots with both a true and a fitted profile in bench-identify's folder, by number."""
    if not folder.is_dir():
        raise InputError(f"{folder}: not a folder (bench-identify --out DIR writes DIR/identification)")
    ks = sorted(int(m[1]) for p in folder.glob("robot-*-true.yaml") if (m := re.fullmatch(r"robot-(\d+)-true", p.stem)))
    out = [k for k in ks if (folder / f"robot-{k}-fitted.yaml").exists()]
    if len(out) < 2:
        raise InputError(f"{folder}: needs the true and fitted profiles of 2 robots or more (stoch-pi bench-identify)")
    return out


def _speed(job) -> tuple[float, bool]:
    library_path, gait, truth, seconds = job
    _, fell, speed = trial(load_library(library_path), gait, None, seconds, around=load_profile(truth))
    return speed, bool(fell)


def _turn(job) -> float:
    library_path, truth, command = job
    backend = SimBackend(rate_hz=100.0, **profile_options(load_profile(truth)))
    w = walk(load_library(library_path), "trot", None, TURN_SETTLE_S + TURN_SECONDS, backend=backend,
             yaw_rate_deg_s=command, settle_s=TURN_SETTLE_S)  # fmt: skip
    return w.yaw_rate_deg_s


def row(k: int, gaits: list[str], speeds: dict, turns: tuple[float, float] | None) -> tuple[str, int, int]:
    """A robot's table row; how many of its marks it passes, of how many."""
    cells, ok, n = [str(k)], 0, 0
    for gait in gaits:
        (shipped, sf), (mine, mf), (wrong, wf) = (speeds[gait, which] for which in ("shipped", "adapted", "wrong"))
        cells += [f"{shipped:.2f}{' fell' * sf}", f"{mine:.2f}{' fell' * mf}", f"{wrong:.2f}{' fell' * wf}"]
        marks = [mine >= GAIN * shipped] if gait != "trot" else [mine >= TROT_FLOOR_MPS and not mf]
        if gait == "trot" and shipped < SLOW_MPS:
            marks.append(mine >= GAIN * shipped)
        ok, n = ok + sum(marks), n + len(marks)
    if turns is not None:
        errors = [abs(achieved - c) / TURN_DEG_S for achieved, c in zip(turns, (TURN_DEG_S, -TURN_DEG_S), strict=True)]
        cells.append(" / ".join(f"{a:+.1f}" for a in turns))
        ok, n = ok + sum(e <= TURN_ERROR for e in errors), n + 2
    return "| " + " | ".join(cells) + f" | {ok}/{n} |", ok, n


def parser() -> Parser:
    p = Parser(prog="stoch-pi bench-adapt", description=__doc__.split("\n\n")[0])
    p.add_argument("identified", type=Path, help="bench-identify's folder of robot-K-true/-fitted.yaml")
    p.add_argument("--out", type=output_dir, required=True, help="write adaptation.md and adaptation/ here")
    p.add_argument("--gaits", default="trot,bound", help="comma-separated (default trot,bound)")
    p.add_argument("--robots", default="", help="comma-separated robot numbers (default: every one identified)")
    p.add_argument("--seconds", type=flag_number(1.0, 600.0), default=SECONDS, help="each walk (default 20 s)")
    p.add_argument("--adapt", default="", metavar="FLAGS", help="flags for each adapt, e.g. '--iterations 6'")
    p.add_argument("--workers", type=int, default=max(1, mp.cpu_count()))
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    gaits = [g for g in args.gaits.split(",") if g]
    shipped = default_gait_library()
    for gait in gaits:
        load_library(shipped)[gait]  # an unknown gait is refused before anything is searched
    ks = identified(args.identified)
    if args.robots:
        ks = [k for k in ks if str(k) in args.robots.split(",")]
    kept = args.out / "adaptation"
    kept.mkdir(parents=True, exist_ok=True)
    truth = {k: args.identified / f"robot-{k}-true.yaml" for k in ks}
    mine = {k: kept / f"robot-{k}.yaml" for k in ks}
    for k in ks:
        if not mine[k].exists():
            fitted = args.identified / f"robot-{k}-fitted.yaml"
            flags = ["--workers", str(args.workers), *shlex.split(args.adapt)]
            adapt.main(["--robot", str(fitted), "--out", str(mine[k]), "--gaits", ",".join(gaits), *flags])
    wrong = {k: mine[ks[(i + 1) % len(ks)]] for i, k in enumerate(ks)}  # another robot's gaits
    libraries = {"shipped": lambda k: shipped, "adapted": mine.get, "wrong": wrong.get}
    jobs = [(k, gait, which) for k in ks for gait in gaits for which in libraries]
    head = ["robot", *(f"{g} {which} m/s" for g in gaits for which in ("shipped", "adapted", "wrong profile"))]
    if "trot" in gaits:
        head.append(f"adapted trot at +-{TURN_DEG_S:g} deg/s")
    lines = ["| " + " | ".join([*head, "marks"]) + " |", "|" + "---|" * (len(head) + 1)]
    passed = total = 0
    with mp.get_context("fork").Pool(args.workers) as pool:
        walked = pool.map(_speed, [(libraries[which](k), gait, truth[k], args.seconds) for k, gait, which in jobs])
        turned = pool.map(_turn, [(mine[k], truth[k], c) for k in ks for c in (TURN_DEG_S, -TURN_DEG_S)]
                          ) if "trot" in gaits else []  # fmt: skip
    speeds = dict(zip(jobs, walked, strict=True))
    for i, k in enumerate(ks):
        turns = (turned[2 * i], turned[2 * i + 1]) if turned else None
        line, ok, n = row(k, gaits, {(g, w): speeds[k, g, w] for g in gaits for w in libraries}, turns)
        passed, total = passed + ok, total + n
        lines.append(line)
        print(line, flush=True)
    made = provenance(invoked_command(), None)["commit"]
    page = [f"# Adaptation, written by `{invoked_command()}`", "", __doc__.split("\n\n", 2)[2].strip(), "",
            f"Made from commit {made}: {passed}/{total} marks passed. Each robot's adapted gaits are in "
            "`adaptation/` (`robot-K.yaml`); its profiles in bench-identify's folder.", "", *lines, ""]  # fmt: skip
    (args.out / "adaptation.md").write_text("\n".join(page))
    print(f"{args.out / 'adaptation.md'}: {passed}/{total} marks passed")
    return 0
