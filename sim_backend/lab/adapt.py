"""Adapt a gait library to the robot a profile describes: each gait re-fitted over the same kMPs.

    stoch-pi identify routine.npz --out robot.yaml          # the robot, measured (docs/identification.md)
    stoch-pi adapt --robot robot.yaml --out my-gaits.yaml   # its gaits; --gaits trot for one
    stoch-pi run --library my-gaits.yaml ...

The kMPs are the paper's invariant: only each gait's synergy S, its posture Z and its cadence move — a step
ΔS, ΔZ per group of legs that fall together (``reshape.leg_groups``: a symmetric gait stays symmetric) and a
frequency scale — searched by cross-entropy on the profile's robot and on robots drawn about it within its
uncertainties (``foot_path_search.judge``: what the fit could not pin down, the gait must survive). The
gait as it is starts the search and is kept if nothing found walks better there. Then the gait's turning
synergies, turning response and speed curve are searched and measured on that robot (``search-turning
--robot``): they belong to its new synergy. The output loads as the shipped library does (``--library``);
its provenance names the profile and the command; each gait's records its score before and after.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from sim_backend.lab.foot_path_search import INFEASIBLE, Scored, cross_entropy, judge
from sim_backend.lab.reshape import STEP_SPAN_RAD, leg_groups, spread_step, tracking_charge
from stoch_pi.cli import Parser, output_file
from stoch_pi.data import default_gait_library
from stoch_pi.errors import InputError
from stoch_pi.fileio import invoked_command, provenance
from stoch_pi.gait import Gait, build_table, check_motion
from stoch_pi.gait_file import load_library
from stoch_pi.robot_profile import RobotProfile, load_profile, profile_digest
from stoch_pi.validate import flag_number

CADENCE_SPAN = 0.3  # the frequency scale searched within 1 +- this
AS_PROFILED = ({"payload_kg": 0.0},)  # the profile's robot as it is (its payload): the robots drawn about it are
# what the gait must also survive, not the shipped search's extra 300 g


@dataclasses.dataclass
class AdaptProblem:
    """One library gait's synergy step and cadence, judged on the profile's robot and robots drawn about it."""

    P: np.ndarray
    gait: Gait
    around: RobotProfile
    seconds: float
    robots: tuple[int, ...] = ()
    span: float = STEP_SPAN_RAD

    def __post_init__(self):
        self.groups = leg_groups(self.gait.phase_offsets)
        self.components = self.P.shape[1]
        n = 2 * len(self.groups) * (self.components + 1)
        self.lower = np.r_[1.0 - CADENCE_SPAN, np.full(n, -self.span)]
        self.upper = np.r_[1.0 + CADENCE_SPAN, np.full(n, self.span)]

    def start(self) -> np.ndarray:
        return np.r_[1.0, np.zeros(self.lower.size - 1)]  # the gait as it is

    def decode(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        step = spread_step(x[1:], self.groups, self.components)
        return self.gait.S + step[:-1], self.gait.Z + step[-1], self.gait.frequency_hz * float(x[0])

    def candidate(self, x: np.ndarray) -> Gait:
        """The gait with this step, checked as a loaded one is (joint limits, servo speed): InputError if not."""
        S, Z, frequency_hz = self.decode(x)
        gait = dataclasses.replace(self.gait, S=S, Z=Z, frequency_hz=frequency_hz, turning=None, speed_curve=None,
                                   measured=None)  # fmt: skip
        build_table(gait, self.P)
        check_motion(gait, "adapt")
        return gait

    def evaluate(self, x: np.ndarray) -> Scored:
        try:
            self.candidate(x)
        except InputError as exc:
            return Scored(INFEASIBLE, None, [str(exc)])
        S, Z, frequency_hz = self.decode(x)
        scored = judge(self.P, S, Z, frequency_hz, self.seconds, self.robots, 0.0, self.around, AS_PROFILED)
        scored.score -= tracking_charge(scored.summary)
        scored.summary["frequency_hz"] = round(frequency_hz, 4)
        return scored


def parser() -> Parser:
    p = Parser(prog="stoch-pi adapt", description=__doc__.split("\n\n")[0])
    p.add_argument("--robot", type=Path, required=True, metavar="PROFILE", help="the robot (stoch-robot/1 profile)")
    p.add_argument("--out", type=output_file, required=True, help="the adapted library to write")
    p.add_argument("--library", type=Path, help="the library to adapt (default: the shipped gaits/stoch.yaml)")
    p.add_argument("--gaits", default="", help="comma-separated (default: every gait)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--iterations", type=flag_number(1, 1000, integer=True), default=10)
    p.add_argument("--population", type=flag_number(2, 1000, integer=True), default=16)
    p.add_argument("--elites", type=flag_number(1, 1000, integer=True), default=4)
    p.add_argument("--seconds", type=flag_number(1.0, 120.0), default=15.0, help="each walk (default 15 s)")
    p.add_argument("--robots", type=lambda s: tuple(int(v) for v in s.split(",") if v), default=(100, 101, 102),
                   help="robots drawn about the profile, walked too (default 100,101,102; none: '')")  # fmt: skip
    p.add_argument("--span", type=flag_number(0.0, 0.5), default=STEP_SPAN_RAD,
                   help=f"each entry of the synergy's step within +-RAD (default {STEP_SPAN_RAD})")  # fmt: skip
    p.add_argument("--turning", default="", metavar="FLAGS",
                   help="flags for the turning step (search-turning's), e.g. '--iterations 4'")  # fmt: skip
    p.add_argument("--workers", type=flag_number(1, 64, integer=True), default=2)
    return p


def main(argv: list[str] | None = None) -> int:
    from sim_backend.lab import turning_search

    args = parser().parse_args(argv)
    if args.elites > args.population:
        raise InputError(f"--elites {args.elites}: at most --population ({args.population})")
    source = args.library or default_gait_library()
    library = load_library(source)
    profile = load_profile(args.robot)
    names = [g for g in args.gaits.split(",") if g] or library.names()
    for name in names:
        library[name]  # an unknown gait is refused before anything is searched
    t0 = time.monotonic()
    for name in names:
        gait = library[name]
        problem = AdaptProblem(library.kmps.P, gait, profile, args.seconds, args.robots, args.span)
        print(f"{name}: its synergy and cadence on {args.robot}", flush=True)
        before = problem.evaluate(problem.start())
        x, scored = cross_entropy(problem, args.iterations, args.population, args.elites, args.seed, args.workers)
        kept = scored.score <= before.score
        adapted = problem.candidate(problem.start() if kept else x)
        adapted.provenance = {**gait.provenance, "adapted": {
                "robot": str(args.robot), "robot_sha256": profile_digest(args.robot),
                "score_before": round(before.score, 4),
                "score_after": round(max(scored.score, before.score), 4), "kept_as_it_was": kept,
                "summary": (before if kept else scored).summary}}  # fmt: skip
        library.add(adapted)
        print(f"{name}: score {before.score:.3f} -> {max(scored.score, before.score):.3f}"
              f"{' (kept as it was)' if kept else ''}", flush=True)  # fmt: skip
    library.provenance = provenance(invoked_command(), args.seed, adapted_from=str(source), robot=str(args.robot),
                                    robot_provenance=profile.provenance, adapt_wall_s=round(time.monotonic() - t0, 1),
                                    library_provenance=library.provenance)  # fmt: skip
    library.save(args.out)
    turning = ["--robot", str(args.robot), "--seed", str(args.seed), "--workers", str(args.workers),
               *args.turning.split()]  # fmt: skip
    turning_search.main([str(args.out), "--out", str(args.out), "--gaits", ",".join(names), *turning])
    print(f"{args.out}: {', '.join(names)} adapted to {args.robot} in {time.monotonic() - t0:.0f} s")
    return 0
