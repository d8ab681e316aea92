"""Build a gait library from nothing but the simulated robot: every step a command of the project.

    python -m sim_backend.build_gaits --seed 0 --out-dir build/gaits      # the shipped one: --out-dir gaits

1. ``sim_backend.search``   a scripted trot foot path, judged through 4 kMPs over 10 s -> sources/trot.yaml
   (``--skip-search``: start from the committed gaits/sources/trot.yaml instead)
2. ``stoch-pi learn``       ARS from that foot path (the learned trot), ending in 4800 logged ticks of it
   -> sources/learned-trot/ (policy, checkpoint, reward curve, trot_log.npz); and a learned bound and gallop
   (``LEARNED``) -> sources/learned-bound/, sources/learned-gallop/
3. ``stoch-pi kmp extract``  kMPs, the trot, plain phase-shifted derived gaits -> sources/phase_shifted.yaml
4. ``sim_backend.reshape``  each derived gait reshaped until it walks -> sources/<gait>.yaml (the bound and the
   gallop from the learned ones' cycles over the trot's kMPs: ``--cycle-from``), and the paper's two modified
   trots, the trot's own end-point paths reshaped (a longer stride, a higher step: ``MODIFIED``)
5. ``stoch-pi kmp extract``  again, with the reshaped derive specs -> stoch.yaml
6. every gait walked 10 s in simulation; a gait that falls is left out of the library, and said so.
7. ``sim_backend.steering``  turning synergies, turning response and speed curve for every gait -> stoch.yaml
8. ``sim_backend.randomised --record``  each gait's nominal 60 s speed and its figures over 20 randomised robots

Nothing is written outside ``--out-dir``, which must be given: the tracked ``gaits/`` only when named.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from stoch_pi.gait import load_library

DERIVED = ("walk", "pace", "bound", "gallop")
LEARNED = {"bound": 150, "gallop": 150}  # derived gaits reshaped from a gait learned on its own (ARS iterations):
# the learned trot's kMPs phase-shifted into a bound or a gallop made no headway (0.08 and 0.00 m/s); the
# separately learned gait's cycle over them does
POSTURE = {g: "knee_bias_rad=-0.15:0.15" for g in LEARNED}  # near the trot's posture: a bound whose knees folded
# 23 deg more fell in 5 of 12 switches from the trot (the posture is blended in one cycle)
STEERING_SEED_OFFSET = {"bound": 1, "gallop": 1}  # the turning searches restarted with the next seed: seed 0's
# gave the gallop a right arc that turned left at u = -0.25 (its measured cap 0: no right turn at all) and the
# bound a cap of 4.5 deg/s; the next seed's turn both ways, capped at 5.9 and 6.2 deg/s
MODIFIED = {  # the paper's modified trots 1 and 2: the trot reshaped within these ranges
    "trot-long": "hip_amplitude=1.15:1.6",  # a longer stride: the hips swing at least 15 % further
    "trot-high": "knee_amplitude=1.2:1.6",  # a higher step: the knees fold at least 20 % more
}


def _run(*args: str) -> None:
    print("$", " ".join(args), flush=True)
    subprocess.run(args, check=True)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sim_backend.build_gaits", description=__doc__.split("\n\n")[0])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out-dir", type=Path, required=True, help="where the library and its sources go")
    p.add_argument("--skip-search", action="store_true", help="warm-start from the committed trot foot path")
    p.add_argument("--iterations", type=int, default=150, help="ARS iterations of the trot (default 150)")
    args = p.parse_args(argv)
    py = sys.executable
    src = args.out_dir / "sources"
    src.mkdir(parents=True, exist_ok=True)
    seed = str(args.seed)
    foot_path = Path("gaits/sources/trot.yaml") if args.skip_search else src / "trot.yaml"
    if not args.skip_search:
        _run(py, "-m", "sim_backend.search", "--seed", seed, "--iterations", "14", "--population", "32",
             "--elites", "8", "--out", str(foot_path))  # fmt: skip
    learned = src / "learned-trot"
    _run(py, "-m", "stoch_pi", "learn", "--gait", "trot", "--seed", seed, "--iterations", str(args.iterations),
         "--source", str(foot_path), "--out", str(learned))  # fmt: skip
    for gait, iterations in LEARNED.items():
        _run(py, "-m", "stoch_pi", "learn", "--gait", gait, "--seed", seed, "--iterations", str(iterations),
             "--source", str(foot_path), "--out", str(src / f"learned-{gait}"))  # fmt: skip
    extract = [py, "-m", "stoch_pi", "kmp", "extract", str(learned / "trot_log.npz"), "--components", "4"]
    first = str(src / "phase_shifted.yaml")
    _run(*extract, "--out", first, "--derive", ",".join(DERIVED))
    for gait in DERIVED:
        own = ["--cycle-from", f"{src / f'learned-{gait}' / 'library.yaml'}:{gait}"] if gait in LEARNED else []
        posture = ["--bound", POSTURE[gait]] if gait in POSTURE else []
        _run(py, "-m", "sim_backend.reshape", first, "--gait", gait, *own, *posture, "--seed", seed,
             "--out", str(src / f"{gait}.yaml"))  # fmt: skip
    for name, bound in MODIFIED.items():
        _run(py, "-m", "sim_backend.reshape", first, "--gait", "trot", "--name", name, "--bound", bound,
             "--seed", seed, "--out", str(src / f"{name}.yaml"))  # fmt: skip
    out = args.out_dir / "stoch.yaml"
    specs = [arg for g in (*DERIVED, *MODIFIED) for arg in ("--derive-spec", str(src / f"{g}.yaml"))]
    _run(*extract, "--out", str(out), *specs)
    verify(out)
    steer = [py, "-m", "sim_backend.steering", str(out), "--out", str(out)]
    names = load_library(out).names()
    _run(*steer, "--gaits", ",".join(g for g in names if g not in STEERING_SEED_OFFSET), "--seed", seed)
    for gait, offset in STEERING_SEED_OFFSET.items():
        if gait in names:
            _run(*steer, "--gaits", gait, "--seed", str(args.seed + offset))
    _run(py, "-m", "sim_backend.randomised", str(out), "--record")
    return 0


def verify(path: Path) -> None:
    """Walk every gait 10 s; rewrite the library without the ones that fall."""
    from sim_backend.search import walk_gait

    lib = load_library(path)
    fell = []
    for gait in list(lib):
        s = walk_gait(lib.kmps.P, gait.S, gait.Z, gait.frequency_hz, 10.5)
        print(f"{gait.name:8s} {gait.frequency_hz:.2f} Hz: {s.as_dict()}", flush=True)
        if s.fell:
            fell.append(gait.name)
            del lib.gaits[gait.name]
    if fell:
        lib.provenance["left_out"] = {name: "fell within 10 s in simulation" for name in fell}
        lib.save(path)
        print(f"left out (fell): {', '.join(fell)}")


if __name__ == "__main__":
    raise SystemExit(main())
