"""``stoch-pi run``: put a gait library on a backend and walk, from soft start to an orderly rest."""

from __future__ import annotations

import math
import signal
from dataclasses import dataclass
from pathlib import Path

from stoch_pi.control.controller import Controller, Mode
from stoch_pi.control.loop import Runtime
from stoch_pi.control.odometry import TruthTracker
from stoch_pi.control.safety import Safety
from stoch_pi.control.telemetry import Telemetry
from stoch_pi.data import default_gait_library
from stoch_pi.gait import load_library
from stoch_pi.hal.registry import open_backend


@dataclass
class RunOptions:
    backend: str = "sim"
    gait: str = "trot"
    seconds: float | None = None
    realtime: bool = False
    gui: bool = False
    rate_hz: float = 100.0
    library: Path | None = None
    seed: int = 0
    record: Path | None = None
    mode: str = "walk"
    telemetry: Path | None = None


class WalkTimer:
    """Observer: the time spent walking and the distance covered meanwhile (ground truth, where known)."""

    def __init__(self, tracker: TruthTracker | None):
        self.tracker = tracker
        self.walk_s = 0.0
        self.walk_distance = 0.0
        self._d_prev = 0.0

    def __call__(self, runtime: Runtime, state, command) -> None:
        if self.tracker is None:
            return
        self.tracker.after_tick()
        d = self.tracker.distance()
        if runtime.controller.mode is Mode.WALK:
            self.walk_s += runtime.backend.period
            self.walk_distance += d - self._d_prev
        self._d_prev = d


def run(options: RunOptions) -> dict:
    library = load_library(options.library or default_gait_library())
    controller = Controller(library, options.gait)
    backend_options = {"rate_hz": options.rate_hz, "realtime": options.realtime, "seed": options.seed}
    if options.gui:
        backend_options["gui"] = True
    if options.record is not None:
        backend_options["record"] = options.record
    backend = open_backend(options.backend, **backend_options)
    with backend:
        truth = TruthTracker(backend) if backend.ground_truth() is not None else None
        timer = WalkTimer(truth)
        observers = [timer]
        telemetry = Telemetry(options.telemetry, library.names()) if options.telemetry else None
        if telemetry is not None:
            observers.append(telemetry)
        runtime = Runtime(backend, controller, Safety(), observers=observers)
        previous = {
            sig: signal.signal(sig, lambda *_: runtime.stop_requested.set()) for sig in (signal.SIGTERM, signal.SIGINT)
        }
        try:
            controller.request_mode(options.mode)
            runtime.run(options.seconds)
            ran_s = runtime.t + backend.period
            runtime.settle_to_rest()
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            if telemetry is not None:
                telemetry.close()
        stats = runtime.clock.stats.summary()
        summary = {
            "gait": controller.gait,
            "backend": backend.name,
            "seconds": round(ran_s, 3),
            "ticks": stats["ticks"],
            "overruns": stats["overruns"],
            "mode_at_end": str(controller.mode),
            "faults": runtime.safety.status(),
            "loop": stats,
        }
        if telemetry is not None:
            summary["telemetry"] = str(options.telemetry)
        if truth is not None:
            summary |= {
                "distance_m": round(truth.distance(), 4),
                "speed_mps": round(truth.distance() / ran_s, 4),
                "walk_seconds": round(timer.walk_s, 3),
                "walk_speed_mps": round(timer.walk_distance / timer.walk_s, 4) if timer.walk_s else 0.0,
                "yaw_drift_deg": round(math.degrees(truth.yaw_unwrapped), 3),
                "fell": truth.fell,
            }
        else:
            summary |= {"distance_m": None, "speed_mps": None, "yaw_drift_deg": None, "fell": None}
        return summary
