"""Build a gait library from nothing but the simulated robot: every step a command of the project.

    stoch-pi build-library --seed 0 --out-dir build/gaits      # the shipped one: --out-dir gaits

1. ``stoch-pi search-foot-path``   a scripted trot foot path, judged through 4 kMPs over 10 s -> sources/trot.yaml
   (``--skip-search``: start from the committed gaits/sources/trot.yaml instead)
2. ``stoch-pi learn``       ARS from that foot path (the learned trot), ending in 4800 logged ticks of it
   -> sources/learned-trot/ (policy, checkpoint, reward curve, trot_log.npz); and a learned bound and gallop
   (``LEARNED``) -> sources/learned-bound/, sources/learned-gallop/
3. ``stoch-pi kmp extract``  kMPs, the trot, plain phase-shifted derived gaits -> sources/phase_shifted.yaml
4. ``stoch-pi reshape``  each derived gait reshaped until it walks -> sources/<gait>.yaml (the bound and the
   gallop from the learned ones' cycles over the trot's kMPs, ``--cycle-from``, their synergies then searched,
   ``SYNERGY``; the walk's and the pace's searched from their shapes' files, sources/<gait>-shape.yaml,
   ``REFINED``), and the paper's two modified trots, the trot's own end-point paths reshaped (a longer stride, a
   higher step: ``MODIFIED``)
5. ``stoch-pi kmp extract``  again, with the reshaped derive specs -> stoch.yaml
6. every gait walked 10 s in simulation; a gait that falls is left out of the library, and said so.
7. ``stoch-pi search-turning``  turning synergies, turning response and speed curve, a gait a step -> stoch.yaml
   (some with their own seed or flags: ``STEERING_SEED_OFFSET``, ``STEERING_FLAGS``; some synergies searched
   again, longer: ``STEERING_AGAIN``)
8. ``stoch-pi bench-randomised --record``  each gait's nominal 60 s speed and its figures over 20 randomised robots

Nothing is written outside ``--out-dir``, which must be given: the tracked ``gaits/`` only when named. Each
command's time is printed after it. ``--scale miniature`` runs the same chain in half a minute (``Scale``).
The full build takes hours: ``--resume`` continues one that was stopped, from the first step it had not
finished (an interrupted ``learn`` from its checkpoint), to the same library (``Ledger``).
"""

from __future__ import annotations

import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from stoch_pi.cli import Parser, output_dir
from stoch_pi.errors import InputError
from stoch_pi.fileio import write_atomic
from stoch_pi.gait_file import load_library

DERIVED = ("walk", "pace", "bound", "gallop")
LEARNED = {"bound": 150, "gallop": 450}  # derived gaits reshaped from a gait learned on its own (ARS iterations):
# the trot's kMPs phase-shifted into them made no headway; a separately learned gait's cycle over them does
OWN_FOOTFALLS = {"gallop"}  # reshaped about the learned cycle's own footfalls (``reshape --own-footfalls``): the
# learned gallop's hind legs fall beyond the canonical phases' search range
POSTURE = {g: "knee_bias_rad=-0.15:0.15" for g in LEARNED}  # near the trot's posture: switches from it blend the
# posture in one cycle
SYNERGY = {"bound": 40, "gallop": 40}  # iterations of the synergy search after the shape's (a shape alone scales
# and shifts a cycle but cannot change its form)
REFINED = {g: (16, 0.04) for g in ("walk", "pace")}  # a synergy search from the shape's own file (``reshape
# --from-spec``, iterations and span): a narrow span, as a wide one found nothing better than the shape
STEERING_SEED_OFFSET = {"bound": 1, "gallop": 1}  # turning searched with the next seed: seed 0's could not turn
# these both ways
STEERING_FLAGS = {g: ("--seconds", "8", "--robots", "100") for g in ("trot", "pace")}  # turning searches on the
# settings these gaits were first steered with (the tool's defaults are 12 s walks on robots 100, 101)
STEERING_AGAIN = {  # then searched again for 16 iterations, the others kept (``again_flags``): after 8 these arcs
    # turned too little (the walk is lopsided, and its right arc starts from its left's mirror)
    "walk": ("--search", "right_arc", "--iterations", "16"),
    "pace": ("--search", "left_arc,right_arc", "--iterations", "16"),
}
MODIFIED = {  # the paper's modified trots 1 and 2: the trot reshaped within these ranges
    "trot-long": "hip_amplitude=1.15:1.6",  # a longer stride: the hips swing at least 15 % further
    "trot-high": "knee_amplitude=1.2:1.6",  # a higher step: the knees fold at least 20 % more
}


@dataclass(frozen=True)
class Scale:
    """How hard each step works, as flags added to its command: ``full`` (each tool's defaults) builds the
    shipped library; ``miniature`` runs every tool of the chain in about half a minute, to test the chain and its
    determinism (its gaits barely walk; its turning is searched for the trot and the walk: each gait's costs ~15 s)."""

    search: tuple[str, ...] = ("--iterations", "14", "--population", "32", "--elites", "8")
    learn: tuple[str, ...] = ()
    learn_iterations: int | None = None  # every learned gait's (default: --iterations, and LEARNED's)
    reshape: tuple[str, ...] = ()
    synergy_iterations: int | None = None  # every SYNERGY and REFINED gait's (default: theirs)
    verify_seconds: float = 10.5
    steering: tuple[str, ...] = ()
    steered: tuple[str, ...] | None = None  # the gaits given turning (default every one)
    randomised: tuple[str, ...] = ()


def _flags(text: str) -> tuple[str, ...]:
    return tuple(text.split())


_TINY = "--workers 1 --elites 2"
SCALES = {
    "full": Scale(),
    "miniature": Scale(
        search=_flags(f"--iterations 1 --population 3 {_TINY} --seconds 1"),
        learn=_flags(
            "--directions 1 --top 1 --episode-steps 20 --eval-every 1 --eval-seconds 0.5 --eval-robots 1 "
            "--log-steps 300 --workers 1"
        ),
        learn_iterations=1,
        reshape=_flags(f"--iterations 1 --population 3 {_TINY} --seconds 1"),
        synergy_iterations=1,
        verify_seconds=1.0,
        # the fewest that find a spin within the servo limits from where the search starts (fewer fail clearly)
        steering=_flags(f"--iterations 2 --population 6 {_TINY} --seconds 2.6 --measure-seconds 2.6 --robots="),
        steered=("trot", "walk"),
        randomised=_flags("--trials 1 --seconds 1 --nominal-seconds 1 --nudges 0 --workers 1"),
    ),
}


class Ledger:
    """The steps a build has finished, a command a line in ``OUT/build-steps.txt`` (gone when the build is
    done), so that ``--resume`` skips them. Only the finished steps it starts with: once a step runs again, every
    later one does too, since its input may have changed."""

    def __init__(self, out_dir: Path, resume: bool):
        self.path = out_dir / "build-steps.txt"
        self.done = self.path.read_text().splitlines() if resume and self.path.exists() else []
        self.finished: list[str] = []
        self.skipping = resume  # still within the steps an earlier run finished

    def run(self, *args: str) -> None:
        """Run a command, unless a resumed build had finished it; the first one it had not finished, if an
        interrupted ``learn``, continues from its checkpoint (to the same policy)."""
        out = Path(args[args.index("--out") + 1]) if "learn" in args and "--out" in args else None
        resumed = (*args, "--resume") if self.skipping and out and (out / "checkpoint.npz").exists() else args
        line = " ".join(("python", *args[1:])) if args[0] == sys.executable else " ".join(args)
        self.step(line, lambda: self._run(line, resumed))

    @staticmethod
    def _run(line: str, args) -> None:
        if subprocess.run(args).returncode != 0:  # its own output says why, above
            raise InputError(f"the build stopped at a failed step ({line}): fix what it said and run the same "
                             "command with --resume to go on from that step")  # fmt: skip

    def step(self, line: str, action) -> None:
        if self.skipping and self.done[len(self.finished) : len(self.finished) + 1] == [line]:
            print(f"$ {line}  (finished by an earlier run)", flush=True)
        else:
            self.skipping = False
            self._save()  # what follows is no longer done
            print(f"$ {line}", flush=True)
            t0 = time.monotonic()
            action()
            print(f"({time.monotonic() - t0:.1f} s)", flush=True)
        self.finished.append(line)
        self._save()

    def _save(self) -> None:
        write_atomic(self.path, "".join(f"{d}\n" for d in self.finished))  # a stop mid-write leaves the old one

    def close(self) -> None:
        self.path.unlink(missing_ok=True)


def parser() -> Parser:
    p = Parser(prog="stoch-pi build-library", description=__doc__.split("\n\n")[0])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out-dir", type=output_dir, required=True, help="where the library and its sources go")
    p.add_argument("--skip-search", action="store_true", help="warm-start from the committed trot foot path")
    p.add_argument("--iterations", type=int, default=150, help="ARS iterations of the trot (default 150)")
    p.add_argument("--scale", choices=sorted(SCALES), default="full",
                   help="full (default): the shipped library; miniature: every step, in half a minute")  # fmt: skip
    p.add_argument("--resume", action="store_true", help="continue a build that was stopped, where it stopped")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    scale = SCALES[args.scale]
    py = sys.executable
    src = args.out_dir / "sources"
    earlier = [str(d) for d in (src / f"learned-{g}" for g in ("trot", *LEARNED)) if (d / "policy.json").exists()]
    if earlier and not args.resume:  # (learn would refuse to overwrite each, a step at a time)
        raise InputError(f"{args.out_dir}: holds an earlier build's learned gaits ({', '.join(earlier)}): --resume "
                         "goes on with that build; to build again from scratch, remove them first")  # fmt: skip
    src.mkdir(parents=True, exist_ok=True)
    ledger = Ledger(args.out_dir, args.resume)
    run = ledger.run
    seed = str(args.seed)
    foot_path = Path("gaits/sources/trot.yaml") if args.skip_search else src / "trot.yaml"
    if not args.skip_search:
        run(py, "-m", "stoch_pi", "search-foot-path", "--seed", seed, *scale.search, "--out", str(foot_path))
    learned = src / "learned-trot"
    for gait, iterations in {"trot": args.iterations, **LEARNED}.items():
        run(py, "-m", "stoch_pi", "learn", "--gait", gait, "--seed", seed,
            "--iterations", str(scale.learn_iterations or iterations), "--source", str(foot_path), *scale.learn,
            "--out", str(src / f"learned-{gait}"))  # fmt: skip
    extract = [py, "-m", "stoch_pi", "kmp", "extract", str(learned / "trot_log.npz"), "--components", "4"]
    first = str(src / "phase_shifted.yaml")
    run(*extract, "--out", first, "--derive", ",".join(DERIVED))
    for gait in DERIVED:
        own = ["--cycle-from", f"{src / f'learned-{gait}' / 'library.yaml'}:{gait}"] if gait in LEARNED else []
        own += ["--own-footfalls"] if gait in OWN_FOOTFALLS else []
        posture = ["--bound", POSTURE[gait]] if gait in POSTURE else []
        synergy = ["--synergy-iterations", str(scale.synergy_iterations or SYNERGY[gait])] if gait in SYNERGY else []
        shape = src / (f"{gait}-shape.yaml" if gait in REFINED else f"{gait}.yaml")
        run(py, "-m", "stoch_pi", "reshape", first, "--gait", gait, *own, *posture, *synergy, "--seed", seed,
            *scale.reshape, "--out", str(shape))  # fmt: skip
        if gait in REFINED:
            iterations, span = REFINED[gait]
            run(py, "-m", "stoch_pi", "reshape", first, "--gait", gait, "--from-spec", str(shape),
                "--synergy-iterations", str(scale.synergy_iterations or iterations), "--synergy-span", str(span),
                "--seed", seed, *scale.reshape, "--out", str(src / f"{gait}.yaml"))  # fmt: skip
    for name, bound in MODIFIED.items():
        run(py, "-m", "stoch_pi", "reshape", first, "--gait", "trot", "--name", name, "--bound", bound,
            "--seed", seed, *scale.reshape, "--out", str(src / f"{name}.yaml"))  # fmt: skip
    out = args.out_dir / "stoch.yaml"
    specs = [arg for g in (*DERIVED, *MODIFIED) for arg in ("--derive-spec", str(src / f"{g}.yaml"))]
    run(*extract, "--out", str(out), *specs)
    ledger.step(f"verify {out} {scale.verify_seconds:g}", lambda: verify(out, scale.verify_seconds))
    steer = [py, "-m", "stoch_pi", "search-turning", str(out), "--out", str(out)]
    names = [g for g in load_library(out).names() if scale.steered is None or g in scale.steered]
    for gait in names:  # a step each (a gait's search is its own), so a stopped build resumes at the gait; the
        # scale's flags last: a miniature build overrides a gait's own
        run(*steer, *STEERING_FLAGS.get(gait, ()), *scale.steering, "--gaits", gait,
            "--seed", str(args.seed + STEERING_SEED_OFFSET.get(gait, 0)))  # fmt: skip
    for gait in (g for g in STEERING_AGAIN if g in names):
        run(*steer, *again_flags(gait), *scale.steering, "--gaits", gait,
            "--seed", str(args.seed + STEERING_SEED_OFFSET.get(gait, 0)))  # fmt: skip
    run(py, "-m", "stoch_pi", "bench-randomised", str(out), "--record", *scale.randomised)
    ledger.close()
    return 0


def again_flags(gait: str) -> tuple[str, ...]:
    """A turning searched again: the gait's ``STEERING_FLAGS`` and then its ``STEERING_AGAIN`` entry, whose flags
    win where both give one (an option's last value is the one the tool takes)."""
    return (*STEERING_FLAGS.get(gait, ()), *STEERING_AGAIN[gait])


def verify(path: Path, seconds: float) -> None:
    """Walk every gait ``seconds``; rewrite the library without the ones that fall."""
    from sim_backend.lab.foot_path_search import walk_gait

    lib = load_library(path)
    fell = []
    for gait in list(lib):
        s = walk_gait(lib.kmps.P, gait.S, gait.Z, gait.frequency_hz, seconds)
        print(f"{gait.name:8s} {gait.frequency_hz:.2f} Hz: {s.as_dict()}", flush=True)
        if s.fell:
            fell.append(gait.name)
            del lib.gaits[gait.name]
    if fell:
        lib.provenance["left_out"] = {name: "fell within 10 s in simulation" for name in fell}
        lib.save(path)
        print(f"left out (fell): {', '.join(fell)}")
