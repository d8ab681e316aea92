"""Every shipped gait on many robots that differ from the model, through the whole runtime (safety included):
faults, falls and speed per gait. A gait, or a safety check, is judged here, never by one nominal run.

    python -m sim_backend.randomised --trials 20 --seconds 20

Each trial (seeded: trial k of any run is the same robot) draws servo gains kp and kd x0.6..1.4, foot friction
x0.5..1.0, a payload of 0..0.45 kg (15 % of 3 kg), a calibration off by +-3 deg per joint, a start pose +-5 deg
per joint and 0.3 deg of encoder noise.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses

import numpy as np

from sim_backend.backend import SimBackend
from sim_backend.model import StochSpec
from sim_backend.servo import ServoModel
from stoch_pi.control.controller import Controller, Mode
from stoch_pi.control.loop import Runtime
from stoch_pi.control.odometry import TruthTracker
from stoch_pi.data import default_gait_library
from stoch_pi.gait import load_library


def draw(rng: np.random.Generator) -> dict:
    """One robot that differs from the model, as SimBackend options (the draws in a fixed order: a robot
    number stays the same robot)."""
    servo = ServoModel(kp=30.0 * rng.uniform(0.6, 1.4), kd=0.12 * rng.uniform(0.6, 1.4))
    spec = dataclasses.replace(StochSpec(), foot_friction=0.8 * rng.uniform(0.5, 1.0))
    payload, start = rng.uniform(0.0, 0.45), rng.uniform(-1, 1, 8) * np.radians(5)
    offsets = rng.uniform(-1, 1, 8) * np.radians(3)  # drawn last: the earlier draws stay what they were
    return dict(servo=servo, spec=spec, payload_kg=payload, initial_q=start, encoder_noise_rad=np.radians(0.3),
                calibration_error_rad=offsets)  # fmt: skip


def robot(k: int) -> SimBackend:
    return SimBackend(rate_hz=100.0, seed=k, **draw(np.random.default_rng(1000 + k)))


def trial(library, gait: str, k: int, seconds: float) -> tuple[list[str], bool, float]:
    backend = robot(k)
    truth = TruthTracker(backend)
    rt = Runtime(backend, Controller(library, gait), observers=[lambda *_: truth.after_tick()])
    rt.controller.request_mode(Mode.WALK)
    with backend:
        rt.run(seconds)
    return [f.kind for f in rt.safety.faults], truth.fell, truth.distance() / seconds


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sim_backend.randomised", description=__doc__.split("\n\n")[0])
    p.add_argument("--trials", type=int, default=20)
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--gaits", default="", help="comma-separated (default: every shipped gait)")
    args = p.parse_args(argv)
    library = load_library(default_gait_library())
    for gait in [g for g in args.gaits.split(",") if g] or library.names():
        kinds: collections.Counter[str] = collections.Counter()
        falls, speeds = 0, []
        for k in range(args.trials):
            faults, fell, speed = trial(library, gait, k, args.seconds)
            kinds.update(faults)
            falls += fell
            speeds.append(speed)
        print(f"{gait:<7} {args.trials} trials x {args.seconds:g} s: faults {dict(kinds) or 'none'}, falls {falls}, "
              f"speed median {np.median(speeds):.2f}, worst {min(speeds):.2f} m/s", flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
