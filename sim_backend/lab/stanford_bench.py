"""The whole tick beside StanfordQuadruped's (Pupper's) ``Controller.run``, timed side by side in one process.

Theirs: one trot step at 0.2 m/s forward (gait scheduler, swing and stance feet, body tilt correction, inverse
kinematics of four legs). Ours: ``stoch-pi bench``'s ``tick_us_p50``, the whole ``Runtime.tick`` with telemetry
on the null backend, walking and turning, a gait switch under way about half of the time. The two alternate a
chunk at a time, so the machine's mood of the moment hits both alike; the ratio is of the medians.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from stoch_pi.bench import TICK_CHUNK, SwitchingWalk, walking_runtime
from stoch_pi.cli import Parser
from stoch_pi.errors import InputError

CLONE = "git clone https://github.com/stanfordroboticsclub/StanfordQuadruped"


def parser() -> Parser:
    p = Parser(prog="stoch-pi bench-stanford", description=__doc__.split("\n\n")[0])
    p.add_argument("checkout", type=Path, help=f"a StanfordQuadruped checkout ({CLONE})")
    p.add_argument("--repeats", type=int, default=5, help="runs per figure; the median is reported")
    p.add_argument("--ticks", type=int, default=5000, help="ticks (and their steps) timed per run")
    return p


def _their_controller(checkout: Path):
    if not (checkout / "src" / "Controller.py").is_file():
        raise InputError(f"{checkout}: not a StanfordQuadruped checkout (no src/Controller.py; {CLONE})")
    sys.path.insert(0, str(checkout))
    try:
        from pupper.Config import Configuration
        from pupper.Kinematics import four_legs_inverse_kinematics
        from src.Command import Command
        from src.Controller import Controller
        from src.State import BehaviorState, State
    except ModuleNotFoundError as exc:
        raise InputError(f"StanfordQuadruped needs {exc.name!r}: pip install transforms3d") from None
    controller = Controller(Configuration(), four_legs_inverse_kinematics)
    state, command = State(), Command()
    state.behavior_state = BehaviorState.TROT
    state.quat_orientation = np.array([1.0, 0.0, 0.0, 0.0])
    command.horizontal_velocity = np.array([0.2, 0.0])
    for _ in range(200):  # into the gait's rhythm
        controller.run(state, command)
    return lambda: controller.run(state, command)


def main(argv: list[str] | None = None) -> int:
    from stoch_pi.control.telemetry import Telemetry

    args = parser().parse_args(argv)
    if args.repeats < 1 or args.ticks < TICK_CHUNK:
        raise InputError(f"--repeats must be at least 1 and --ticks at least {TICK_CHUNK}")
    step = _their_controller(args.checkout)
    ours, theirs = [], []
    with tempfile.TemporaryDirectory() as d:
        rt = walking_runtime(None, 100.0, realtime=False)
        telemetry = Telemetry(Path(d) / "bench.npz", rt.controller.library.names())
        rt.observers.append(telemetry)
        rt.run(3.0)
        rt.controller.request_turn(5.0)
        walk = SwitchingWalk(rt)
        ticks, steps, blending = np.empty(args.ticks), np.empty(args.ticks), np.zeros(args.ticks, bool)
        for _ in range(args.repeats):
            for start in range(0, args.ticks, TICK_CHUNK):
                chunk = slice(start, start + TICK_CHUNK)
                walk.time(ticks[chunk], blending[chunk])
                for k in range(chunk.start, min(chunk.stop, args.ticks)):
                    t0 = time.perf_counter()
                    step()
                    steps[k] = time.perf_counter() - t0
            ours.append(float(np.median(ticks)) * 1e6)
            theirs.append(float(np.median(steps)) * 1e6)
        telemetry.close()
    ours_us, theirs_us = statistics.median(ours), statistics.median(theirs)
    print(f"tick_us_p50                        {ours_us:.1f}  (the whole tick, telemetry on)")
    print(f"stanford_controller_run_us_p50     {theirs_us:.1f}  (Controller.run, trot)")
    print(f"ratio                              {theirs_us / ours_us:.1f}x  (median of {args.repeats} runs)")
    return 0
