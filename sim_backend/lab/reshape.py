"""Reshape a derived gait until it walks: the paper's "modify Q_s" step, done by search instead of by hand.

    stoch-pi reshape gaits/stoch.yaml --gait bound --seed 0 --out gaits/sources/bound.yaml
    stoch-pi reshape gaits/stoch.yaml --gait trot --name trot-long --bound hip_amplitude=1.15:1.6 \
        --seed 0 --out gaits/sources/trot-long.yaml      # a modified trot: the source gait itself, reshaped

A plain phase shift of the trot, projected back onto the trot's kMPs, is often not a gait that walks (the
projection distorts it). The paper reshaped such gaits "in small amounts" by hand and named optimisation as
the better way; this searches (cross-entropy, full 10 s horizon) over the frequency scale, the hip and knee
amplitudes, the hip and knee posture biases and small changes (+-0.1 cycle) of three legs' footfall phases.
The result is still a synergy over the same kMPs. It is written as a derive spec (``stoch-derive/1``) that
``stoch-pi kmp extract --derive-spec`` (or ``stoch-pi kmp derive``, into an existing library) applies.

Reshaping the source gait itself (``--gait trot`` from the trot, under a new ``--name``) keeps its footfall
phases and changes only the shape of its end-point paths: the paper's two *modified trots*. ``--bound`` narrows
a parameter's range, which is what makes two modified trots different gaits (a longer stride, a higher step).

``--cycle-from LIB:GAIT`` derives from a separately learned gait's cycle instead of the source's, aligned to the
library's kMPs and carried in the spec (``kmp.derive.OwnSource``, whose module says what it gained the bound and
the gallop).

``--synergy-iterations N`` then searches the synergy itself (``SynergyProblem``): a step ΔS, ΔZ over the same
kMPs and the cadence, from the shape found, carried in the spec (``kmp.derive.SynergyStep``). Five numbers scale
and shift a cycle; they cannot change its form, and a cycle learned as one body's bound, projected onto another
gait's kMPs, is not the form that bounds fastest over them.
"""

from __future__ import annotations

import multiprocessing as mp
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from sim_backend.lab.foot_path_search import INFEASIBLE, WANDER_FREE_DEG, Scored, cross_entropy, judge
from sim_backend.lab.kmp.derive import (
    CANONICAL_PHASE_OFFSETS,
    DeriveSpec,
    OwnSource,
    SynergyStep,
    aligned_to,
    footfall_phases,
    load_derive_specs,
    spec_to_dict,
)
from sim_backend.lab.kmp.extract import derived_gait
from stoch_pi import robot
from stoch_pi.cli import Parser, output_file
from stoch_pi.errors import InputError
from stoch_pi.fileio import dump_yaml, invoked_command, provenance, write_atomic
from stoch_pi.gait_file import load_library
from stoch_pi.robot_profile import RobotProfile, load_profile
from stoch_pi.validate import flag_number


@dataclass
class ReshapeProblem:
    P: np.ndarray
    source_cycle: np.ndarray
    source_offsets: dict[str, float]
    source_frequency_hz: float
    source_name: str
    gait: str
    seconds: float
    name: str = ""  # the reshaped gait's name (default: ``gait``)
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)  # narrowed parameter ranges
    own_source: OwnSource | None = None  # the source cycle is this one (carried into the spec)
    robots: tuple[int, ...] = ()  # randomised robots every candidate also walks (search.judge)
    wander_weight: float = 0.0  # score charge per deg of heading wander (search.score_summary)
    own_footfalls: bool = False  # footfall phases searched about the own source cycle's, not the gait's canonical
    around: RobotProfile | None = None  # a robot profile: every walk on its robot (and the robots drawn about it)
    names = ("frequency_scale", "hip_amplitude", "knee_amplitude", "hip_bias_rad", "knee_bias_rad", "RF", "LH", "RH")

    def __post_init__(self):
        self.lower = np.array([0.5, 0.4, 0.4, -0.3, -0.4, -0.1, -0.1, -0.1])
        self.upper = np.array([1.3, 1.6, 1.6, 0.3, 0.4, 0.1, 0.1, 0.1])
        if self.gait == self.source_name:  # the source itself: its own footfall phases, only its shape changes
            self.lower[5:] = self.upper[5:] = 0.0
        for key, (lo, hi) in self.bounds.items():
            if key not in self.names[:5]:
                raise InputError(f"--bound {key}: not a shape parameter; one of {', '.join(self.names[:5])}")
            i = self.names.index(key)
            if not self.lower[i] <= lo <= hi <= self.upper[i]:
                raise InputError(f"--bound {key}={lo:g}:{hi:g}: must lie within {self.lower[i]:g}:{self.upper[i]:g}")
            self.lower[i], self.upper[i] = lo, hi

    def start(self) -> np.ndarray:
        return np.clip([1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0], self.lower, self.upper)

    def decode(self, x: np.ndarray) -> DeriveSpec:
        own = self.gait == self.source_name
        base = self.source_offsets if own or self.own_footfalls else CANONICAL_PHASE_OFFSETS[self.gait]
        offsets = {"LF": base["LF"]} | {
            leg: (base[leg] + float(d)) % 1.0 for leg, d in zip(self.names[5:], x[5:], strict=True)
        }
        name = self.name or self.gait
        return DeriveSpec(
            name=name,
            phase_offsets=offsets,
            frequency_scale=float(x[0]),
            hip_amplitude=float(x[1]),
            knee_amplitude=float(x[2]),
            hip_bias_rad=float(x[3]),
            knee_bias_rad=float(x[4]),
            description=f"{name}: {self.source_name} reshaped by stoch-pi reshape"
            if own
            else f"{name} derived from {self.source_name}: phase shifts, reshaped by stoch-pi reshape",
            source=self.own_source,
        )

    def evaluate(self, x: np.ndarray) -> Scored:
        return self.judge(self.decode(x))

    def judge(self, spec: DeriveSpec) -> Scored:
        """Walk the gait a spec derives (``search.judge``), unless it leaves the joint limits."""
        gait = derived_gait(
            self.P, self.source_cycle, self.source_offsets, self.source_frequency_hz, spec, self.source_name
        )
        q = gait.table.knots()
        if not robot.within_limits(q).all():
            return Scored(INFEASIBLE, None, ["joint limits exceeded"])
        scored = judge(self.P, gait.S, gait.Z, gait.frequency_hz, self.seconds, self.robots, self.wander_weight,
                       self.around)  # fmt: skip
        scored.summary["frequency_hz"] = round(gait.frequency_hz, 4)
        return scored


STEP_SPAN_RAD = 0.15  # each entry of a synergy step searched within +-this (the shipped bound's largest: 0.085;
# a refinement from a shape found may want less: build_library.REFINED)
SHARED_WITHIN = 0.05  # legs whose footfalls are this close (cycles) share their step
TRACKING_RMS_DEG, TRACKING_WORST_DEG = 4.5, 25.0  # the servos' tracking error a synergy may cost, nominal
TRACKING_CHARGE = 0.05  # m/s per deg beyond them: searched on nominal speed alone, the bound found 0.46 m/s
# asking more than its servos follow (RMS 5.2 deg), the gallop touching down 28 deg off (the safety layer's
# tracking fault is 30 deg for 0.5 s): speed the simulator's servo model grants and a worn servo may not


def leg_groups(offsets: dict[str, float]) -> list[list[int]]:
    """The legs (indices) whose footfalls are within ``SHARED_WITHIN`` of each other: they share a synergy step,
    so a symmetric gait stays symmetric."""
    groups: list[list[int]] = []
    for i, leg in enumerate(robot.LEGS):
        for group in groups:
            if abs((offsets[robot.LEGS[group[0]]] - offsets[leg] + 0.5) % 1.0 - 0.5) < SHARED_WITHIN:
                group.append(i)
                break
        else:
            groups.append([i])
    return groups


def spread_step(values: np.ndarray, groups: list[list[int]], components: int) -> np.ndarray:
    """A step searched per group of legs, (hip, knee) each, as one per joint: rows ΔS (``components``), then ΔZ."""
    step = np.zeros((components + 1, robot.N_JOINTS))
    per_group = np.asarray(values).reshape(components + 1, len(groups), 2)
    for k, legs in enumerate(groups):
        for leg in legs:
            step[:, 2 * leg : 2 * leg + 2] = per_group[:, k]
    return step


@dataclass
class SynergyProblem:
    """The synergy searched from a reshaped gait's spec: the cadence (the shape search's range) and a step ΔS,
    ΔZ over the kMPs, one per group of legs that fall together (the bound's fore pair, its hind pair), so a
    symmetric gait stays symmetric: a gait that is not veers. Scored as the shape is, less a charge for
    tracking error beyond what the servos follow."""

    shape: ReshapeProblem
    base: DeriveSpec
    span: float = STEP_SPAN_RAD  # each entry of the step within +-this

    def __post_init__(self):
        self.groups = leg_groups(self.base.phase_offsets)
        self.components = self.shape.P.shape[1]
        n = 2 * len(self.groups) * (self.components + 1)
        lo, hi = self.shape.lower[0], self.shape.upper[0]
        self.lower = np.r_[lo, np.full(n, -self.span)]
        self.upper = np.r_[hi, np.full(n, self.span)]

    def start(self) -> np.ndarray:
        return np.r_[self.base.frequency_scale, np.zeros(self.lower.size - 1)]

    def decode(self, x: np.ndarray) -> DeriveSpec:
        step = spread_step(x[1:], self.groups, self.components)
        return replace(self.base, frequency_scale=float(x[0]), synergy_step=SynergyStep(step[:-1], step[-1]))

    def evaluate(self, x: np.ndarray) -> Scored:
        scored = self.shape.judge(self.decode(x))
        if scored.summary is not None:
            scored.score -= tracking_charge(scored.summary)
        return scored


def tracking_charge(summary: dict) -> float:
    """What a walk's tracking error beyond TRACKING_RMS_DEG (RMS) and TRACKING_WORST_DEG (worst tick) costs."""
    rms, worst = summary["rms_tracking_error_deg"], summary["max_tracking_error_deg"]
    return TRACKING_CHARGE * (max(0.0, rms - TRACKING_RMS_DEG) + max(0.0, worst - TRACKING_WORST_DEG))


def _cycle_from(P: np.ndarray, where: str) -> OwnSource:
    """``LIB:GAIT``'s cycle (its reference cycle, else its own reconstruction), aligned to the kMPs P."""
    path, _, name = where.rpartition(":")
    if not path or not name:
        raise InputError(
            f"--cycle-from {where}: expected LIB:GAIT, e.g. gaits/sources/learned-bound/library.yaml:bound"
        )
    gait = load_library(path)[name]
    raw = gait.reference_cycle if gait.reference_cycle is not None else gait.q_many(np.arange(P.shape[0]) / P.shape[0])
    cycle = aligned_to(P, raw)
    return OwnSource(f"{name} of {path}", cycle, footfall_phases(cycle), gait.frequency_hz)


def _shape_from(path: str, name: str) -> DeriveSpec:
    """The one gait of a shape search's spec file, to search its synergy from."""
    specs = load_derive_specs(path)
    if len(specs) != 1 or specs[0].name != name:
        raise InputError(f"--from-spec {path}: expected one gait, {name!r}; got {', '.join(s.name for s in specs)}")
    if specs[0].synergy_step is not None:
        raise InputError(f"--from-spec {path}: {name} has a synergy step already; give its shape's spec")
    return specs[0]


def parser() -> Parser:
    p = Parser(prog="stoch-pi reshape", description=__doc__.split("\n\n")[0])
    p.add_argument("library", type=Path, help="gait library with the source gait (its reference cycle) and the kMPs")
    p.add_argument("--gait", required=True, choices=sorted(CANONICAL_PHASE_OFFSETS),
                   help="the footfall pattern; the source's own reshapes the source (give it a --name)")  # fmt: skip
    p.add_argument("--source", default="trot", help="the library's source gait (default trot)")
    p.add_argument("--name", default="", help="the reshaped gait's name (default: --gait)")
    p.add_argument("--cycle-from", default="", metavar="LIB:GAIT",
                   help="derive from this gait's cycle (a separately learned one), not --source's")  # fmt: skip
    p.add_argument("--own-footfalls", action="store_true",
                   help="with --cycle-from: search the footfall phases about that cycle's own (read from it), not "
                   "about the gait's canonical ones (a learned gallop's hind legs fall 0.11 cycle later than the "
                   "canonical gallop's, beyond the +-0.1 searched)")  # fmt: skip
    shape = ", ".join(ReshapeProblem.names[:5])
    p.add_argument("--bound", action="append", default=[], metavar="PARAM=LO:HI",
                   help=f"narrow a shape parameter's range (repeatable): {shape}")  # fmt: skip
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--robots", type=lambda s: tuple(int(v) for v in s.split(",") if v), default=(),
                   help="randomised robots every candidate also walks, scored by the mean and the worst "
                   "(e.g. 100,101,102; default none)")  # fmt: skip
    p.add_argument("--wander-weight", type=float, default=0.0, metavar="MPS_PER_DEG",
                   help="charge the score this much per deg of heading wander beyond "
                   f"{WANDER_FREE_DEG:g} deg over 1 s (a gait that turns of its own accord holds its heading "
                   "worse; default 0)")  # fmt: skip
    p.add_argument("--iterations", type=int, default=10)
    p.add_argument("--population", type=int, default=24)
    p.add_argument("--elites", type=int, default=6)
    p.add_argument("--synergy-iterations", type=int, default=0, metavar="N",
                   help="then search the synergy itself (a step over the kMPs, and the cadence) for N iterations "
                   "(default 0: the shape alone)")  # fmt: skip
    p.add_argument("--synergy-span", type=flag_number(0.001, 0.5), default=STEP_SPAN_RAD, metavar="RAD",
                   help=f"each entry of the synergy's step within +-RAD (default {STEP_SPAN_RAD:g})")  # fmt: skip
    p.add_argument("--from-spec", default="", metavar="FILE",
                   help="take the shape from this derive spec (a shape search's output) instead of searching it: "
                   "with --synergy-iterations, refine a gait already found")  # fmt: skip
    p.add_argument("--robot", type=Path, metavar="PROFILE", help="walk every candidate on this robot (a "
                   "stoch-robot/1 profile), and the --robots drawn about it, within its uncertainties")  # fmt: skip
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=max(1, mp.cpu_count()))
    p.add_argument("--out", type=output_file, required=True)
    return p


def main(argv: list[str] | None = None) -> int:
    p = parser()
    args = p.parse_args(argv)
    if args.gait == args.source and args.name in ("", args.source):
        p.error(f"--gait {args.gait} reshapes the source gait itself: give the result a --name of its own")
    bounds = {}
    for text in args.bound:
        key, _, span = text.partition("=")
        lo, _, hi = span.partition(":")
        try:
            bounds[key.strip()] = (float(lo), float(hi))
        except ValueError:
            p.error(f"--bound {text}: expected PARAM=LO:HI, e.g. hip_amplitude=1.15:1.6")
    if args.own_footfalls and not args.cycle_from:
        p.error("--own-footfalls searches about a --cycle-from cycle's own footfalls: give --cycle-from LIB:GAIT")
    if args.from_spec and (args.synergy_iterations <= 0 or args.cycle_from):
        p.error("--from-spec takes the shape (and its own cycle) from the file: give --synergy-iterations N, "
                "and no --cycle-from")  # fmt: skip
    lib = load_library(args.library)
    try:
        start = _shape_from(args.from_spec, args.name or args.gait) if args.from_spec else None
        own = start.source if start else _cycle_from(lib.kmps.P, args.cycle_from) if args.cycle_from else None
        src = own or lib[args.source]
        cycle = src.cycle if own else src.reference_cycle
        problem = ReshapeProblem(lib.kmps.P, cycle, src.phase_offsets, src.frequency_hz, src.name, args.gait,
                                 args.seconds, args.name, bounds, own, args.robots, args.wander_weight,
                                 args.own_footfalls, load_profile(args.robot) if args.robot else None)  # fmt: skip
    except InputError as exc:
        p.error(str(exc))
    t0 = time.monotonic()
    if start is None:
        x, scored = cross_entropy(problem, args.iterations, args.population, args.elites, args.seed, args.workers)
        spec = problem.decode(x)
    else:
        spec, scored = start, problem.judge(start)
    if args.synergy_iterations > 0:
        print(f"shape: {scored.summary}; now the synergy", flush=True)
        problem = SynergyProblem(problem, spec, args.synergy_span)
        x, scored = cross_entropy(problem, args.synergy_iterations, args.population, args.elites, args.seed,
                                  args.workers)  # fmt: skip
        spec = problem.decode(x)
    record = {
        "format": "stoch-derive/1",
        "derive": [spec_to_dict(spec)],
        "evaluation": {"score": scored.score, **(scored.summary or {}), "horizon_s": args.seconds},
        "provenance": provenance(
            invoked_command(),
            args.seed,
            library=str(args.library),
            search_wall_s=round(time.monotonic() - t0, 1),
            method=(
                f"the shape of {args.from_spec}"
                if args.from_spec
                else f"cross-entropy, {args.iterations} iterations x {args.population}, {args.elites} elites"
            )
            + (f", on the robot of {args.robot}" if args.robot else "")
            + (f", nominal + payload + randomised robots {list(args.robots)}" if args.robots else "")
            + (f", heading wander charged {args.wander_weight:g} m/s per deg" if args.wander_weight else "")
            + (", footfalls about the source cycle's own" if args.own_footfalls else "")
            + (f"; then the synergy, {args.synergy_iterations} iterations" if args.synergy_iterations > 0 else "")
            + (f" within +-{args.synergy_span:g} rad" if args.synergy_span != STEP_SPAN_RAD else ""),
        ),
    }
    write_atomic(args.out, dump_yaml(record), header="# a reshaped derived gait found by stoch-pi reshape\n")
    print(f"{args.out}: {scored.summary}")
    return 0
