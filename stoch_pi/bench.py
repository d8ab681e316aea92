"""``stoch-pi bench``: the figures a user checks on the machine that will run the robot.

Every figure is the median of ``repeats`` runs. The offline figures (kMP extraction) need scipy and are
skipped where it is not installed (a Pi running only the runtime).
"""

from __future__ import annotations

import platform
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _per_call_us(fn, calls: int, repeats: int) -> float:
    def batch():
        for _ in range(calls):
            fn()

    return _median_time(batch, repeats) / calls * 1e6


def bench_gait_eval(library: Path | None, repeats: int) -> dict[str, Any]:
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait import load_library

    path = library or default_gait_library()
    t0 = time.perf_counter()
    lib = load_library(path)
    load_s = time.perf_counter() - t0
    gait = next(iter(lib))
    phases = iter(np.random.default_rng(0).random(10_000_000).tolist())
    return {
        "library_load_ms": round(load_s * 1e3, 2),
        "gait_eval_us": round(_per_call_us(lambda: gait.q(next(phases)), 20_000, repeats), 3),
    }


def bench_extraction(repeats: int) -> dict[str, Any]:
    try:
        import scipy  # noqa: F401
    except ImportError:
        return {"kmp_extract": "skipped (scipy not installed: the analysis extra)"}
    from stoch_pi import robot
    from stoch_pi.kmp.extract import extract_library
    from stoch_pi.kmp.log import check_log
    from stoch_pi.kmp.synthetic import synthetic_log

    out = {}
    for label, steps, rate in (("4800_steps", 4800, 100.0), ("720000_steps", 720_000, 200.0)):
        s = synthetic_log(steps=steps, rate_hz=rate)
        log = check_log(s.t, s.q, list(robot.JOINTS), f"synthetic-{label}")
        out[f"kmp_extract_{label}_ms"] = round(_median_time(lambda log=log: extract_library(log), repeats) * 1e3, 1)
    return out


def run_bench(library: Path | None = None, repeats: int = 5) -> dict[str, Any]:
    result: dict[str, Any] = {"machine": f"{platform.machine()} {platform.processor() or ''}".strip()}
    result["python"] = platform.python_version()
    result["repeats"] = repeats
    result.update(bench_gait_eval(library, repeats))
    result.update(bench_extraction(repeats))
    return result
