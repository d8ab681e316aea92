"""Give every gait of a library what the runtime needs to steer it, found against the simulated Stoch.

    stoch-pi search-turning gaits/stoch.yaml --out gaits/stoch.yaml --seed 0

1. Turning synergies, per gait and direction, by cross-entropy search: each column of S is scaled
   (S_turn[:, j] = k_j·S[:, j]: the same kMPs, reweighted per joint) and the gait cycles at a frequency scale
   of its own while it turns. Two per direction, searched in turn: the *arc* (|u| = 0.5), the most yaw that
   keeps at least half the straight speed, judged at u = 0.5 and 0.25; then the *spin* (|u| = 1), the most yaw
   on the spot, judged at u = 1 and 0.75. Every candidate is walked through the runtime with u held open loop,
   on the nominal robot and on two randomised ones for 12 s (with one for 8 s, the walk's right arc had come
   out at a third of its left's yaw rate: a gait's own heading wander drowned a weak turn), and scores the yaw
   rate it reaches in the wanted direction at both of its points (the runtime inverts the response, so it
   should grow with |u|), less penalties for losing speed (arc) or moving (spin), foot slip and falls. The
   right turn starts from the left one's mirror and gets as many iterations (with half, the walk's and the
   trot's right arcs barely turned). ``--search right_arc`` (any of ``KNOTS``) searches just those synergies
   again and keeps the library's others; a right turn whose mirror is beyond the servos then starts from the
   one it replaces. ``--worst-weight W`` scores a candidate by (1 - W)·its mean + W·its least over the robots
   (with the mean alone, a turn strong on the nominal robot and dead on a slippery one wins), and
   ``--even-weight E`` charges an arc E per deg/s its yaw at |u| = 0.25 is off the line from u = 0 to 0.5 (the
   loop's gain the same for small and large corrections).
2. The turning response: yaw rate and forward speed at u = -1 .. 1 in quarters (nominal, speed scale 1, u held),
   and again at the slower cadences ``CADENCE_SCALES`` (what ``vel`` picks a cadence by: turning does not scale
   with the cadence).
3. The speed curve: forward speed with the heading held (``turn 0``: how ``vel`` and a course walk) at frequency
   scales up to the servo speed limit (nominal). ``--measure-only`` redoes 2 and 3 on the synergies a library has.

Every walk is the runtime's own (soft start, fade in, controller, safety), measured after it settles.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import multiprocessing as mp
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim_backend.lab.foot_path_search import Scored, cross_entropy
from stoch_pi import robot
from stoch_pi.cli import Parser, output_file
from stoch_pi.errors import InputError
from stoch_pi.fileio import invoked_command, provenance
from stoch_pi.gait import Gait, GaitLibrary, SpeedCurve, Synergy, Turning, TurnSide, build_table
from stoch_pi.gait_file import as_stored, load_library
from stoch_pi.robot_profile import RobotProfile, load_profile
from stoch_pi.validate import flag_number

SETTLE_S = 2.5  # soft start and fade-in are over, the gait has found its rhythm
RESPONSE_U = (-1.0, -0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0)
CADENCE_SCALES = (0.7, 0.85)  # the response measured again at these cadences, for vel (Turning.at_cadence)
SPEED_CURVE_POINTS = 10
YAW_CAP_FRACTION = 0.8  # commands are capped a margin below the nominal response, for feedback to work in
INFEASIBLE_TURN = -1000.0  # below any turn walked (a robust search's slippery robot scored -30): the search's way in
MIRROR = [robot.JOINTS.index(j.replace("L", "#").replace("R", "L").replace("#", "R")) for j in robot.JOINTS]


@dataclass
class Walked:
    yaw_rate_deg_s: float
    forward_mps: float  # along the body's heading, averaged: the speed of a robot that walks an arc
    slip_mps: float
    fell: bool


def walk(library: GaitLibrary, gait: str, u: float | None, seconds: float, speed: float = 1.0, backend=None,
         yaw_rate_deg_s: float | None = None, config=None, settle_s: float = SETTLE_S,
         velocity: tuple[float, float] | None = None) -> Walked:  # fmt: skip
    """Walk ``gait`` with the turning amount held at ``u`` (open loop) or, with ``yaw_rate_deg_s``, the closed
    loop tracking that command, or as ``vel VX WZ`` (``velocity``) asks; measured from ``settle_s`` on."""
    from sim_backend.backend import SimBackend
    from sim_backend.lab.evaluate import GaitMetrics
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime

    b = backend or SimBackend()
    metrics = GaitMetrics(b, settle_s=settle_s)
    acc = {"forward": 0.0, "n": 0, "yaw0": None}

    def observe(record):
        metrics.after_tick(record.command.q)
        if metrics.t >= settle_s:
            gt = metrics.last
            if acc["yaw0"] is None:
                acc["yaw0"], acc["t0"] = metrics.yaw_unwrapped, metrics.t
            acc["forward"] += float(gt.velocity[0] * math.cos(gt.yaw) + gt.velocity[1] * math.sin(gt.yaw))
            acc["n"] += 1

    controller = Controller(library, gait, config)
    controller.steering.open_loop_u = u
    rt = Runtime(b, controller, observers=[observe])
    controller.request_mode(Mode.WALK)
    controller.request_speed(speed)
    if yaw_rate_deg_s is not None:
        controller.request_turn(yaw_rate_deg_s)
    if velocity is not None:
        controller.request_velocity(*velocity)
    with b:
        rt.run(seconds, until=lambda r: metrics.fell)
    span = metrics.t - acc.get("t0", metrics.t)
    yaw = math.degrees(metrics.yaw_unwrapped - acc["yaw0"]) / span if span > 0 else 0.0
    return Walked(yaw, acc["forward"] / max(acc["n"], 1), metrics.summary().foot_slip_mps, metrics.fell)


def with_turning(library: GaitLibrary, gait: Gait, left: TurnSide, right: TurnSide, response=None,
                 cap: float = 0.0, prov: dict | None = None) -> GaitLibrary:  # fmt: skip
    """A one-gait library: ``gait`` with these turning synergies (validated like a loaded gait)."""
    lib = GaitLibrary(library.kmps, {}, source=library.source)
    lib.add(_turned(gait, left, right, response, cap, prov))
    return lib


def _turned(gait: Gait, left: TurnSide, right: TurnSide, response=None, cap: float = 0.0, prov=None) -> Gait:
    """``gait`` with these turning synergies, not yet validated (a placeholder response unless given)."""
    u, yaw, speed = response or (list(RESPONSE_U), list(RESPONSE_U), [1.0] * len(RESPONSE_U))
    return dataclasses.replace(gait, turning=Turning(left, right, u, yaw, speed, cap, prov or {}))


@dataclass
class TurnProblem:
    """Search one synergy (``knot``: arc or spin) of one direction's turning for one gait."""

    library: GaitLibrary
    gait: str
    direction: float  # +1 left, -1 right
    knot: str
    seconds: float
    robots: tuple[int, ...]  # randomised robot numbers (sim_backend.lab.randomised), beside the nominal one
    start_x: np.ndarray
    arc: Synergy | None = None  # searching the spin: the arc found before it
    spin: Synergy | None = None  # searching an arc again: the spin kept with it (their blend must fit the servos)
    straight: tuple[Walked, ...] = ()  # the gait on each robot at u = 0 (an arc must keep half its speed)
    worst_weight: float = 0.0  # the score is (1 - w)·mean + w·least over the robots: a turn that fails on one counts
    even_weight: float = 0.0  # per deg/s that an arc's yaw at |u| = 0.25 is off the line from u = 0 to 0.5
    around: RobotProfile | None = None  # a robot profile: its robot is the nominal one, the robots drawn about it

    def __post_init__(self):
        lo = 0.0 if self.knot == "arc" else -1.5  # an arc keeps every stroke's direction
        self.lower = np.array([lo] * robot.N_JOINTS + [0.5])
        self.upper = np.array([1.5] * robot.N_JOINTS + [1.2])

    def start(self) -> np.ndarray:
        return self.start_x

    def synergy(self, x: np.ndarray) -> Synergy:
        return Synergy(self.library[self.gait].S * x[None, : robot.N_JOINTS], float(x[-1]))

    def side(self, x: np.ndarray) -> TurnSide:
        """The direction's turning with candidate ``x`` as this knot (an arc stands in for a spin not yet found)."""
        new = self.synergy(x)
        return TurnSide(new, self.spin or new) if self.knot == "arc" else TurnSide(self.arc, new)

    def excess(self, side: TurnSide) -> float:
        """How far a refused turning is outside the servo speed and the joint limits (fractions of them)."""
        turned = _turned(self.library[self.gait], side, side)
        build_table(turned, self.library.kmps.P)
        q = np.concatenate([turned.turning_cycles()[k] for k in ("left_arc", "left_spin")])  # both sides: `side`
        beyond = np.maximum(np.abs(q) / robot.UPPER_LIMITS - 1.0, 0.0).max()
        return max(turned.peak_speed() / robot.MAX_JOINT_SPEED_RAD_S - 1.0, 0.0) + float(beyond)

    def evaluate(self, x: np.ndarray) -> Scored:
        from sim_backend.lab.randomised import backend_for

        side = self.side(x)
        try:  # within the limits as the file will hold it, too: rounded, a turn at the servos' exact edge can go over
            with_turning(self.library, self.library[self.gait], *[stored(side)] * 2)
            lib = with_turning(self.library, self.library[self.gait], side, side)
        except InputError as exc:  # graded, so that a search started outside the limits finds its way in
            return Scored(INFEASIBLE_TURN - 10.0 * self.excess(stored(side)), None, [str(exc)])
        points = (0.5, 0.25) if self.knot == "arc" else (1.0, 0.75)
        scores, nominal = [], None
        for k, straight in zip((None, *self.robots), self.straight, strict=True):
            runs = [walk(lib, self.gait, u * self.direction, self.seconds, backend=backend_for(k, self.around))
                    for u in points]  # fmt: skip
            yaw = [self.direction * r.yaw_rate_deg_s for r in runs]
            score = yaw[0] + 0.5 * min(yaw)
            if self.knot == "arc":
                score -= sum(40.0 * max(0.0, 0.5 * straight.forward_mps - r.forward_mps) for r in runs)
                score -= self.even_weight * abs(yaw[1] - 0.5 * (yaw[0] + self.direction * straight.yaw_rate_deg_s))
            else:
                score -= 40.0 * max(0.0, abs(runs[0].forward_mps) - 0.05)
            score -= sum(20.0 * max(0.0, r.slip_mps - 0.15) + 30.0 * r.fell for r in runs)
            scores.append(score)
            if k is None:
                nominal = {
                    f"u{u:g}": {"yaw_rate_deg_s": round(r.yaw_rate_deg_s, 2), "forward_mps": round(r.forward_mps, 3)}
                    for u, r in zip(points, runs, strict=True)
                }
        w = self.worst_weight
        return Scored(float((1.0 - w) * np.mean(scores) + w * min(scores)), nominal, [])


def stored(side: TurnSide) -> TurnSide:
    """The turning synergies at the precision the file holds."""
    return TurnSide(*(Synergy(as_stored(k.S), float(as_stored(np.array(k.frequency_scale)))) for k in side.knots()))


def _walk_job(job) -> Walked:
    from sim_backend.lab.randomised import backend_for

    library, gait, u, seconds, speed, hold, around = job
    return walk(library, gait, u, seconds, speed, backend=backend_for(None, around),
                yaw_rate_deg_s=0.0 if hold else None)  # fmt: skip


def _mirrored(x: np.ndarray) -> np.ndarray:
    return np.concatenate([x[: robot.N_JOINTS][MIRROR], x[-1:]])


KNOTS = ("left_arc", "left_spin", "right_arc", "right_spin")  # the search's order: a spin starts from its arc


def turn_scales(gait: Gait, synergy: Synergy) -> np.ndarray:
    """The search's x of a turning synergy the library has: its per-joint scales of S and its frequency scale."""
    cols = np.arange(gait.S.shape[1])
    rows = np.abs(gait.S).argmax(axis=0)  # each column's largest entry: the ratio least touched by rounding
    k = [synergy.S[i, j] / gait.S[i, j] if gait.S[i, j] else 1.0 for i, j in zip(rows, cols, strict=True)]
    return np.array([*k, synergy.frequency_scale])


def search_turning(library: GaitLibrary, name: str, args, workers: int, log=print) -> tuple[TurnSide, TurnSide, dict]:
    """The four synergies of one gait's turning (left arc, left spin, right arc, right spin), and a record: those
    named in ``args.search`` searched, the others kept from the library (re-searching one weak turn)."""
    from sim_backend.lab.randomised import backend_for

    t0 = time.monotonic()
    gait = library[name]
    old = gait.turning
    kept = [k for k in KNOTS if k not in args.search]
    if kept and old is None:
        raise InputError(f"{name}: has no turning synergies to keep ({', '.join(kept)}); search all four")
    plain = with_turning(library, gait, *[TurnSide(Synergy(gait.S), Synergy(gait.S))] * 2)
    straight = tuple(walk(plain, name, 0.0, args.seconds, backend=backend_for(k, args.robot))
                     for k in (None, *args.robots))  # fmt: skip
    hips = np.array([j.endswith("hip") for j in robot.JOINTS])
    synergies, xs, found = {}, {}, {}
    for key in KNOTS:
        side, knot = key.split("_")
        if key in kept:
            synergies[key] = getattr(getattr(old, side), knot)
            xs[key] = turn_scales(gait, synergies[key])
            continue
        if side == "right":
            start = _mirrored(xs[f"left_{knot}"])
        elif knot == "arc":
            start = np.ones(robot.N_JOINTS + 1)
        else:  # the spin starts from the arc with the inside hips stroking backwards
            inside = np.array([j.startswith("L") for j in robot.JOINTS])
            start = xs["left_arc"].copy()
            start[: robot.N_JOINTS][hips & inside] = -1.0
        direction = 1.0 if side == "left" else -1.0
        spin = getattr(old, side).spin if knot == "arc" and f"{side}_spin" in kept else None
        problem = TurnProblem(library, name, direction, knot, args.seconds, tuple(args.robots), start,
                              synergies.get(f"{side}_arc"), spin, straight, args.worst_weight,
                              args.even_weight, args.robot)  # fmt: skip
        if side == "right" and old is not None and problem.excess(problem.side(start)) > 0.0:
            # the mirror is beyond the servos (a gait at their limit, a lopsided one): start from the turn it replaces
            problem.start_x = turn_scales(gait, getattr(old.right, knot))
        x, scored = cross_entropy(problem, args.iterations, args.population, args.elites, args.seed, workers,
                                  log=lambda m, s=side, k=knot: log(f"{name} {s} {k}: {m}"))  # fmt: skip
        if scored.problems:  # nothing it tried fits the servos and joints: no turning to give
            raise InputError(
                f"{name} {side} {knot}: none of {args.iterations} x {args.population} candidates is within the "
                f"servo speed and joint limits ({scored.problems[0]}); search longer (--iterations, --population)"
            )
        synergies[key], xs[key], found[key] = problem.synergy(x), x, scored.summary
    robots = f"{_nominal(args)} + randomised robots {list(args.robots)}"
    if args.worst_weight:
        robots += f" (score {1 - args.worst_weight:g} x mean + {args.worst_weight:g} x least over them)"
    if args.even_weight:
        robots += f", arcs charged {args.even_weight:g} per deg/s off a response even from u = 0 to 0.5"
    extra = {"kept": kept, "kept_from": {k: v for k, v in old.provenance.items() if k != "response"}} if kept else {}
    prov = provenance(invoked_command(), args.seed, search_wall_s=round(time.monotonic() - t0, 1),
                      method=f"cross-entropy, {args.iterations} iterations x {args.population}, {args.elites} elites, "
                             f"{robots}, {args.seconds:g} s walks",
                      search_best=found, **extra)  # fmt: skip
    left, right = (TurnSide(synergies[f"{side}_arc"], synergies[f"{side}_spin"]) for side in ("left", "right"))
    return left, right, prov


def measure(library: GaitLibrary, name: str, left: TurnSide, right: TurnSide, prov: dict, args, workers: int,
            log=print) -> Gait:  # fmt: skip
    """The gait with these synergies, its turning response (open loop, u held) and its speed curve (heading held:
    the speed ``vel`` and a course will get), all nominal, over ``args.measure_seconds`` each."""
    gait = library[name]
    left, right = stored(left), stored(right)
    lib = with_turning(library, gait, left, right)
    with mp.get_context("fork").Pool(workers) as pool:
        resp = pool.map(_walk_job, [(lib, name, u, args.measure_seconds, 1.0, False, args.robot) for u in RESPONSE_U])
        yaw = [round(r.yaw_rate_deg_s, 3) for r in resp]
        response = (list(RESPONSE_U), yaw, [round(r.forward_mps, 4) for r in resp])
        measured = Turning(left, right, *response, 0.0)  # its peaks: the yaw rate each way the runtime will use
        cap = round(YAW_CAP_FRACTION * min(measured.left_peak[1], measured.right_peak[1]), 2)
        fell = [u for u, r in zip(RESPONSE_U, resp, strict=True) if r.fell]
        prov = {**prov, "response": provenance(invoked_command(), args.seed, horizon_s=args.measure_seconds,
                                               measured_from_s=SETTLE_S, robot=_nominal(args), fell=fell)}  # fmt: skip
        lib = with_turning(library, gait, left, right, response, cap, prov)
        hi = min(1.5, robot.MAX_JOINT_SPEED_RAD_S / lib[name].peak_speed())
        scales = [round(float(s), 3) for s in np.linspace(0.5, hi, SPEED_CURVE_POINTS)]
        straight = pool.map(_walk_job, [(lib, name, None, args.measure_seconds, s, True, args.robot) for s in scales])
        slower = pool.map(_walk_job, [(lib, name, u, args.measure_seconds, s, False, args.robot)
                                      for s in CADENCE_SCALES for u in RESPONSE_U])  # fmt: skip
    turned = lib[name]
    rows = [slower[i : i + len(RESPONSE_U)] for i in range(0, len(slower), len(RESPONSE_U))]
    turned.turning = dataclasses.replace(
        turned.turning,
        cadence_scales=list(CADENCE_SCALES),
        cadence_yaw_rate_deg_s=[[round(r.yaw_rate_deg_s, 3) for r in row] for row in rows],
        cadence_speed_mps=[[round(r.forward_mps, 4) for r in row] for row in rows],
    )
    how = provenance(invoked_command(), args.seed, horizon_s=args.measure_seconds, measured_from_s=SETTLE_S,
                     robot=_nominal(args), steering="turn 0")  # fmt: skip
    turned.speed_curve = SpeedCurve(scales, [round(r.forward_mps, 4) for r in straight], how)
    log(f"{name}: response {dict(zip(RESPONSE_U, yaw, strict=True))} deg/s, cap {cap:.1f}; "
        f"speed curve {dict(zip(scales, turned.speed_curve.speed_mps, strict=True))}")  # fmt: skip
    return turned


def _nominal(args) -> str:
    """The robot the search and the measurements call nominal: the model's, or a profile's."""
    return "nominal" if args.robot is None else f"the robot of {args.robot.source}"


def _knots(text: str) -> tuple[str, ...]:
    knots = tuple(k for k in text.split(",") if k)
    wrong = [k for k in knots if k not in KNOTS]
    if wrong or not knots:
        raise argparse.ArgumentTypeError(f"{', '.join(wrong) or 'none given'}: one or more of {', '.join(KNOTS)}")
    return knots


def parser() -> argparse.ArgumentParser:
    p = Parser(prog="stoch-pi search-turning", description=__doc__.split("\n\n")[0])
    p.add_argument("library", type=Path, help="gait library to add steering to")
    p.add_argument("--out", type=output_file, required=True, help="where to write the library with steering")
    p.add_argument("--gaits", default="", help="comma-separated (default: every gait)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--iterations", type=int, default=8, help="per synergy and direction")
    p.add_argument("--population", type=int, default=20)
    p.add_argument("--elites", type=int, default=5)
    p.add_argument("--seconds", type=float, default=12.0, help="horizon of every search walk (default 12 s)")
    p.add_argument("--measure-seconds", type=float, default=20.0, help="horizon of the response and speed walks")
    p.add_argument("--robots", type=lambda s: [int(v) for v in s.split(",") if v], default=[100, 101],
                   help="randomised robots every candidate also walks (default 100,101)")  # fmt: skip
    p.add_argument("--worst-weight", type=flag_number(0.0, 1.0), default=0.0,
                   help="score a candidate (1 - W) x its mean + W x its least over the robots (default 0)")  # fmt: skip
    p.add_argument("--even-weight", type=flag_number(0.0, 100.0), default=0.0,
                   help="an arc's score less E per deg/s its yaw at |u| = 0.25 is off the line u = 0..0.5")  # fmt: skip
    p.add_argument("--search", type=_knots, default=KNOTS,
                   help=f"which synergies to search, comma-separated (default all: {','.join(KNOTS)}); the others "
                        "are kept from the library")  # fmt: skip
    p.add_argument("--robot", type=Path, metavar="PROFILE", help="search and measure on this robot (a stoch-robot/1 "
                   "profile) and on robots drawn about it, within its uncertainties")  # fmt: skip
    p.add_argument("--workers", type=int, default=max(1, mp.cpu_count()))
    p.add_argument("--measure-only", action="store_true",
                   help="keep each gait's turning synergies, measure its response and speed curve again")  # fmt: skip
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    library = load_library(args.library)
    args.robot = None if args.robot is None else load_profile(args.robot)
    names = [g for g in args.gaits.split(",") if g] or library.names()
    for name in names:
        gait = library[name]
        if args.measure_only:
            if gait.turning is None:
                raise InputError(f"{args.library}: {name} has no turning synergies to measure")
            t = gait.turning
            prov = {k: v for k, v in t.provenance.items() if k != "response"}
            left, right = t.left, t.right
        else:
            left, right, prov = search_turning(library, name, args, args.workers)
        library.add(measure(library, name, left, right, prov, args, args.workers))
        library.save(args.out)  # after each gait: a long build keeps what it has found
    print(f"{args.out}: steering for {', '.join(names)}")
    return 0
