"""Every shipped gait on many robots that differ from the model, through the whole runtime (safety included):
faults, falls and speed per gait. A gait, or a safety check, is judged here, never by one nominal run.

    stoch-pi bench-randomised --trials 20 --seconds 20
    stoch-pi bench-randomised LIB --record     # and write the figures into each gait's `measured`

Each trial (seeded: trial k of any run is the same robot) draws servo gains kp and kd x0.6..1.4, foot friction
x0.5..1.0, a payload of 0..0.45 kg (15 % of 3 kg), a calibration off by +-3 deg per joint, a start pose +-5 deg
per joint and 0.3 deg of encoder noise. The gait walks as ``walk`` walks it, its heading held on the IMU
(``--open-loop``: with ``hold_heading`` off, as the gaits were searched); the record says which.
The nominal robot is also walked nudged (``nudged``, ``--nudges``, over the trials' horizon): one nominal run of
a gait that wanders is one draw of a chaotic walk. Those figures are printed, not recorded.
"""

from __future__ import annotations

import collections
import dataclasses
import multiprocessing as mp
from pathlib import Path

import numpy as np

from sim_backend.backend import SimBackend, profile_options
from sim_backend.model import StochSpec
from sim_backend.servo import ServoModel
from stoch_pi.cli import Parser
from stoch_pi.control.controller import Controller, ControllerConfig, Mode
from stoch_pi.control.loop import Runtime
from stoch_pi.control.odometry import TruthTracker
from stoch_pi.control.steering import SteeringConfig
from stoch_pi.data import default_gait_library
from stoch_pi.errors import InputError
from stoch_pi.fileio import invoked_command, provenance
from stoch_pi.gait import Measured
from stoch_pi.gait_file import load_library
from stoch_pi.robot_profile import (
    MEASURED_FACTORS,
    MEASURED_OFFSET_RAD,
    MEASURED_PAYLOAD_KG,
    RobotProfile,
    load_profile,
)
from stoch_pi.validate import flag_number


def _ranges(p: RobotProfile) -> dict[str, tuple[float, float]]:
    """Each draw's range: the measured robots' (``robot_profile.MEASURED_*``), or, for a field whose uncertainty
    the profile gives, its value +-2 standard deviations (as factors of the profile's servo gains and friction)."""
    sigma = p.uncertainty
    out = {name: MEASURED_FACTORS[name] for name in ("kp", "kd", "foot_friction")}
    for name, mean in (("kp", float(np.mean(p.kp))), ("kd", float(np.mean(p.kd))), ("foot_friction", p.foot_friction)):
        if name in sigma and mean > 0.0:  # (an undamped profile's kd has no factor to draw)
            out[name] = (max(0.05, 1.0 - 2.0 * sigma[name] / mean), 1.0 + 2.0 * sigma[name] / mean)
    out["payload_kg"] = (-2.0 * sigma["payload_kg"], 2.0 * sigma["payload_kg"]) if "payload_kg" in sigma \
        else MEASURED_PAYLOAD_KG  # fmt: skip
    out["offset_rad"] = np.radians(2.0 * sigma["offset_deg"]) if "offset_deg" in sigma else MEASURED_OFFSET_RAD
    return out


def draw(rng: np.random.Generator, around: RobotProfile | None = None) -> dict:
    """One robot that differs from the model (or from the robot a profile describes: ``around``, within its
    uncertainties where it gives them), as SimBackend options. The draws are in a fixed order, so a robot number
    stays the same robot (the same quantile of each range); around the model's own profile they are the model's
    draws to the bit."""
    p = around or RobotProfile()
    r = _ranges(p)
    kp, kd = rng.uniform(*r["kp"]), rng.uniform(*r["kd"])
    servo = ServoModel(kp=tuple(kp * v for v in p.kp), kd=tuple(kd * v for v in p.kd), no_load_speed=p.no_load_speed)
    spec = dataclasses.replace(StochSpec(), foot_friction=p.foot_friction * rng.uniform(*r["foot_friction"]))
    payload, start = max(0.0, p.payload_kg + rng.uniform(*r["payload_kg"])), rng.uniform(-1, 1, 8) * np.radians(5)
    drawn = rng.uniform(-1, 1, 8) * r["offset_rad"]  # later draws: the earlier stay put
    # a profile's offset uncertainty is its servos'; else the draws are calibration offsets (encoder and servo)
    servo_offsets, offsets = (np.array(p.offset_rad) + drawn, None) if "offset_deg" in p.uncertainty \
        else (p.offset_rad, drawn)  # fmt: skip
    latency = p.latency_s
    if "latency_ms" in p.uncertainty:
        spread = 2e-3 * p.uncertainty["latency_ms"]
        latency = tuple(max(0.0, v + spread * u) for v, u in zip(p.latency_s, rng.uniform(-1, 1, 8), strict=True))
    return dict(servo=servo, spec=spec, payload_kg=payload, initial_q=start, encoder_noise_rad=np.radians(0.3),
                calibration_error_rad=offsets, servo_offset_rad=servo_offsets, latency_s=latency)  # fmt: skip


def options(k: int, around: RobotProfile | None = None) -> dict:
    """Robot k's SimBackend options (its draws, seeded by k)."""
    return dict(rate_hz=100.0, seed=k, **draw(np.random.default_rng(1000 + k), around))


def robot(k: int, around: RobotProfile | None = None) -> SimBackend:
    return SimBackend(**options(k, around))


NUDGE_RAD = 1e-5


def nudged(k: int) -> SimBackend:
    """The nominal robot with every joint started within +-1e-5 rad of the model's pose (seeded by k): nothing a
    robot would notice, but a gait whose heading wanders is chaotic, and such a nudge (or the last bits another
    machine's BLAS kernel leaves in a product) sends it elsewhere. One nominal run is one draw of these."""
    start = np.random.default_rng(2000 + k).uniform(-1, 1, 8) * NUDGE_RAD
    return SimBackend(rate_hz=100.0, seed=k, initial_q=start)


def backend_for(which, around: RobotProfile | None = None) -> SimBackend:
    """None: the nominal robot (or the profile's); k: randomised robot k (around it); ("nudged", k): the nominal
    one nudged (``nudged``); a dict: the robot those SimBackend options make."""
    if isinstance(which, dict):
        return SimBackend(**which)
    if which is None:
        return SimBackend(rate_hz=100.0, **({} if around is None else profile_options(around)))
    if isinstance(which, tuple):
        return nudged(which[1])
    return robot(which, around)


def trial(library, gait: str, k, seconds: float, hold: bool = True, around: RobotProfile | None = None
          ) -> tuple[list[str], bool, float]:  # fmt: skip
    """Fault kinds, whether it fell, and its speed along the start heading: robot k (``backend_for``); the
    heading held as ``walk`` holds it, or (``hold`` off) open loop."""
    backend = backend_for(k, around)
    truth = TruthTracker(backend)
    controller = Controller(library, gait, ControllerConfig(steering=SteeringConfig(hold_heading=hold)))
    rt = Runtime(backend, controller, observers=[lambda *_: truth.after_tick()])
    rt.controller.request_mode(Mode.WALK)
    with backend:
        rt.run(seconds)
    return [f.kind for f in rt.safety.faults], truth.fell, truth.distance() / seconds


def _trial_job(job):
    return trial(*job)


def parser() -> Parser:
    p = Parser(prog="stoch-pi bench-randomised", description=__doc__.split("\n\n")[0])
    p.add_argument("library", type=Path, nargs="?", help="gait library (default: the shipped one)")
    p.add_argument("--trials", type=flag_number(1, 10000, integer=True), default=20,
                   help="randomised robots 0..N-1 per gait")  # fmt: skip
    p.add_argument("--seconds", type=flag_number(0.1, 3600.0), default=20.0, help="horizon of each randomised trial")
    p.add_argument("--nominal-seconds", type=flag_number(0.1, 3600.0), default=60.0, help="horizon of the nominal walk")
    p.add_argument("--nudges", type=flag_number(0, 1000, integer=True), default=10,
                   help="nominal robots nudged (nudged), over --seconds each")  # fmt: skip
    p.add_argument("--gaits", default="", help="comma-separated (default: every gait)")
    p.add_argument("--record", action="store_true", help="write the figures into the library's gaits")
    p.add_argument("--open-loop", action="store_true", help="walk with the heading not held (hold_heading off)")
    p.add_argument("--robot", type=Path, metavar="PROFILE", help="walk the robot a profile describes, and randomise "
                   "around it (its nudged draws stay the model's); its figures are not recorded")  # fmt: skip
    p.add_argument("--workers", type=int, default=max(1, mp.cpu_count()))
    return p


def main(argv: list[str] | None = None) -> int:
    p = parser()
    args = p.parse_args(argv)
    path = args.library or default_gait_library()
    library = load_library(path)
    around = None if args.robot is None else load_profile(args.robot)
    if around is not None and args.record:
        p.error("--record writes the model's figures into the library: not with --robot")
    names = [g for g in args.gaits.split(",") if g] or library.names()
    try:
        gaits = [library[g].name for g in names]
    except InputError as exc:
        p.error(str(exc))
    with mp.get_context("fork").Pool(args.workers) as pool:
        for gait in gaits:
            hold = not args.open_loop
            robots = [("nudged", k) for k in range(args.nudges)] + list(range(args.trials))
            jobs = [(library, gait, None, args.nominal_seconds, hold, around)] + [
                (library, gait, k, args.seconds, hold, around) for k in robots]  # fmt: skip
            (_, nominal_fell, nominal), *rest = pool.map(_trial_job, jobs)
            near, trials = [v for _, _, v in rest[: args.nudges]], rest[args.nudges :]
            kinds: collections.Counter[str] = collections.Counter(f for faults, _, _ in trials for f in faults)
            speeds = [v for _, _, v in trials]
            falls, backwards = sum(fell for _, fell, _ in trials), sum(v < 0.0 for v in speeds)
            spread = (f"; nudged {np.median(near):.2f} ({min(near):.2f}-{max(near):.2f}) over {args.seconds:g} s"
                      if near else "")  # fmt: skip
            fell = " (fell)" * nominal_fell
            print(f"{gait:<7} nominal {nominal:.2f} m/s over {args.nominal_seconds:g} s{fell}{spread}; "
                  f"{args.trials} trials x {args.seconds:g} s: faults {dict(kinds) or 'none'}, falls {falls}, "
                  f"speed median {np.median(speeds):.2f}, worst {min(speeds):.2f} m/s, backwards {backwards}",
                  flush=True)  # fmt: skip
            if args.record:
                g = library[gait]
                g.measured = Measured(args.nominal_seconds, nominal, nominal_fell, args.trials, args.seconds,
                                      float(np.median(speeds)), min(speeds), falls, backwards,
                                      provenance(invoked_command(), None, faults=dict(kinds),
                                                 heading="open loop" if args.open_loop else "held"))  # fmt: skip
                library.add(g)
    if args.record:
        library.save(path)
        print(f"{path}: measured figures recorded")
    return 0
