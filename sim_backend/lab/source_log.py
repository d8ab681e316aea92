"""Record a scripted source gait in simulation as a joint-angle log for the kMP pipeline.

    stoch-pi log-source gaits/sources/trot.yaml --steps 4800 --out runs/trot.npz

The paper records 4800 steps of the learned gait's joint angles in simulation. The log's ``q`` is the joint
angles the source gait *commanded* at each control tick (what a policy outputs, and what the robot will be
commanded on replay); ``q_measured`` holds what the simulated encoders measured (servo lag and contact
included). Replaying the measured angles as commands would add the servo lag twice: in a trial here the
measured-angle kMPs walked 0.31 m/s against 0.52 m/s for the commanded ones. The log is the ``.npz`` form
``stoch-pi kmp extract`` reads (it uses ``q``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sim_backend.lab.kmp.log import save_log
from sim_backend.lab.scripted import FootPath
from stoch_pi import robot
from stoch_pi.cli import Parser, output_file
from stoch_pi.errors import InputError
from stoch_pi.fileio import invoked_command, load_yaml, provenance
from stoch_pi.hal.base import Command
from stoch_pi.periodic import PeriodicTable


def load_source(path: str) -> tuple[FootPath, dict[str, float], dict]:
    data = load_yaml(path, "foot path")
    if data.get("format") != "stoch-foot-path/1":
        raise InputError(f"{path}: format: expected 'stoch-foot-path/1', got {data.get('format')!r}")
    try:
        return FootPath(**data["foot_path"]), dict(data["phase_offsets"]), data
    except (KeyError, TypeError) as exc:
        raise InputError(f"{path}: foot_path/phase_offsets: {exc}") from None


def record(path: FootPath, offsets: dict[str, float], steps: int, rate_hz: float, seed: int):
    path.check(offsets)
    return record_cycle(PeriodicTable(path.joint_cycle(offsets)), path.frequency_hz, steps, rate_hz, seed)


def record_cycle(cycle: PeriodicTable, frequency_hz: float, steps: int, rate_hz: float = 100.0, seed: int = 0):
    """``steps`` ticks of a joint cycle on the nominal robot: times, commanded and measured angles, summary."""
    from sim_backend.backend import SimBackend
    from sim_backend.lab.evaluate import GaitMetrics

    t = np.arange(steps) / rate_hz
    q = np.empty((steps, robot.N_JOINTS))
    q_meas = np.empty_like(q)
    with SimBackend(rate_hz=rate_hz, initial_q=cycle(0.0), encoder_counts=None, seed=seed) as b:
        metrics = GaitMetrics(b, settle_s=0.5)
        for k in range(steps):
            q_meas[k] = b.read().q
            q[k] = cycle(frequency_hz * t[k])
            b.write(Command(q=q[k]))
            metrics.after_tick(q[k])
        return t, q, q_meas, metrics.summary()


def parser() -> Parser:
    p = Parser(prog="stoch-pi log-source", description=__doc__.split("\n\n")[0])
    p.add_argument("source", type=Path, help="foot path YAML written by stoch-pi search-foot-path")
    p.add_argument("--steps", type=int, default=4800, help="control ticks to record (default 4800, the paper's)")
    p.add_argument("--rate", type=float, default=100.0, help="control rate, Hz")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=output_file, required=True)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    path, offsets, _ = load_source(args.source)
    t, q, q_meas, summary = record(path, offsets, args.steps, args.rate, args.seed)
    prov = provenance(invoked_command(), args.seed, source=str(args.source), walk=summary.as_dict())
    save_log(args.out, t, q, q_measured=q_meas, provenance=np.array(json.dumps(prov)))
    print(f"{args.out}: {args.steps} steps, {json.dumps(summary.as_dict())}")
    return 0
