"""Search a trot's foot-path parameters against the simulated Stoch (cross-entropy method).

    stoch-pi search-foot-path --seed 0 --out gaits/sources/trot.yaml

Every candidate is judged as it will be used: compressed to 4 kMPs and walked by the runtime (soft start,
fade in, controller, safety) over the full horizon (10 s by default: short trials flatter gaits that fall or
veer later), as shipped and with a 10 % payload. The score is the forward speed, minus penalties for yaw
drift beyond 5 deg, for foot slip beyond 0.1 m/s (a gait that skates is a simulator exploit, not a gait), and
for falling (scaled by how early).
Paths outside the action space, the joint limits or the servo speed limit are not simulated at all.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import time
from dataclasses import dataclass

import numpy as np

from sim_backend.lab.kmp.derive import CANONICAL_PHASE_OFFSETS
from sim_backend.lab.kmp.pca import principal_kmps
from sim_backend.lab.scripted import FootPath
from stoch_pi.cli import Parser, output_file
from stoch_pi.fileio import dump_yaml, invoked_command, provenance, write_atomic

INFEASIBLE = -10.0


@dataclass
class Scored:
    score: float
    summary: dict | None
    problems: list[str]


WANDER_FREE_DEG = 2.0  # the trot's own heading wander (2.4 deg over 1 s) is what a 5 deg heading hold allows


def score_summary(s, wander_weight: float = 0.0) -> float:
    """Speed, less penalties; ``wander_weight`` (m/s per deg) charges heading wander (``heading_wander_deg``)
    beyond WANDER_FREE_DEG: a gait that turns of its own accord costs its heading hold."""
    score = s.speed_mps - 0.02 * max(0.0, abs(s.yaw_drift_deg) - 5.0) - 0.5 * max(0.0, s.foot_slip_mps - 0.1)
    if wander_weight:
        score -= wander_weight * max(0.0, s.heading_wander_deg - WANDER_FREE_DEG)
    if s.fell:
        score -= 1.0 + (s.seconds - (s.fell_at_s or 0.0)) / max(s.seconds, 1e-9)
    return score


CONDITIONS = ({"payload_kg": 0.0}, {"payload_kg": 0.3})
"""Every candidate walks twice: as shipped, and carrying 300 g (10 %) more. Its score is the mean. One
deterministic run is a knife edge (a gait can be fast from one start and veer from a slightly different one);
two conditions keep the search from tuning to it."""


def walk_gait(P: np.ndarray, S: np.ndarray, Z: np.ndarray, frequency_hz: float, seconds: float, **backend_options):
    """Walk a synergy over kMPs the way ``stoch-pi run`` does (soft start from the zero pose, fade in, walk,
    through the controller and the safety layer); returns the simulator's WalkSummary."""
    from sim_backend.backend import SimBackend
    from sim_backend.lab.evaluate import GaitMetrics
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.gait import Gait, GaitLibrary, Kmps

    gait = Gait("candidate", S, Z, frequency_hz, {"LF": 0.0, "RF": 0.0, "LH": 0.0, "RH": 0.0})
    library = GaitLibrary(Kmps(P, [1.0] * P.shape[1]), {"candidate": gait})
    with SimBackend(**backend_options) as b:
        metrics = GaitMetrics(b, settle_s=1.0, frequency_hz=frequency_hz)
        watch = [lambda record: metrics.after_tick(record.command.q)]
        rt = Runtime(b, Controller(library, "candidate"), observers=watch)
        rt.controller.request_mode(Mode.WALK)
        rt.run(seconds, until=lambda r: metrics.fell)
        return metrics.summary()


def judge(
    P: np.ndarray,
    S: np.ndarray,
    Z: np.ndarray,
    frequency_hz: float,
    seconds: float,
    robots: tuple[int, ...] = (),
    wander_weight: float = 0.0,
    around=None,
) -> Scored:
    """Walk the CONDITIONS, and the randomised ``robots`` (sim_backend.lab.randomised's numbers) if any; the score is
    the mean, or with robots the mean of the mean and the worst (a gait is judged by the robot it fails).
    ``around``: a robot profile, whose robot walks the conditions (its payload and theirs) and the robots are drawn
    about."""
    from sim_backend.backend import profile_options
    from sim_backend.lab.randomised import options

    base = {} if around is None else profile_options(around)
    conditions = [base | {"payload_kg": base.get("payload_kg", 0.0) + c["payload_kg"]} for c in CONDITIONS]
    runs = [walk_gait(P, S, Z, frequency_hz, seconds, **c) for c in conditions]
    others = [walk_gait(P, S, Z, frequency_hz, seconds, **options(k, around)) for k in robots]
    scores = [score_summary(r, wander_weight) for r in runs + others]
    score = float(np.mean(scores)) if not robots else 0.5 * (float(np.mean(scores)) + min(scores))
    summary = runs[0].as_dict() | {"payload_speed_mps": round(runs[1].speed_mps, 4), "payload_fell": runs[1].fell}
    if robots:
        summary |= {"robots": list(robots), "robots_speed_mps": [round(r.speed_mps, 4) for r in others],
                    "robots_fell": [r.fell for r in others]}  # fmt: skip
    return Scored(score, summary, [])


@dataclass
class FootPathProblem:
    """Tune a FootPath. The path is compressed to ``kmps`` kMPs (PCA of its cycle) and the reconstruction is
    what runs: the search optimises the gait that will be shipped, not the raw path."""

    offsets: dict[str, float]
    seconds: float
    kmps: int = 4
    names = ("frequency_hz", "depth_m", "sweep_rad", "lift_m", "duty", "bias_rad")
    lower = np.array([1.0, 0.16, 0.08, 0.0, 0.3, -0.25])
    upper = np.array([4.0, 0.22, 0.50, 0.06, 0.8, 0.25])

    def start(self) -> np.ndarray:
        return np.array([getattr(FootPath(), n) for n in self.names])

    def decode(self, x: np.ndarray) -> FootPath:
        return FootPath(**dict(zip(self.names, map(float, x), strict=True)))

    def evaluate(self, x: np.ndarray) -> Scored:
        path = self.decode(x)
        problems = path.problems(self.offsets)
        if problems:
            return Scored(INFEASIBLE, None, problems)
        fit = principal_kmps(path.joint_cycle(self.offsets, samples=128), self.kmps)
        return judge(fit.P, fit.S, fit.Z, path.frequency_hz, self.seconds)


def _evaluate(job) -> Scored:
    problem, x = job
    return problem.evaluate(x)


def cross_entropy(
    problem, iterations: int, population: int, elites: int, seed: int, workers: int, log=print, keep_best=False
):
    """Maximise problem.evaluate(x).score over the box [problem.lower, problem.upper]. ``keep_best``: the best
    point so far stays among the elites (a search refining a good start does not wander off it)."""
    rng = np.random.default_rng(seed)
    lower, upper = problem.lower, problem.upper
    mean = np.clip(problem.start(), lower, upper)
    std = (upper - lower) / 4.0
    best: tuple[float, np.ndarray, Scored] | None = None
    with mp.get_context("fork").Pool(workers) as pool:
        for it in range(iterations):
            xs = np.clip(mean + std * rng.standard_normal((population, lower.size)), lower, upper)
            if it == 0:
                xs[0] = mean
            scored = pool.map(_evaluate, [(problem, x) for x in xs])
            scores = np.array([s.score for s in scored])
            order = np.argsort(scores)[::-1]
            elite = xs[order[:elites]]
            if keep_best and best is not None and best[0] > scores[order[elites - 1]]:
                elite = np.vstack([best[1], elite[:-1]])
            mean = elite.mean(axis=0)
            std = np.maximum(elite.std(axis=0), (upper - lower) * 0.01)
            if best is None or scores[order[0]] > best[0]:
                best = (float(scores[order[0]]), xs[order[0]], scored[order[0]])
            feasible = sum(not s.problems for s in scored)
            log(
                f"iteration {it + 1}/{iterations}: best {scores[order[0]]:.3f}, overall {best[0]:.3f}, "
                f"{feasible}/{population} feasible"
            )
    assert best is not None
    return best[1], best[2]


def parser() -> Parser:
    p = Parser(prog="stoch-pi search-foot-path", description=__doc__.split("\n\n")[0])
    p.add_argument("--gait", default="trot", choices=sorted(CANONICAL_PHASE_OFFSETS))
    p.add_argument("--seconds", type=float, default=10.0, help="horizon of every evaluation (default 10 s)")
    p.add_argument("--iterations", type=int, default=10)
    p.add_argument("--population", type=int, default=24)
    p.add_argument("--elites", type=int, default=6)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=max(1, mp.cpu_count()))
    p.add_argument("--kmps", type=int, default=4, help="judge each path through this many kMPs (default 4)")
    p.add_argument("--out", type=output_file, required=True, help="YAML file for the best foot path")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    offsets = CANONICAL_PHASE_OFFSETS[args.gait]
    t0 = time.monotonic()
    problem = FootPathProblem(offsets, args.seconds, kmps=args.kmps)
    x, scored = cross_entropy(problem, args.iterations, args.population, args.elites, args.seed, args.workers)
    path = problem.decode(x)
    record = {
        "format": "stoch-foot-path/1",
        "gait": args.gait,
        "phase_offsets": offsets,
        "foot_path": path.as_dict(),
        "evaluation": {"score": scored.score, **(scored.summary or {}), "horizon_s": args.seconds},
        "provenance": provenance(
            invoked_command(),
            args.seed,
            search_wall_s=round(time.monotonic() - t0, 1),
            method=f"cross-entropy, {args.iterations} iterations x {args.population}, {args.elites} elites",
        ),
    }
    write_atomic(args.out, dump_yaml(record), header="# a scripted source gait found by stoch-pi search-foot-path\n")
    deg = {k: round(math.degrees(v), 1) for k, v in path.as_dict().items() if k.endswith("_rad")}
    print(f"{args.out}: {path.as_dict()} ({deg} deg) -> {scored.summary}")
    return 0
