"""Learn a gait in simulation by Augmented Random Search, and end as the paper did: a 4800-step log and its kMPs.

    stoch-pi learn --gait trot --iterations 150 --workers 2 --seed 0 --out runs/learn-trot

The policy is periodic, as a gait the kMP pipeline compresses must be: each leg group's polar action (see
``sim_backend.lab.gym_env``) is linear in the Fourier features of a phase clock, a(phi) = clip(W f(phi), -1, 1),
f = [1, cos 2 pi k phi, sin 2 pi k phi for k = 1..K], phi = frequency * t; the cadence is learned too (a log
scale). It starts from the scripted foot path in ``gaits/sources/trot.yaml`` by least squares, as the Stoch
group warm-started their ARS policies from hand-tuned actions.

ARS (Mania et al. 2018, V1-t): each iteration draws N directions, rolls out theta +- nu*delta on the same
randomised robot (a new robot for every direction: every iteration is a little domain randomisation), keeps the
b best directions by max(r+, r-) and steps theta by alpha / (b sigma_R) * sum (r+ - r-) delta. A rollout is a
1000-step episode of the Gymnasium environment with every randomisation on. The score it maximises is the
environment's reward with the speed counted (floor 0) and bullet3's minitaur energy weight (0.005): at 100 Hz
the paper's floor of 0.1 m per step makes the speed term a sign, and at w_E = 0.05 standing beats walking.

A trot, pace or bound acts in 4-D with legs in sync sharing an action, so its joint cycle has at most four
independent motions: its 4 kMPs reproduce it exactly, and the rollouts already run what will be shipped. A
gallop is the bound's two pairs with each pair's right leg a tenth of a cycle behind its left (the transverse
gallop's footfalls, ``LAGGED``): still one learned motion per pair, the lag applied to the phase clock, so the
environment takes it in 8-D and its 4 kMPs only approximate it (the replays below judge it through them). Every
``--eval-every`` iterations the current policy is also replayed the shipped way, through the kMPs and the whole
runtime (soft start, safety) on held-out randomised robots for 20 s, and the policy that does best there (median
speed, minus the falls) is the one kept.

The same seed gives the same policy for any worker count: the directions and the robots of iteration i come
from the seed and i alone. ``--resume`` continues from DIR/checkpoint.npz to the same result.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import signal
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from sim_backend.lab.scripted import SPEED_MARGIN  # a policy may command what the scripted source gait may
from stoch_pi import robot
from stoch_pi.cli import Parser, output_dir
from stoch_pi.errors import InputError
from stoch_pi.fileio import invoked_command, provenance
from stoch_pi.robot_profile import load_profile

GAITS = ("trot", "pace", "bound", "gallop")
LAGGED = {"gallop": ("bound", 0.1)}  # learned as that gait's leg pairs, each right leg this many cycles behind
EVAL_ROBOTS = range(200, 300)  # held out: the shipped figures use robots 0..19, the steering search 100


@dataclass
class PhasePolicy:
    gait: str
    frequency_hz: float
    W: np.ndarray  # (action dims, 1 + 2K)

    @property
    def harmonics(self) -> int:
        return (self.W.shape[1] - 1) // 2

    def features(self, phase: np.ndarray) -> np.ndarray:
        """(len(phase), 1 + 2K) Fourier features of the phase clock."""
        k = np.arange(1, self.harmonics + 1)
        a = 2.0 * np.pi * np.outer(np.atleast_1d(phase), k)
        return np.hstack([np.ones((a.shape[0], 1)), np.cos(a), np.sin(a)])

    def actions(self, phase: np.ndarray) -> np.ndarray:
        """The environment's actions at these phases: one row per phase, (r, alpha) per leg group of
        ``env_gait`` (a lagged gait's pairs split into single legs, LF RF LH RH)."""
        a = np.clip(self.features(phase) @ self.W.T, -1.0, 1.0)
        if self.gait not in LAGGED:
            return a
        b = np.clip(self.features(np.asarray(phase) - LAGGED[self.gait][1]) @ self.W.T, -1.0, 1.0)
        return np.hstack([a[:, :2], b[:, :2], a[:, 2:], b[:, 2:]])

    def joint_cycle(self, samples: int = 128) -> np.ndarray:
        """The joint angles it commands over one cycle, (samples, 8)."""
        from sim_backend.lab.gym_env import polar_action_to_joints

        gait = env_gait(self.gait)
        return np.array([polar_action_to_joints(gait, a) for a in self.actions(np.arange(samples) / samples)])

    def peak_joint_speed(self) -> float:
        """rad/s: the fastest joint's speed over the cycle, at this cadence."""
        cycle = self.joint_cycle(256)
        return float(np.abs(np.diff(cycle, axis=0, append=cycle[:1])).max() * 256 * self.frequency_hz)

    def theta(self, f0: float) -> np.ndarray:
        return np.concatenate([self.W.ravel(), [math.log(self.frequency_hz / f0)]])

    @classmethod
    def from_theta(cls, gait: str, theta: np.ndarray, f0: float, shape: tuple[int, int]) -> PhasePolicy:
        """The policy of a parameter vector, its cadence capped where the fastest joint reaches SPEED_MARGIN of
        the servo speed (as the runtime caps a gait's cadence: the policy is judged as it would run)."""
        policy = cls(gait, f0 * math.exp(float(theta[-1])), theta[:-1].reshape(shape).copy())
        limit = SPEED_MARGIN * robot.MAX_JOINT_SPEED_RAD_S
        peak = policy.peak_joint_speed()
        if peak > limit:
            policy.frequency_hz *= limit / peak
        return policy

    def as_dict(self) -> dict:
        return {"gait": self.gait, "frequency_hz": self.frequency_hz, "W": self.W.tolist()}


def env_gait(gait: str) -> str:
    """The environment's action layout for a learned gait: its own groups, every leg its own where lagged."""
    return "free" if gait in LAGGED else gait


def warm_start(gait: str, source: Path, harmonics: int) -> PhasePolicy:
    """The scripted foot path as a phase policy, by least squares on the Fourier features (a lagged gait's
    pairs start as those of the gait it lags)."""
    from sim_backend.lab.gym_env import GROUPS
    from sim_backend.lab.kmp.derive import CANONICAL_PHASE_OFFSETS
    from sim_backend.lab.source_log import load_source

    path, _, _ = load_source(str(source))
    pairs = LAGGED[gait][0] if gait in LAGGED else gait
    offsets = CANONICAL_PHASE_OFFSETS[pairs]
    phase = np.arange(256) / 256
    (r_lo, r_hi), (al_lo, al_hi) = robot.R_RANGE_M, robot.ALPHA_RANGE_RAD
    targets = []
    for legs in GROUPS[pairs]:
        r, alpha = path.polar(phase - offsets[legs[0]])
        targets += [2.0 * (r - r_lo) / (r_hi - r_lo) - 1.0, 2.0 * (alpha - al_lo) / (al_hi - al_lo) - 1.0]
    policy = PhasePolicy(gait, path.frequency_hz, np.zeros((len(targets), 1 + 2 * harmonics)))
    F = policy.features(phase)
    policy.W = np.linalg.lstsq(F, np.array(targets).T, rcond=None)[0].T
    return policy


# ------------------------------------------------------------------------------------------------- rollouts


def rollout(policy: PhasePolicy, robot_seed: int, steps: int, w_energy: float, around=None) -> float:
    """One episode's return on a randomised robot (drawn about the robot profile ``around``, if given)."""
    from sim_backend.lab.gym_env import StochEnv

    env = StochEnv(env_gait(policy.gait), max_steps=steps, w_energy=w_energy, reward_floor_m=0.0, randomise=True,
                   around=around)  # fmt: skip
    try:
        env.reset(seed=robot_seed)
        total, phase_step = 0.0, policy.frequency_hz / env.rate_hz
        actions = policy.actions(np.arange(steps) * phase_step)
        for a in actions:
            _, r, terminated, truncated, _ = env.step(a)
            total += r
            if terminated or truncated:
                break
        return total
    finally:
        env.close()


def _rollout_job(job) -> float:
    return rollout(*job)


def shipped_gait(policy: PhasePolicy, components: int = 4):
    """The policy as the robot would replay it: its cycle compressed to kMPs, one synergy."""
    from sim_backend.lab.kmp.pca import principal_kmps

    return principal_kmps(policy.joint_cycle(128), components)


def replay_speed(policy: PhasePolicy, k: int | None, seconds: float, around=None) -> tuple[float, bool]:
    """Forward speed (m/s) and whether it fell: the kMP replay through the whole runtime, on randomised robot
    ``k`` (None: the nominal robot), drawn about the robot profile ``around`` if given."""
    from sim_backend.backend import profile_options
    from sim_backend.lab.foot_path_search import walk_gait
    from sim_backend.lab.randomised import draw

    fit = shipped_gait(policy)
    if k is None:
        options = {} if around is None else profile_options(around)
    else:
        options = {"seed": k, **draw(np.random.default_rng(1000 + k), around)}
    s = walk_gait(fit.P, fit.S, fit.Z, policy.frequency_hz, seconds, **options)
    return s.speed_mps, s.fell


def _replay_job(job) -> tuple[float, bool]:
    return replay_speed(*job)


def robust_score(results: list[tuple[float, bool]]) -> dict:
    speeds = [s for s, _ in results]
    falls = sum(f for _, f in results)
    return {"median_mps": float(np.median(speeds)), "worst_mps": float(min(speeds)), "falls": int(falls),
            "score": float(np.median(speeds) + 0.5 * min(speeds) - 0.5 * falls)}  # fmt: skip


# ------------------------------------------------------------------------------------------------- learning


@dataclass
class ArsConfig:
    iterations: int = 150
    directions: int = 8
    top: int = 4
    step: float = 0.02
    noise: float = 0.03
    episode_steps: int = 1000
    w_energy: float = 0.005
    eval_every: int = 10
    eval_seconds: float = 20.0
    eval_robots: int = 6
    harmonics: int = 3


class Learner:
    def __init__(self, gait: str, out: Path, cfg: ArsConfig, seed: int, workers: int, source: Path, log=print,
                 around=None):  # fmt: skip
        self.gait, self.out, self.cfg, self.seed, self.workers, self.log = gait, out, cfg, seed, workers, log
        self.around = around  # a robot profile: every robot drawn about its robot
        self.start = warm_start(gait, source, cfg.harmonics)
        self.f0, self.shape = self.start.frequency_hz, self.start.W.shape
        self.theta = self.start.theta(self.f0)
        self.iteration = 0
        self.history: list[dict] = []
        self.best: dict | None = None  # {"theta", "iteration", ...robust score}
        self.resumed_at: int | None = None  # the checkpoint's iteration, when this run continued one

    def policy(self, theta: np.ndarray) -> PhasePolicy:
        return PhasePolicy.from_theta(self.gait, theta, self.f0, self.shape)

    # checkpoints: everything the next iteration needs (its random draws come from the seed and its number)
    def save_checkpoint(self) -> None:
        best = self.best or {}
        np.savez(self.out / "checkpoint.npz", theta=self.theta, iteration=self.iteration,
                 history=json.dumps(self.history), best=json.dumps({**best, "theta": list(best.get("theta", []))}),
                 seed=self.seed, gait=self.gait, settings=json.dumps(self._settings()))  # fmt: skip

    def _settings(self) -> dict:
        """What a resumed run must share with the one it continues (more iterations may be asked for)."""
        robot = {} if self.around is None else {"robot": self.around.source}
        return {k: v for k, v in asdict(self.cfg).items() if k != "iterations"} | robot

    def load_checkpoint(self) -> None:
        path = self.out / "checkpoint.npz"
        with np.load(path) as z:
            if str(z["gait"]) != self.gait or int(z["seed"]) != self.seed:
                raise InputError(f"{path}: a checkpoint of {z['gait']} seed {int(z['seed'])}, not {self.gait} "
                                 f"seed {self.seed}")  # fmt: skip
            if "settings" in z.files:  # (older checkpoints did not keep them)
                saved, now = json.loads(str(z["settings"])), self._settings()
                keys = [k for k in now if k in saved] + ["robot"]  # (the model's robot: no key)
                changed = sorted(k for k in keys if saved.get(k) != now.get(k))
                if changed:
                    was = ", ".join(f"--{k.replace('_', '-')} {saved.get(k, '(none)')} (now {now.get(k, '(none)')})"
                                    for k in changed)  # fmt: skip
                    raise InputError(f"{path}: --resume continues a run made with {was}: give the same, or another "
                                     "--out")  # fmt: skip
            self.theta, self.iteration = z["theta"], int(z["iteration"])
            self.history = json.loads(str(z["history"]))
            best = json.loads(str(z["best"]))
        self.best = {**best, "theta": np.array(best["theta"])} if best.get("theta") else None

    def evaluate(self, pool) -> dict:
        robots = EVAL_ROBOTS[: self.cfg.eval_robots]
        jobs = [(self.policy(self.theta), k, self.cfg.eval_seconds, self.around) for k in robots]
        return robust_score(pool.map(_replay_job, jobs))

    def step(self, pool) -> dict:
        cfg, it = self.cfg, self.iteration
        rng = np.random.default_rng([self.seed, it])
        deltas = rng.standard_normal((cfg.directions, self.theta.size))
        robots = rng.integers(2**31, size=cfg.directions).tolist()
        jobs = []
        for d, k in zip(deltas, robots, strict=True):
            for sign in (1.0, -1.0):
                jobs.append((self.policy(self.theta + sign * cfg.noise * d), k, cfg.episode_steps, cfg.w_energy,
                             self.around))  # fmt: skip
        returns = np.array(pool.map(_rollout_job, jobs)).reshape(cfg.directions, 2)
        order = np.argsort(-returns.max(axis=1), kind="stable")[: cfg.top]
        sigma = returns[order].std()
        if sigma > 0.0:
            grad = ((returns[order, 0] - returns[order, 1])[:, None] * deltas[order]).sum(axis=0)
            self.theta = self.theta + cfg.step / (cfg.top * sigma) * grad
        self.iteration += 1
        record = {
            "iteration": self.iteration,
            "reward_mean": float(returns.mean()),
            "reward_best": float(returns.max()),
            "frequency_hz": self.policy(self.theta).frequency_hz,
        }
        if self.iteration % cfg.eval_every == 0 or self.iteration == cfg.iterations:
            score = self.evaluate(pool)
            record["replay"] = score
            if self.best is None or score["score"] > self.best["score"]:
                self.best = {**score, "iteration": self.iteration, "theta": self.theta.copy()}
        self.history.append(record)
        return record

    def run(self, resume: bool) -> PhasePolicy:
        self.out.mkdir(parents=True, exist_ok=True)
        if resume and (self.out / "checkpoint.npz").exists():
            self.load_checkpoint()
            self.resumed_at = self.iteration
            self.log(f"resumed at iteration {self.iteration}")
        t0, first = time.monotonic(), self.iteration
        try:  # the workers leave Ctrl-C to this process (each had printed its own traceback)
            with mp.get_context("fork").Pool(self.workers, initializer=_leave_interrupts) as pool:
                if self.iteration == 0 and self.best is None:
                    score = self.evaluate(pool)
                    self.best = {**score, "iteration": 0, "theta": self.theta.copy()}
                    self.history.append({"iteration": 0, "replay": score})  # where learning starts from
                    self.log(f"start (the scripted foot path): replay {_fmt(score)}")
                while self.iteration < self.cfg.iterations:
                    record = self.step(pool)
                    self.save_checkpoint()
                    done = self.iteration - first
                    eta = (time.monotonic() - t0) / done * (self.cfg.iterations - self.iteration)
                    self.log(progress(record, self.cfg.iterations, time.monotonic() - t0, self.best, eta))
        except KeyboardInterrupt:
            self.log(f"interrupted at iteration {self.iteration}; the checkpoint is kept: run the same command with "
                     "--resume to go on")  # fmt: skip
            raise
        return self.policy(self.best["theta"])


def _fmt(score: dict) -> str:
    return f"median {score['median_mps']:.2f} m/s, worst {score['worst_mps']:.2f}, falls {score['falls']}"


def _leave_interrupts() -> None:
    """A rollout worker's start: Ctrl-C reaches the whole process group; the parent answers it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def progress(record: dict, total: int, elapsed_s: float, best: dict | None, eta_s: float | None = None) -> str:
    i = record["iteration"]
    bar = "#" * round(20 * i / total)
    line = f"[{bar:<20}] {i}/{total} reward {record['reward_mean']:.2f} (best {record['reward_best']:.2f})"
    if "replay" in record:
        line += f", replay {_fmt(record['replay'])}"
    if best is not None:
        line += f"; kept: iteration {best['iteration']}"
    return line + f", {elapsed_s / 60:.1f} min" + ("" if eta_s is None else f", ~{eta_s / 60:.1f} min to go")


# ------------------------------------------------------------------------------------------------ the ending


def plot_rewards(history: list[dict], path: Path, kept: int | None = None) -> Path | None:
    """The learning curve: each iteration's returns, and the replays the kept policy was chosen by (iteration 0:
    the starting foot path), with the kept iteration marked."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.ticker import MaxNLocator
    except ImportError:
        return None
    steps = [h for h in history if "reward_mean" in h]
    it = [h["iteration"] for h in steps]
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    a.plot(it, [h["reward_mean"] for h in steps], label="mean of the\niteration's rollouts")
    a.plot(it, [h["reward_best"] for h in steps], label="best rollout", alpha=0.6)
    a.set_ylabel("episode return")
    ev = [h for h in history if "replay" in h]
    b.plot([h["iteration"] for h in ev], [h["replay"]["median_mps"] for h in ev], "o-", label="median")
    b.plot([h["iteration"] for h in ev], [h["replay"]["worst_mps"] for h in ev], "s--", label="worst")
    b.set_ylabel("kMP replay speed (m/s)\non held-out robots")
    b.set_xlabel("ARS iteration")
    for ax in (a, b):
        if kept is not None:
            ax.axvline(kept, color="tab:green", lw=1.2, ls=":", label=f"kept: iteration {kept}")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)  # beside, covering nothing
    a.set_title("Learning: episode return, and the shipped replay on held-out robots")
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def parser() -> Parser:
    p = Parser(prog="stoch-pi learn", description=__doc__.split("\n\n")[0],
               formatter_class=argparse.ArgumentDefaultsHelpFormatter)  # fmt: skip
    add_arguments(p)
    return p


def main(argv: list[str] | None = None) -> int:
    return run(parser().parse_args(argv))


DEFAULT_SOURCE = Path("gaits/sources/trot.yaml")  # the checkout's (the wheel carries the library only)


def add_arguments(p: argparse.ArgumentParser) -> None:
    d = ArsConfig()
    p.add_argument("--gait", choices=GAITS, default="trot", help="which symmetry the actions share")
    p.add_argument("--out", type=output_dir, required=True, help="directory for the checkpoint, log, library, figure")
    p.add_argument("--iterations", type=int, default=d.iterations, help="ARS iterations")
    p.add_argument("--workers", type=int, default=max(1, mp.cpu_count()), help="rollout processes")
    p.add_argument("--robot", type=Path, metavar="PROFILE", help="learn on this robot (a stoch-robot/1 profile): "
                   "every rollout and replay on robots drawn about it, within its uncertainties")  # fmt: skip
    p.add_argument("--seed", type=int, default=0, help="the same seed gives the same policy")
    p.add_argument("--directions", type=int, default=d.directions, help="ARS directions per iteration")
    p.add_argument("--top", type=int, help=f"ARS: directions kept per update (default: {d.top}, or all the directions "
                   "if fewer)")  # fmt: skip
    p.add_argument("--episode-steps", type=int, default=d.episode_steps, help="steps per rollout (100 Hz)")
    p.add_argument("--eval-every", type=int, default=d.eval_every, help="iterations between replays")
    p.add_argument("--eval-seconds", type=float, default=d.eval_seconds, help="horizon of each replay")
    p.add_argument("--eval-robots", type=int, default=d.eval_robots, help="held-out randomised robots per replay")
    p.add_argument("--log-steps", type=int, default=4800, help="steps of the learned gait logged at the end")
    p.add_argument("--source", type=Path, default=DEFAULT_SOURCE, help="warm-start foot path")
    p.add_argument("--resume", action="store_true", help="continue from DIR/checkpoint.npz")


def run(args: argparse.Namespace) -> int:
    from sim_backend.lab.kmp.log import save_log

    for name in ("iterations", "workers", "directions", "episode_steps", "eval_every", "eval_robots", "log_steps"):
        if getattr(args, name) < 1:
            raise InputError(f"--{name.replace('_', '-')} must be at least 1, got {getattr(args, name)}")
    if args.top is None:  # --directions 2 alone had failed on --top's default of more than 2
        args.top = min(ArsConfig().top, args.directions)
    if not 1 <= args.top <= args.directions:
        raise InputError(f"--top must be in 1..{args.directions} (the directions), got {args.top}")
    if not (args.eval_seconds > 0.0):
        raise InputError(f"--eval-seconds must be positive, got {args.eval_seconds}")
    if not args.source.is_file() and args.source == DEFAULT_SOURCE:
        raise InputError(f"{DEFAULT_SOURCE}: the default warm-start foot path is in a checkout of stoch-pi, not in "
                         "an installed one: run learn from a checkout's top folder, or give --source FILE")  # fmt: skip
    if (args.out / "policy.json").exists() and not args.resume:
        raise InputError(f"{args.out}: holds a finished run (policy.json); give another --out, or --resume to go on "
                         "with it")  # fmt: skip
    cfg = ArsConfig(iterations=args.iterations, directions=args.directions, top=args.top,
                    episode_steps=args.episode_steps, eval_every=args.eval_every, eval_seconds=args.eval_seconds,
                    eval_robots=args.eval_robots)  # fmt: skip
    t0 = time.monotonic()
    around = load_profile(args.robot) if args.robot is not None else None
    learner = Learner(args.gait, args.out, cfg, args.seed, args.workers, args.source,
                      log=lambda m: print(m, file=sys.stderr, flush=True), around=around)  # fmt: skip
    policy = learner.run(args.resume)
    best = learner.best
    wall = round(time.monotonic() - t0, 1)
    prov = provenance(invoked_command(), args.seed, method="ARS V1-t", config=vars(cfg), workers=args.workers,
                      learn_wall_s=wall, resumed_at_iteration=learner.resumed_at, kept_iteration=best["iteration"],
                      replay={k: best[k] for k in ("median_mps", "worst_mps", "falls")})  # fmt: skip
    (args.out / "policy.json").write_text(json.dumps({**policy.as_dict(), "provenance": prov}, indent=1) + "\n")
    from sim_backend.lab.source_log import record_cycle
    from stoch_pi.periodic import PeriodicTable

    t, q, q_meas, summary = record_cycle(PeriodicTable(policy.joint_cycle(128)), policy.frequency_hz, args.log_steps)
    log_path = args.out / f"{args.gait}_log.npz"
    save_log(log_path, t, q, q_measured=q_meas, provenance=np.array(json.dumps({**prov, "walk": summary.as_dict()})))
    figure = plot_rewards(learner.history, args.out / "reward.png", kept=best["iteration"])
    library = args.out / "library.yaml"
    from sim_backend.lab.kmp.cli import main as kmp_main

    extract = ["extract", str(log_path), "--components", "4", "--gait-name", args.gait, "--out", str(library)]
    if kmp_main(extract) != 0:
        raise InputError(f"{log_path}: the learned gait's log did not extract (see above)")
    print(f"{args.out}: learned {args.gait} at {policy.frequency_hz:.2f} Hz in {wall / 60:.1f} min, kept iteration "
          f"{best['iteration']} ({_fmt(best)} on held-out robots); {log_path.name}, {library.name}"
          + (f", {figure.name}" if figure else ""))  # fmt: skip
    return 0
