"""``stoch-pi bench``: the figures a user checks on the machine that will run the robot.

Every figure is the median of ``repeats`` runs. The offline figures (kMP extraction) need scipy and are
skipped where it is not installed (a Pi running only the runtime).
"""

from __future__ import annotations

import itertools
import platform
import resource
import statistics
import sys
import tempfile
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
    from stoch_pi.gait import turn_weights
    from stoch_pi.gait_file import load_library

    path = library or default_gait_library()
    t0 = time.perf_counter()
    lib = load_library(path)
    load_s = time.perf_counter() - t0
    gait = next(iter(lib))
    ring = np.random.default_rng(0).random(4096).tolist()  # 32 KB of phases, reused (a 10M list was 510 MB)
    phases = itertools.cycle(ring)
    turn = turn_weights(0.3)
    return {
        "library_load_ms": round(load_s * 1e3, 2),
        # the controller's every-tick evaluation: one gait's pose, faded and turning (Gait.pose)
        "gait_pose_us": round(_per_call_us(lambda: gait.pose(next(phases), turn, 0.9), 20_000, repeats), 3),
        **_vel_command_us(path, repeats),
    }


def _vel_command_us(path: Path, repeats: int) -> dict[str, Any]:
    """A console ``vel`` is applied inside a tick: the first one a gait gets in a run (its cadences' turning
    worked out, on a freshly loaded library), a new one after it (another speed: the cadence searched), and one
    given again (a joystick's heartbeat, a held key: the cadence remembered), on the first gait that can be
    steered."""
    from stoch_pi.control.controller import Controller
    from stoch_pi.gait_file import load_library

    lib = load_library(path)
    gait = next((g.name for g in lib if g.turning is not None and g.speed_curve is not None), None)
    if gait is None:
        return {"vel_first_command_us": None, "vel_new_command_us": None, "vel_repeated_command_us": None}
    vx = 0.5 * Controller(lib, gait).fastest_mps()
    wz = 0.5 * lib[gait].turning.max_yaw_rate_deg_s
    firsts = []
    for _ in range(repeats):
        c = Controller(load_library(path), gait)
        t0 = time.perf_counter()
        c.request_velocity(vx, wz)
        firsts.append(time.perf_counter() - t0)
    step = itertools.count(1)
    new = _per_call_us(lambda: c.request_velocity(vx * (1.0 - 1e-5 * (next(step) % 4000)), wz), 200, repeats)
    signs = itertools.cycle((1.0, -1.0))
    again = _per_call_us(lambda: c.request_velocity(vx, next(signs) * wz), 200, repeats)
    return {"vel_first_command_us": round(statistics.median(firsts) * 1e6, 1),
            "vel_new_command_us": round(new, 1), "vel_repeated_command_us": round(again, 1)}  # fmt: skip


def walking_runtime(library: Path | None, rate_hz: float, realtime: bool, gait: str = "trot", steering=True):
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library
    from stoch_pi.hal.null import NullBackend

    lib = load_library(library or default_gait_library())
    if not steering:  # the same library as a stoch-gaits/1 file would load: no turning, nothing steered
        for g in list(lib):
            g.turning = None
            lib.add(g)
    rt = Runtime(NullBackend(rate_hz=rate_hz, realtime=realtime), Controller(lib, gait))
    rt.controller.request_mode(Mode.WALK)
    return rt


class SwitchingWalk:
    """A walking runtime that starts a gait switch whenever the last one has lasted as long as the plain ticks
    after it (half the ticks inside a blend), timed a chunk at a time: two of them alternate chunk by chunk, so
    the machine's mood of the moment hits both alike."""

    def __init__(self, rt):
        self.rt, self.blend_ticks, self.plain_ticks = rt, 0, 0

    def time(self, samples: np.ndarray, blending: np.ndarray) -> None:
        """Time len(samples) whole ticks; ``blending`` says which ticks were inside a switch."""
        c = self.rt.controller
        names = c.library.names()
        for k in range(samples.size):
            if c.blending:
                self.blend_ticks += 1
            elif self.plain_ticks >= self.blend_ticks:
                c.request_gait(names[(names.index(c.gait) + 1) % len(names)])
                self.blend_ticks = self.plain_ticks = 0
            else:
                self.plain_ticks += 1
            t0 = time.perf_counter()
            self.rt.tick()
            samples[k] = time.perf_counter() - t0
            blending[k] = c.blending


TICK_CHUNK = 500  # ticks timed on one runtime before the other's turn


def bench_tick(library: Path | None, repeats: int, ticks: int = 10_000, rate_hz: float = 100.0) -> dict[str, Any]:
    """``tick_us_*``: the whole ``Runtime.tick`` on the null backend in lockstep, telemetry on (what the Pi pays
    but the bus I/O: read, inbox, safety checks, controller, steering, limiter, write, observers), walking and
    turning (a yaw-rate command held: the steered cycle is evaluated every tick), with a gait switch in progress
    about half of the time (two gaits evaluated: the costlier case; the fraction is reported).
    ``tick_walking_us_p50`` and ``tick_blending_us_p50``: the same run's ticks outside a gait switch (the usual
    tick: one gait) and inside one.
    ``tick_no_steering_us_p50``: the same, interleaved with it ``TICK_CHUNK`` ticks at a time (a difference of
    medians taken a second apart swung by +-1 us), on the library stripped of its turning synergies;
    ``tick_steering_cost_us_p50`` the difference, ``tick_walking_steering_cost_us_p50`` that outside the switches and
    ``tick_blending_steering_cost_us_p50`` inside them (two gaits' three-synergy blends: the whole tick's p50 falls
    between the two kinds of tick, half of each, so its difference is read beside these).
    ``tick_parts_us_p50``: the controller + limiter + calibration-to-counts part alone, on a stale state."""
    from stoch_pi.calibration import load_calibration
    from stoch_pi.control.telemetry import Telemetry
    from stoch_pi.data import shipped_dir

    calibration = load_calibration(shipped_dir("calibration") / "template.yaml")
    whole: dict[bool, list[np.ndarray]] = {True: [], False: []}
    apart: dict[bool, list[tuple[float, float]]] = {True: [], False: []}  # p50 outside and inside a blend
    blend_ticks = 0
    with tempfile.TemporaryDirectory() as d:
        runs = {}
        for steering in (True, False):
            rt = walking_runtime(library, rate_hz, realtime=False, steering=steering)
            telemetry = Telemetry(Path(d) / f"bench-{steering}.npz", rt.controller.library.names())
            rt.observers.append(telemetry)
            rt.run(3.0)  # soft start done, walking at full amplitude
            if steering:
                rt.controller.request_turn(5.0)
            runs[steering] = (SwitchingWalk(rt), telemetry)
        samples = {steering: np.empty(ticks) for steering in runs}
        blending = {steering: np.zeros(ticks, bool) for steering in runs}
        for _ in range(repeats):
            for start in range(0, ticks, TICK_CHUNK):  # side by side, chunk by chunk
                for steering, (walk, _) in runs.items():
                    chunk = slice(start, start + TICK_CHUNK)
                    walk.time(samples[steering][chunk], blending[steering][chunk])
            for steering in runs:
                t, b = samples[steering], blending[steering]
                whole[steering].append(np.percentile(t, [50, 99]) * 1e6)
                blend_ticks += int(b.sum()) if steering else 0
                apart[steering].append((np.median(t[~b]) * 1e6, np.median(t[b]) * 1e6))
        for _, telemetry in runs.values():
            telemetry.close()
    parts = walking_runtime(library, rate_hz, realtime=False)  # its own loop: its clock must not be rewound
    parts.run(3.0)
    c, backend, t = parts.controller, parts.backend, parts.t
    names = c.library.names()
    state = backend.read()
    parts_p50, part = [], np.empty(ticks)
    for r in range(repeats):
        for k in range(ticks):
            if k % 400 == 0:
                c.request_gait(names[(k // 400 + r) % len(names)])
            t += backend.period
            t0 = time.perf_counter()
            calibration.counts(parts.safety.limit(c.update(state, t, backend.period), state, backend.period).q)
            part[k] = time.perf_counter() - t0
        parts_p50.append(np.percentile(part, 50) * 1e6)
    steered, plain = np.array(whole[True]), np.array(whole[False])
    return {
        "tick_us_p50": round(float(np.median(steered[:, 0])), 2),
        "tick_us_p99": round(float(np.median(steered[:, 1])), 2),
        "tick_walking_us_p50": round(float(np.median([w for w, _ in apart[True]])), 2),
        "tick_blending_us_p50": round(float(np.median([b for _, b in apart[True]])), 2),
        "tick_no_steering_us_p50": round(float(np.median(plain[:, 0])), 2),
        "tick_steering_cost_us_p50": round(float(np.median(steered[:, 0] - plain[:, 0])), 2),
        **{
            f"tick_{kind}_steering_cost_us_p50": round(
                float(np.median([s[i] - p[i] for s, p in zip(apart[True], apart[False], strict=True)])), 2
            )
            for i, kind in enumerate(("walking", "blending"))
        },
        "tick_blend_fraction": round(blend_ticks / (ticks * repeats), 2),
        "tick_parts_us_p50": round(statistics.median(parts_p50), 2),
    }


def _timed_side_by_side(runs: dict, asks, ticks: int) -> dict:
    """Each run's ``ticks`` whole ticks timed (s), ``TICK_CHUNK`` of one run's then the next's, so the machine's
    mood of the moment hits all alike; ``asks(key, k)`` gives the requests put in that run's inbox before tick k."""
    samples = {key: np.empty(ticks) for key in runs}
    for start in range(0, ticks, TICK_CHUNK):
        for key, rt in runs.items():
            for k in range(start, min(start + TICK_CHUNK, ticks)):
                for ask in asks(key, k):
                    rt.submit_nowait(ask)
                t0 = time.perf_counter()
                rt.tick()
                samples[key][k] = time.perf_counter() - t0
    return samples


def bench_switch_storm(library: Path | None, repeats: int, ticks: int = 2000, rate_hz: float = 100.0) -> dict:
    """``tick_switch_storm_us_p50``: the whole tick (null backend, lockstep, walking) while a console asks for a
    gait switch in 72 % of ticks (723 requests in 10 s, a client repeating ``gait X``), beside
    ``tick_no_switch_us_p50``, the same run's runtime with no requests, interleaved a chunk at a time."""
    rng = np.random.default_rng(0)
    runs = {storm: walking_runtime(library, rate_hz, realtime=False) for storm in (True, False)}
    for rt in runs.values():
        rt.run(3.0)
    names = runs[True].controller.library.names()
    switches = [lambda r, g=g: r.controller.request_gait(g) for g in names]  # what the console's `gait g` runs

    def asks(storm: bool, k: int):
        if storm and rng.random() < 0.723:
            yield switches[int(rng.integers(len(switches)))]

    p50 = {True: [], False: []}
    for _ in range(repeats):
        for storm, samples in _timed_side_by_side(runs, asks, ticks).items():
            p50[storm].append(np.median(samples) * 1e6)
    return {"tick_switch_storm_us_p50": round(float(statistics.median(p50[True])), 2),
            "tick_no_switch_us_p50": round(float(statistics.median(p50[False])), 2)}  # fmt: skip


def bench_jitter(library: Path | None, rate_hz: float, seconds: float) -> dict[str, Any]:
    """The real-time loop on the null backend: how far each period strays from 1/rate."""
    rt = walking_runtime(library, rate_hz, realtime=True)
    periods = []
    last = [None]

    def observe(record):
        now = time.monotonic()
        if last[0] is not None:
            periods.append(now - last[0])
        last[0] = now

    rt.observers.append(observe)
    rt.run(seconds)
    jitter = np.abs(np.array(periods) - 1.0 / rate_hz) * 1e6
    return {
        "rate_hz": rate_hz,
        "jitter_seconds": seconds,
        "period_jitter_us_p50": round(float(np.percentile(jitter, 50)), 1),
        "period_jitter_us_p99": round(float(np.percentile(jitter, 99)), 1),
        "period_jitter_us_max": round(float(jitter.max()), 1),
        "loop_overruns": rt.clock.stats.overruns,
    }


def bench_startup(library: Path | None, repeats: int) -> dict[str, Any]:
    """From launching ``stoch-pi run --backend null`` to its first tick (CLOCK_MONOTONIC is system-wide)."""
    import json
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "stoch_pi", "run", "--backend", "null", "--seconds", "0.05", "--json"]
    if library:
        cmd += ["--library", str(library)]
    times = []
    for _ in range(repeats):
        t0 = time.monotonic()
        out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.splitlines()[-1]
        times.append(json.loads(out)["first_tick_monotonic"] - t0)
    return {"startup_s": round(statistics.median(times), 3)}


def wire_ms(transactions: float, nbytes: float, bus_hz: float) -> float:
    """I2C time on the wire: 9 clocks per byte (address included) + about 2 for START/STOP per transaction.
    Linux adds per-transaction overhead on top of this (not counted: measure it on the Pi)."""
    return (9.0 * nbytes + 2.0 * transactions) / bus_hz * 1e3


class _CountingI2C:
    """A do-nothing busio.I2C stand-in that counts: isolates the Python cost of driving the PCA9685."""

    def __init__(self):
        self.transactions = self.bytes = 0

    def try_lock(self):
        return True

    def unlock(self):
        pass

    def writeto(self, address, buffer, *, start=0, end=None):
        self.transactions += 1
        self.bytes += (len(buffer) if end is None else end) - start + 1

    def readfrom_into(self, address, buffer, *, start=0, end=None):
        self.transactions += 1

    def writeto_then_readfrom(self, address, out, inp, *, out_start=0, out_end=None, in_start=0, in_end=None):
        self.transactions += 1
        inp[in_start : len(inp) if in_end is None else in_end] = bytes(len(inp) - in_start)


def bench_servo_writes(repeats: int, ticks: int = 2000) -> dict[str, Any]:
    """8 servos per tick: the adafruit per-channel API against our one block write, same fake bus."""
    try:
        import adafruit_pca9685  # noqa: F401 - only to know whether the driver is there
    except ImportError:  # a core install: no servo driver to time
        return {"servo_writes": "skipped: needs the pi extra (adafruit-circuitpython-pca9685)"}
    from stoch_pi.hal.pca9685 import ServoBank

    counts = np.arange(300, 308)
    out: dict[str, Any] = {}
    bus = _CountingI2C()
    bank = ServoBank(bus, np.arange(8), 100.0)

    def per_channel():
        for ch, c in enumerate(counts.tolist()):
            bank.pca.channels[ch].duty_cycle = c << 4

    for label, fn in (("per_channel", per_channel), ("block", lambda: bank.write_counts(counts))):
        t0, b0 = bus.transactions, bus.bytes
        fn()
        tx, nb = bus.transactions - t0, bus.bytes - b0
        out[f"servo_{label}_i2c_transactions"] = tx
        out[f"servo_{label}_i2c_bytes"] = nb
        out[f"servo_{label}_wire_ms_100khz"] = round(wire_ms(tx, nb, 100e3), 2)
        out[f"servo_{label}_wire_ms_400khz"] = round(wire_ms(tx, nb, 400e3), 2)
        out[f"servo_{label}_python_us"] = round(_per_call_us(fn, ticks, repeats), 2)
    return out


def bench_emulated(library: Path | None, repeats: int, ticks: int = 300) -> dict[str, Any]:
    """Bus traffic per tick counted by the chip emulators, and the driver path's own time per tick."""
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library
    from stoch_pi.hal.base import Command
    from stoch_pi.hal.registry import open_backend

    with open_backend("emulated", rate_hz=100.0) as backend:
        rt = Runtime(backend, Controller(load_library(library or default_gait_library()), "trot"))
        rt.controller.request_mode(Mode.WALK)
        rt.run(1.0)
        before = backend.bus_counters()
        rt.run(ticks / backend.rate_hz)
        after = backend.bus_counters()
        hw = backend.hardware
        cmd = rt.controller.last_q
        read_us = _per_call_us(hw.read, 200, repeats)
        write_us = _per_call_us(lambda: hw.write(Command(q=cmd)), 200, repeats)
    per_tick = {k: (after[k] - before[k]) / ticks for k in after}
    return {
        "i2c_transactions_per_tick": round(per_tick["i2c_transactions"], 2),
        "i2c_bytes_per_tick": round(per_tick["i2c_bytes"], 1),
        "spi_bytes_per_tick": round(per_tick["spi_bytes"], 1),
        "i2c_wire_ms_per_tick_400khz": round(wire_ms(per_tick["i2c_transactions"], per_tick["i2c_bytes"], 400e3), 3),
        "driver_read_us": round(read_us, 1),
        "driver_write_us": round(write_us, 1),
    }


def run_bench(
    library: Path | None = None,
    repeats: int = 5,
    rate_hz: float = 100.0,
    jitter_seconds: float = 5.0,
    backend: str = "null",
) -> dict[str, Any]:
    result: dict[str, Any] = {"backend": backend, "machine": platform.machine(), "python": platform.python_version()}
    result["repeats"] = repeats
    print("bench: gait evaluation and the tick...", file=sys.stderr, flush=True)
    result.update(bench_gait_eval(library, repeats))
    result.update(bench_tick(library, repeats, rate_hz=rate_hz))
    for q in ("p50", "p99"):  # the budget: how much of a control period the whole tick takes on this machine
        result[f"tick_share_of_period_{q}"] = round(result[f"tick_us_{q}"] * rate_hz / 1e6, 4)
    result["verdict"] = tick_verdict(result["tick_share_of_period_p99"], rate_hz)
    result.update(bench_switch_storm(library, repeats, rate_hz=rate_hz))
    print("bench: start-up, loop jitter, servo writes...", file=sys.stderr, flush=True)
    result.update(bench_startup(library, repeats))
    result.update(bench_jitter(library, rate_hz, jitter_seconds))
    result.update(bench_servo_writes(repeats))
    if backend == "emulated":
        result.update(bench_emulated(library, repeats))
    elif backend != "null":
        raise ValueError(f"bench runs on the null or the emulated backend, not {backend!r}")
    result["peak_rss_mb_robot_benches"] = _peak_rss_mb()  # the runtime's parts: what the Pi's service holds
    return result


def tick_verdict(share_p99: float, rate_hz: float) -> str:
    """One line a person can act on: whether the tick leaves the period room for the buses and the jitter."""
    period_ms = 1e3 / rate_hz
    if share_p99 <= 0.25:
        return f"fits the {period_ms:g} ms tick: its p99 takes {share_p99:.0%} of it"
    if share_p99 <= 0.6:
        return f"fits the {period_ms:g} ms tick, tightly: its p99 takes {share_p99:.0%} (the buses need the rest)"
    return f"does not fit the {period_ms:g} ms tick: its p99 takes {share_p99:.0%}; lower --rate or the load"


def _peak_rss_mb() -> float:
    return round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)


def bench_console_requests(library: Path | None, repeats: int, ticks: int = 2000, rate_hz: float = 100.0) -> dict:
    """``tick_us_p50_KIND``/``p99``: the whole tick as ``tick_us`` times it (lockstep, null backend, walking) with
    the requests a console puts in the loop's inbox at their real rates: the page's (the joystick held still: its
    heartbeat asks nothing of the loop; its status every 100 ms) and a gamepad's (a stick always moving: a new
    ``vel`` every 50 ms; its status every 0.5 s), beside ``none``, interleaved ``TICK_CHUNK`` ticks at a time.
    The work those consoles do in their own threads is not here: ``bench_consoles`` has it."""
    from stoch_pi.console.arbiter import Arbiter
    from stoch_pi.console.gamepad import Link
    from stoch_pi.console.protocol import in_tick, parse
    from stoch_pi.console.web import page_status

    runs = {kind: walking_runtime(library, rate_hz, realtime=False) for kind in ("none", "page", "gamepad")}
    vx = runs["none"].controller.fastest_mps() / 2
    arbiter = Arbiter()
    every = {k: round(s * rate_hz) for k, s in (("vel", 0.05), ("page_status", 0.1), ("pad_status", 0.5))}
    walk_and_turn = in_tick(parse(f"vel {vx:.2f} 3"), "phone page", arbiter)
    for rt in runs.values():
        rt.run(3.0)
        walk_and_turn(rt)  # all three walk and turn alike: a turning tick costs more than a straight one
        rt.run(1.0)

    def asks(kind: str, k: int):
        if kind == "page":  # its heartbeat repeats the vel already applied: the server sends the loop nothing
            yield from [lambda rt: page_status(rt, arbiter)] if k % every["page_status"] == 0 else []
        elif kind == "gamepad":
            if k % every["vel"] == 0:  # a new position each time: the cadence searched, not remembered
                yield in_tick(parse(f"vel {vx * (0.6 + 0.4 * ((k // every['vel']) % 40) / 40):.3f} 3"))
            yield from [Link.status_in_tick] if k % every["pad_status"] == 0 else []

    p50 = {kind: [] for kind in runs}
    p99 = {kind: [] for kind in runs}
    for _ in range(repeats):
        for kind, samples in _timed_side_by_side(runs, asks, ticks).items():
            p50[kind].append(np.percentile(samples, 50) * 1e6)
            p99[kind].append(np.percentile(samples, 99) * 1e6)
    return {f"tick_us_{q}_{kind}": round(float(statistics.median(d[kind])), 2)
            for kind in runs for q, d in (("p50", p50), ("p99", p99))}  # fmt: skip


def bench_consoles(library: Path | None, repeats: int, seconds: float = 1.0, rate_hz: float = 100.0) -> dict:
    """``tick_compute_us_p50_KIND``/``p99``: the loop's own read -> write time per tick (the consoles' requests
    it applies included, the waits between ticks not), real time on the null backend, walking, with nothing
    connected, with a gamepad (events at 250 Hz, the deadman held and the stick always moving, through the
    reader the device thread uses), with the phone page (a WebSocket client in another process, as the phone
    is, holding the joystick: ``vel`` at 20 Hz, the page's 10 Hz status) and with both. One loop per kind,
    soft-started once, then ``seconds`` of each in turn, ``repeats`` rounds (this machine's mood swings the
    real-time tick by half from one second to the next: side by side is the only fair way);
    ``tick_compute_ratio_p50_KIND``: each round's p50 over the same round's with nothing connected, median."""
    import threading

    from stoch_pi.console.arbiter import Arbiter
    from stoch_pi.control.controller import Mode

    kinds = ["none"]
    try:
        import evdev  # noqa: F401

        kinds.append("gamepad")
    except ImportError:
        print("bench: no evdev: the gamepad's figure is left out", file=sys.stderr)
    try:
        import websockets  # noqa: F401

        kinds += ["page", "gamepad+page"] if "gamepad" in kinds else ["page"]
    except ImportError:
        print("bench: no websockets: the page's figure is left out", file=sys.stderr)
    loops = {}
    for kind in kinds:
        rt = walking_runtime(library, rate_hz, realtime=True)
        rt.run(3.0)  # the soft start: walking at full amplitude before it is timed
        times: list[float] = []
        rt.observers.append(lambda record, times=times: times.append(record.compute_s * 1e6))
        page = None
        if "page" in kind:
            from stoch_pi.console.tcp import listen_socket
            from stoch_pi.console.web import WebConsole

            page = WebConsole(rt, listen_socket("127.0.0.1", 0), None, Arbiter()).start()
        loops[kind] = (rt, times, page)
    p50: dict[str, list[float]] = {k: [] for k in kinds}
    p99: dict[str, list[float]] = {k: [] for k in kinds}
    for _ in range(repeats):
        for kind, (rt, times, page) in loops.items():
            arbiter = page.arbiter if page is not None else Arbiter()
            stop = threading.Event()
            helpers = [threading.Thread(target=_feed_gamepad, args=(rt, arbiter, stop), daemon=True)] if (
                "gamepad" in kind) else []  # fmt: skip
            if page is not None:
                helpers.append(threading.Thread(target=_hold_the_page, args=(page, stop), daemon=True))
            for h in helpers:
                h.start()
            rt.controller.request_mode(Mode.WALK)  # the last round's page, gone, stood it
            rt.run(0.5)  # connected, sending and walking again before the ticks are timed
            times.clear()
            rt.run(seconds)
            stop.set()
            for h in helpers:
                h.join(5.0)
            p50[kind].append(float(np.percentile(times, 50)))
            p99[kind].append(float(np.percentile(times, 99)))
    for _, _, page in loops.values():
        if page is not None:
            page.close()
    out = {}
    for kind in kinds:
        name = kind.replace("+", "_and_")
        out[f"tick_compute_us_p50_{name}"] = round(statistics.median(p50[kind]), 2)
        out[f"tick_compute_us_p99_{name}"] = round(statistics.median(p99[kind]), 2)
        if kind != "none":
            ratios = [a / b for a, b in zip(p50[kind], p50["none"], strict=True)]
            out[f"tick_compute_ratio_p50_{name}"] = round(statistics.median(ratios), 3)
    return out


def _feed_gamepad(rt, arbiter, stop) -> None:
    """What the gamepad's thread does with a controller whose stick never rests: 250 events a second."""
    import math

    from evdev import InputEvent, ecodes

    from stoch_pi.console.gamepad import LAYOUTS, Gamepad, Link

    link = Link(rt, arbiter)
    layout = LAYOUTS["xbox"]
    pad = Gamepad(layout, link, time.monotonic() - 1.0, {})
    pad.feed(InputEvent(0, 0, ecodes.EV_KEY, layout.code("deadman"), 1), time.monotonic())
    k = 0
    while not stop.is_set():
        now = time.monotonic()
        k += 1
        for code, value in ((ecodes.ABS_Y, -20000 - int(8000 * math.sin(k / 50))),
                            (ecodes.ABS_X, int(6000 * math.sin(k / 70))), (ecodes.SYN_REPORT, 0)):  # fmt: skip
            kind = ecodes.EV_SYN if code == ecodes.SYN_REPORT else ecodes.EV_ABS
            pad.feed(InputEvent(0, 0, kind, code, value), now)
        link.poll(now)
        time.sleep(0.004)


def _hold_the_page(console, stop) -> None:
    """A page holding the joystick of the phone page's server: in a process of its own, as a phone is."""
    import multiprocessing

    where = f"127.0.0.1:{console.address[1]}"
    vx = console.runtime.controller.fastest_mps() / 2
    phone = multiprocessing.get_context("spawn").Process(target=_page_client, args=(where, vx), daemon=True)
    phone.start()
    stop.wait()
    phone.terminate()
    phone.join(5.0)


def _page_client(where: str, vx: float) -> None:
    """What the page does while a finger is on the joystick: vel at its heartbeat's rate, the status read."""
    from websockets.sync.client import connect

    from stoch_pi.console.web import HEARTBEAT_S

    with connect(f"ws://{where}/ws", origin=f"http://{where}") as ws:
        while True:
            ws.send(f"vel {vx:.2f} 3")
            end = time.monotonic() + HEARTBEAT_S
            while (left := end - time.monotonic()) > 0:
                try:
                    ws.recv(timeout=left)
                except TimeoutError:
                    break
