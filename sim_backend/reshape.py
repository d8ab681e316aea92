"""Reshape a derived gait until it walks: the paper's "modify Q_s" step, done by search instead of by hand.

    python -m sim_backend.reshape gaits/stoch.yaml --gait bound --seed 0 --out gaits/sources/bound.yaml

A plain phase shift of the trot, projected back onto the trot's kMPs, is often not a gait that walks (the
projection distorts it). The paper reshaped such gaits "in small amounts" by hand and named optimisation as
the better way; this searches (cross-entropy, full 10 s horizon) over the frequency scale, the hip and knee
amplitudes, the hip and knee posture biases and small changes (+-0.1 cycle) of three legs' footfall phases.
The result is still a synergy over the same kMPs. It is written as a derive spec (``stoch-derive/1``) that
``stoch-pi kmp extract --derive-spec`` applies.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time
from dataclasses import dataclass

import numpy as np

from sim_backend.search import INFEASIBLE, Scored, cross_entropy, judge
from stoch_pi import robot
from stoch_pi.fileio import dump_yaml, invoked_command, provenance, write_atomic
from stoch_pi.gait import load_library
from stoch_pi.kmp.derive import CANONICAL_PHASE_OFFSETS, DeriveSpec, spec_to_dict
from stoch_pi.kmp.extract import derived_gait


@dataclass
class ReshapeProblem:
    P: np.ndarray
    source_cycle: np.ndarray
    source_offsets: dict[str, float]
    source_frequency_hz: float
    source_name: str
    gait: str
    seconds: float
    names = ("frequency_scale", "hip_amplitude", "knee_amplitude", "hip_bias_rad", "knee_bias_rad", "RF", "LH", "RH")
    lower = np.array([0.5, 0.4, 0.4, -0.3, -0.4, -0.1, -0.1, -0.1])
    upper = np.array([1.3, 1.6, 1.6, 0.3, 0.4, 0.1, 0.1, 0.1])

    def start(self) -> np.ndarray:
        return np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0])

    def decode(self, x: np.ndarray) -> DeriveSpec:
        base = CANONICAL_PHASE_OFFSETS[self.gait]
        offsets = {"LF": base["LF"]} | {
            leg: (base[leg] + float(d)) % 1.0 for leg, d in zip(self.names[5:], x[5:], strict=True)
        }
        return DeriveSpec(
            name=self.gait,
            phase_offsets=offsets,
            frequency_scale=float(x[0]),
            hip_amplitude=float(x[1]),
            knee_amplitude=float(x[2]),
            hip_bias_rad=float(x[3]),
            knee_bias_rad=float(x[4]),
            description=f"{self.gait} derived from {self.source_name}: phase shifts, reshaped by sim_backend.reshape",
        )

    def evaluate(self, x: np.ndarray) -> Scored:
        spec = self.decode(x)
        gait = derived_gait(
            self.P, self.source_cycle, self.source_offsets, self.source_frequency_hz, spec, self.source_name
        )
        q = gait.table.knots()
        if not robot.within_limits(q).all():
            return Scored(INFEASIBLE, None, ["joint limits exceeded"])
        scored = judge(self.P, gait.S, gait.Z, gait.frequency_hz, self.seconds)
        scored.summary["frequency_hz"] = round(gait.frequency_hz, 4)
        return scored


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sim_backend.reshape", description=__doc__.split("\n\n")[0])
    p.add_argument("library", help="gait library with the source gait (its reference cycle) and the kMPs")
    p.add_argument("--gait", required=True, choices=sorted(set(CANONICAL_PHASE_OFFSETS) - {"trot"}))
    p.add_argument("--source", default="trot", help="the library's source gait (default trot)")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--iterations", type=int, default=10)
    p.add_argument("--population", type=int, default=24)
    p.add_argument("--elites", type=int, default=6)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=max(1, mp.cpu_count()))
    p.add_argument("--out", required=True)
    args = p.parse_args(argv)
    lib = load_library(args.library)
    src = lib[args.source]
    problem = ReshapeProblem(
        lib.kmps.P, src.reference_cycle, src.phase_offsets, src.frequency_hz, args.source, args.gait, args.seconds
    )
    t0 = time.monotonic()
    x, scored = cross_entropy(problem, args.iterations, args.population, args.elites, args.seed, args.workers)
    record = {
        "format": "stoch-derive/1",
        "derive": [spec_to_dict(problem.decode(x))],
        "evaluation": {"score": scored.score, **(scored.summary or {}), "horizon_s": args.seconds},
        "provenance": provenance(
            invoked_command(),
            args.seed,
            library=args.library,
            search_wall_s=round(time.monotonic() - t0, 1),
            method=f"cross-entropy, {args.iterations} iterations x {args.population}, {args.elites} elites",
        ),
    }
    write_atomic(args.out, dump_yaml(record), header="# a reshaped derived gait found by sim_backend.reshape\n")
    print(f"{args.out}: {scored.summary}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
