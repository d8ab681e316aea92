"""Adapt a gait library to the robot a profile describes: each gait re-fitted over the same kMPs.

    stoch-pi identify routine.npz --out robot.yaml          # the robot, measured (docs/identification.md)
    stoch-pi adapt --robot robot.yaml --out my-gaits.yaml   # its gaits; --gaits trot for one
    stoch-pi run --library my-gaits.yaml ...

The kMPs are the paper's invariant: only each gait's synergy S, its posture Z and its cadence move — a step
ΔS, ΔZ per group of legs that fall together (``reshape.leg_groups``: a symmetric gait stays symmetric) and a
frequency scale — searched by cross-entropy. Each candidate is judged by what is asked of the result: walked
as ``walk`` walks it (the whole runtime, its heading held on the IMU by the gait's turning synergies, carried
along with the step) on the profile's robot and on robots drawn about it within its uncertainties (what the
fit could not pin down, the gait must survive), scored by its speed along the start heading, a fall costing
more than any speed. The gait as it is starts the search and is kept if nothing found walks better. Then the
gait's turning synergies, turning response and speed curve are searched and measured on that robot
(``search-turning --robot``): they belong to its new synergy. The output loads as the shipped library does
(``--library``); its provenance names the profile and the command; each gait records its score before and
after.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from sim_backend.backend import profile_options
from sim_backend.lab.foot_path_search import INFEASIBLE, Scored, cross_entropy
from sim_backend.lab.randomised import options, trial
from sim_backend.lab.reshape import leg_groups, spread_step
from stoch_pi.cli import Parser, output_file
from stoch_pi.data import default_gait_library
from stoch_pi.errors import InputError
from stoch_pi.fileio import invoked_command, provenance
from stoch_pi.gait import Gait, GaitLibrary, Kmps, Synergy, TurnSide, build_table, check_motion
from stoch_pi.gait_file import load_library
from stoch_pi.robot_profile import RobotProfile, load_profile, profile_digest
from stoch_pi.validate import flag_number

CADENCE_SPAN = 0.3  # the frequency scale searched within 1 +- this
STEP_SPAN_RAD = 0.05  # each synergy entry within +- this: a refinement about a gait that walks, not a new gait
FALL_COST_MPS = 2.0  # a fall on any robot judged outweighs every speed a gait could gain on the others


def judged_robots(around: RobotProfile, robots: tuple[int, ...]) -> list[dict]:
    """The profile's robot and the robots drawn about it (``randomised.options``), as SimBackend options. The
    draws keep their calibration as the profile found it: an error beyond the profile's own offsets is one the
    operator's calibration removes, not one the gait must walk with."""
    drawn = [options(k, around) | {"calibration_error_rad": None} for k in robots]
    return [dict(rate_hz=100.0, **profile_options(around)), *drawn]


def _stepped(side: TurnSide, dS: np.ndarray) -> TurnSide:
    return TurnSide(*(Synergy(k.S + dS, k.frequency_scale) for k in side.knots()))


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
        self.judged = judged_robots(self.around, self.robots)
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
        """The gait with this step, its turning synergies stepped alike, checked as a loaded one is (joint limits,
        servo speed): InputError if not. Its speed curve and figures belong to the gait it was: dropped."""
        S, Z, frequency_hz = self.decode(x)
        turning = self.gait.turning
        if turning is not None:
            dS = S - self.gait.S
            turning = dataclasses.replace(turning, left=_stepped(turning.left, dS), right=_stepped(turning.right, dS))
        gait = dataclasses.replace(self.gait, S=S, Z=Z, frequency_hz=frequency_hz, turning=turning,
                                   speed_curve=None, measured=None)  # fmt: skip
        build_table(gait, self.P)
        check_motion(gait, "adapt")
        return gait

    def evaluate(self, x: np.ndarray) -> Scored:
        try:
            gait = self.candidate(x)
        except InputError as exc:
            return Scored(INFEASIBLE, None, [str(exc)])
        library = GaitLibrary(Kmps(self.P, [1.0] * self.components), {gait.name: gait})
        walks = [trial(library, gait.name, robot, self.seconds) for robot in self.judged]
        speeds = [speed for _, _, speed in walks]
        fell = [bool(f) for _, f, _ in walks]
        score = float(np.mean([v - FALL_COST_MPS * f for v, f in zip(speeds, fell, strict=True)]))
        summary = {"speed_mps": round(speeds[0], 4), "fell": fell[0], "frequency_hz": round(gait.frequency_hz, 4),
                   "robots": list(self.robots), "robots_speed_mps": [round(v, 4) for v in speeds[1:]],
                   "robots_fell": fell[1:], "faults": sorted({k for kinds, _, _ in walks for k in kinds})}  # fmt: skip
        return Scored(score, summary, [])


def best_start(P, gait: Gait, library_gaits, profile: RobotProfile, args) -> tuple[AdaptProblem, Scored, Scored]:
    """The search's start: of the library's gaits with this one's footfalls (the trot's family: its longer and
    higher strides are the same gait over the same kMPs), the one that walks best on this robot, the gait
    itself on a tie. Its problem, the gait's own score, and the start's."""
    family = [gait, *(g for g in library_gaits if g.name != gait.name and g.phase_offsets == gait.phase_offsets)]
    problems = [AdaptProblem(P, g, profile, args.seconds, args.robots, args.span) for g in family]
    scores = [p.evaluate(p.start()) for p in problems]
    for g, sc in zip(family[1:], scores[1:], strict=True):
        print(f"{gait.name}: {g.name} scores {sc.score:.3f} here, {gait.name} {scores[0].score:.3f}", flush=True)
    best = max(range(len(family)), key=lambda i: (scores[i].score, i == 0))
    return problems[best], scores[0], scores[best]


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
    p.add_argument("--seconds", type=flag_number(1.0, 120.0), default=20.0, help="each walk (default 20 s)")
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
    shipped = {g: library[g] for g in library.names()}
    for name in names:
        gait = shipped[name]
        print(f"{name}: its synergy and cadence on {args.robot}", flush=True)
        problem, before, start = best_start(library.kmps.P, gait, shipped.values(), profile, args)
        x, scored = cross_entropy(problem, args.iterations, args.population, args.elites, args.seed, args.workers,
                                  keep_best=True)  # fmt: skip
        kept = scored.score <= start.score
        adapted = dataclasses.replace(problem.candidate(problem.start() if kept else x), name=gait.name,
                                      description=gait.description, reference_cycle=gait.reference_cycle)  # fmt: skip
        adapted.provenance = {**gait.provenance, "adapted": {
                "robot": str(args.robot), "robot_sha256": profile_digest(args.robot),
                "started_from": problem.gait.name, "score_before": round(before.score, 4),
                "score_after": round(max(scored.score, start.score), 4), "kept_as_it_was": kept,
                "summary": (start if kept else scored).summary}}  # fmt: skip
        library.add(adapted)
        print(f"{name}: score {before.score:.3f} -> {max(scored.score, start.score):.3f} (from {problem.gait.name}"
              f"{', kept as it was' if kept else ''})", flush=True)  # fmt: skip
    # the shipped library as the project names it, not by this machine's path to it
    library.provenance = provenance(invoked_command(), args.seed, adapted_from=str(args.library or "gaits/stoch.yaml"),
                                    robot=str(args.robot),
                                    robot_provenance=profile.provenance, adapt_wall_s=round(time.monotonic() - t0, 1),
                                    library_provenance=library.provenance)  # fmt: skip
    library.save(args.out)
    turning = ["--robot", str(args.robot), "--seed", str(args.seed), "--workers", str(args.workers),
               *args.turning.split()]  # fmt: skip
    turning_search.main([str(args.out), "--out", str(args.out), "--gaits", ",".join(names), *turning])
    print(f"{args.out}: {', '.join(names)} adapted to {args.robot} in {time.monotonic() - t0:.0f} s")
    return 0
