"""``stoch-pi``: the command line. Thin: parse, call, print. Exit 0 ok, 1 runtime fault, 2 bad input."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from importlib import import_module, metadata
from pathlib import Path

from stoch_pi import __version__
from stoch_pi.errors import FaultError, InputError

Handler = Callable[[argparse.Namespace], int]


class Parser(argparse.ArgumentParser):
    """argparse that raises InputError instead of exiting, so usage errors look like every other bad input
    (``stoch-pi: error: run: argument --seconds: ...``: the program's name once). ``lazy_epilog`` is computed
    only when the help is shown (``run --help`` lists the gaits: a library load no other command should pay)."""

    lazy_epilog: Callable[[], str] | None = None

    def error(self, message: str):
        sub = self.prog.removeprefix("stoch-pi").strip()
        raise InputError(f"{sub}: {message}" if sub else message)

    def format_help(self) -> str:
        if self.lazy_epilog is not None:
            self.epilog = self.lazy_epilog()
        return super().format_help()


def output_file(text: str) -> Path:
    """An argument's file to write, refused before any work when it cannot be one (a directory, or under a file)."""
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: is a directory; give a file name to write")
    _refuse_file_above(path)
    return path


def output_dir(text: str) -> Path:
    """An argument's folder to write into, refused before any work when a file is in the way."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: is a file; give a folder")
    _refuse_file_above(path)
    return path


def _refuse_file_above(path: Path) -> None:
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise argparse.ArgumentTypeError(f"{path}: {parent} is a file, not a folder")
            return


def _library_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--library", type=Path, help="gait library YAML (default: the shipped gaits/stoch.yaml)")


def load_library_or_shipped(path: Path | None):
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library

    return load_library(path or default_gait_library())


def _gait_summary(gait, lib) -> dict:
    from stoch_pi.gait_file import measured_to_dict

    return {
        "name": gait.name,
        "description": gait.description,
        "frequency_hz": gait.frequency_hz,
        "components": lib.kmps.components,
        "samples": lib.kmps.samples,
        "cumulative_variance": lib.kmps.cumulative_variance,
        "phase_offsets": gait.phase_offsets,
        "peak_joint_speed_deg_s": math.degrees(gait.peak_speed()),
        "turning": None if gait.turning is None else _turning_summary(gait.turning),
        "speed_curve": None
        if gait.speed_curve is None
        else {"frequency_scale": gait.speed_curve.frequency_scale, "speed_mps": gait.speed_curve.speed_mps},
        "measured": None if gait.measured is None else measured_to_dict(gait.measured),
        "provenance": gait.provenance,
        "library_provenance": lib.provenance,
    }


def _turning_summary(t) -> dict:
    synergies = {}
    for side, ts in (("left", t.left), ("right", t.right)):
        for knot, k in zip(("arc", "spin"), ts.knots(), strict=True):
            synergies[f"{side}_{knot}"] = {"S": k.S.tolist(), "frequency_scale": k.frequency_scale}
    response = {"u": t.response_u, "yaw_rate_deg_s": t.response_yaw_rate_deg_s, "speed_mps": t.response_speed_mps}
    slower = {"frequency_scale": t.cadence_scales, "yaw_rate_deg_s": t.cadence_yaw_rate_deg_s,
              "speed_mps": t.cadence_speed_mps}  # fmt: skip
    return {"max_yaw_rate_deg_s": t.max_yaw_rate_deg_s, "response": response, "at_cadences": slower,
            "synergies": synergies, "provenance": t.provenance}  # fmt: skip


# ------------------------------------------------------------------------------------------------ gaits


def cmd_gaits_list(args: argparse.Namespace) -> int:
    lib = load_library_or_shipped(args.library)
    rows = [
        {"name": g.name, "frequency_hz": g.frequency_hz, "description": g.description, "source": lib.source,
         # what a user chooses a gait by: its measured speeds and how fast it can turn (None: not measured)
         "fastest_mps": None if g.speed_curve is None else max(g.speed_curve.speed_mps),
         "max_yaw_rate_deg_s": None if g.turning is None else g.turning.max_yaw_rate_deg_s}
        for g in lib
    ]  # fmt: skip
    if args.json:
        print(json.dumps(rows))
    else:
        print(f"{lib.source}: {len(rows)} gaits over {lib.kmps.components} kMPs")
        for r in rows:
            limits = "" if r["fastest_mps"] is None else f"up to {r['fastest_mps']:.2f} m/s"
            if r["max_yaw_rate_deg_s"] is not None:
                limits += f", turns {r['max_yaw_rate_deg_s']:.0f} deg/s"
            print(f"  {r['name']:<10} {r['frequency_hz']:5.2f} Hz  {limits:<31} {r['description']}")
    return 0


def cmd_gaits_show(args: argparse.Namespace) -> int:
    lib = load_library_or_shipped(args.library)
    summary = _gait_summary(lib[args.name], lib)
    if args.json:
        print(json.dumps(summary))
        return 0
    cv = " / ".join(f"{100 * v:.1f}" for v in summary["cumulative_variance"])
    print(f"{summary['name']}: {summary['description']}")
    print(f"  frequency       {summary['frequency_hz']:.3f} Hz")
    print(f"  kMPs            {summary['components']} x {summary['samples']} samples, cumulative variance {cv} %")
    offsets = ", ".join(f"{leg} {v:.2f}" for leg, v in summary["phase_offsets"].items())
    print(f"  phase offsets   {offsets} (cycles)")
    print(f"  peak joint speed {summary['peak_joint_speed_deg_s']:.0f} deg/s (turning included)")
    turning, curve = summary["turning"], summary["speed_curve"]
    if turning is None:
        print("  turning         none (this gait cannot be steered; see stoch-pi search-turning)")
    else:
        resp = turning["response"]
        points = zip(resp["u"], resp["yaw_rate_deg_s"], resp["speed_mps"], strict=True)
        pairs = ", ".join(f"u {u:+.2f}: {w:+.1f} deg/s at {v:.2f} m/s" for u, w, v in points)
        print(f"  turning         capped at +-{turning['max_yaw_rate_deg_s']:.1f} deg/s; measured {pairs}")
        slower = turning["at_cadences"]
        for scale, yaw in zip(slower["frequency_scale"], slower["yaw_rate_deg_s"], strict=True):
            rates = ", ".join(f"{w:+.1f}" for w in yaw)
            print(f"  at cadence x{scale:.2f} {rates} deg/s (the same u)")
        for name, k in turning["synergies"].items():
            rows = [[round(v, 3) for v in row] for row in k["S"]]
            print(f"  S_{name:<13} {rows} (cadence x{k['frequency_scale']:.2f})")
    if curve is not None:
        pairs = ", ".join(
            f"x{s:.2f}: {v:.2f}" for s, v in zip(curve["frequency_scale"], curve["speed_mps"], strict=True)
        )
        print(f"  speed curve     {pairs} m/s (frequency scale: speed)")
    m = lib[args.name].measured
    if m is not None:
        print(f"  measured        nominal {m.nominal_mps:.2f} m/s over {m.nominal_seconds:g} s"
              f"{' (fell)' * m.nominal_fell}; {m.trials} randomised robots x {m.trial_seconds:g} s: median "
              f"{m.median_mps:.2f}, worst {m.worst_mps:.2f} m/s, {m.falls} falls, {m.backwards} backwards"
              f"{'; heading ' + m.provenance['heading'] if 'heading' in m.provenance else ''}")  # fmt: skip
    print(f"  provenance      {json.dumps(summary['provenance'])}")
    return 0


# -------------------------------------------------------------------------------------------------- run


_RUN_FLAGS = ("backend", "gait", "mode", "seconds", "rate_hz", "library", "calibration", "seed", "record",
              "telemetry", "listen", "token_file", "deadman_s", "speed", "turn", "course", "robot", "gamepad",
              "gamepad_map", "web")  # fmt: skip


def cmd_run(args: argparse.Namespace) -> int:
    import dataclasses

    from stoch_pi.config import RunOptions, load_config
    from stoch_pi.run import run
    from stoch_pi.service import setup_logging

    options = load_config(args.config) if args.config else RunOptions()
    given = {k: getattr(args, k) for k in _RUN_FLAGS if getattr(args, k) is not None}
    for flag in ("realtime", "gui", "keyboard"):
        if getattr(args, flag):
            given[flag] = True
    options = dataclasses.replace(options, **given)  # each flag was range-checked by its argparse type
    simulated = options.backend in ("sim", "emulated")
    endless = options.seconds is None and options.course is None
    if options.record is not None and endless:  # a course ends by itself: it may be recorded
        raise InputError("--record needs --seconds (or --course): a recording runs lockstep (rendering is slower "
                         "than real time)")  # fmt: skip
    consoles = options.listen or options.web or options.gamepad
    if simulated and not options.realtime and options.record is None and (consoles or endless):
        # a console, or a person watching a run with no end, needs the robot's own pace: lockstep would race
        options = dataclasses.replace(options, realtime=True)
    if options.keyboard:
        _need_terminal("run --keyboard", "drive it over --listen instead")
    setup_logging()
    summary = run(options)
    if args.json:
        print(json.dumps(summary))
    else:
        print(human_summary(summary))
    return 1 if summary.get("fell") or summary["faults"] else 0  # a fault is never a success


HIDDEN = {"first_tick_monotonic"}  # for scripts (bench's start-up figure): the JSON has it


def human_summary(summary: dict) -> str:
    """The run's summary as a person reads it: one aligned line a key, numbers plain, nested values inline."""

    def plain(value) -> str:
        if isinstance(value, dict):
            return ", ".join(f"{k} {plain(v)}" for k, v in value.items())
        if isinstance(value, list):
            return "; ".join(plain(v) for v in value) or "none"
        if isinstance(value, float) or hasattr(value, "item"):  # numpy scalars print as np.float64(...)
            value = value.item() if hasattr(value, "item") else value
            return f"{value:g}" if isinstance(value, float) else str(value)
        return "-" if value is None else str(value)

    return "\n".join(f"{key:<22} {plain(value)}" for key, value in summary.items() if key not in HIDDEN)


def _need_terminal(what: str, instead: str) -> None:
    """A curses screen needs a terminal on both ends; without one (a pipe, /dev/null, a service) say so."""
    if not (sys.stdin.isatty() and sys.stdout.isatty()):
        raise InputError(f"{what} is a screen and needs a terminal (ssh -t, or run it in one); {instead}")


def cmd_console(args: argparse.Namespace) -> int:
    from stoch_pi.console.keyboard import run_tcp
    from stoch_pi.console.tcp import parse_listen, read_token

    host, port = parse_listen(args.address, "console")
    _need_terminal("console", "from a script, send it lines: printf 'status\\n' | nc -q1 HOST PORT")
    run_tcp(host, port, read_token(args.token_file) if args.token_file else None)
    return 0


def cmd_install_service(args: argparse.Namespace) -> int:
    from stoch_pi.install import NEXT_STEPS, install_service, planned_files

    for action in install_service(root=args.root, dry_run=args.dry_run):
        print(("would " if args.dry_run else "") + action)
    if args.dry_run:  # what exactly would be written
        for path, text in planned_files(args.root):
            print(f"\n----- {path} -----\n{text}", end="" if text.endswith("\n") else "\n")
        print("-----")
    print(NEXT_STEPS, end="")
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    from stoch_pi.calibration import load_calibration
    from stoch_pi.calibration_tool.tool import calibrate, check_table

    if args.check:
        for i, path in enumerate(args.check):  # every file is checked, and each one's table printed
            if i:
                print()
            for line in check_table(load_calibration(path)):
                print(line)
        return 0
    if args.out is None:
        raise InputError("calibrate: give --out FILE (or --check FILE)")
    for line in calibrate(args.backend, args.out, args.start, args.auto, args.emulated_mounting, args.pace):
        print(line)
    return 0


def cmd_doctor(args: argparse.Namespace) -> int:
    from stoch_pi.data import emulated_calibration
    from stoch_pi.doctor import all_passed, run_doctor
    from stoch_pi.robot_lock import lock_if_robot

    calibration = args.calibration
    if calibration is None:
        calibration = emulated_calibration() if args.backend == "emulated" else Path("/etc/stoch-pi/calibration.yaml")
    with lock_if_robot(args.backend):  # its chip probes are refused while a runtime drives the robot
        service = Path("/etc/stoch-pi/config.yaml")  # the service's, where there is one
        config = args.config or (service if args.backend == "hardware" and service.exists() else None)
        checks = run_doctor(
            args.backend, calibration, robot_path=args.robot, config_path=config, library_path=args.library
        )
    for check in checks:
        print(check.line())
    ok = all_passed(checks)
    print("all checks passed" if ok else "some checks FAILED: see the lines marked FAIL")
    return 0 if ok else 1


def cmd_identify(args: argparse.Namespace) -> int:
    """The routine (``--record``) runs here, on the robot; the fit (``TELEMETRY...``) is the lab's, found through
    the ``stoch_pi.fits`` entry point (the runtime imports no lab module)."""
    if bool(args.record) == bool(args.telemetry):
        raise InputError("identify: give --record FILE (run the routine) or TELEMETRY... --out PROFILE (fit it)")
    if args.telemetry:
        if args.out is None:
            raise InputError("identify TELEMETRY...: give --out PROFILE (the robot profile to write)")
        fits = {ep.name: ep for ep in metadata.entry_points(group="stoch_pi.fits")}
        if "profile" not in fits:
            raise InputError(f"identify TELEMETRY...: the fit comes with {LAB_DISTRIBUTION}")
        return fits["profile"].load()(args.telemetry, args.out, args.report)
    from stoch_pi.identify import record_routine
    from stoch_pi.service import setup_logging

    if args.backend == "hardware" and not (args.legs_free or args.ground):
        raise InputError("identify --record on the robot: put it on its stand, legs free, then add --legs-free "
                         "(or, for the part on the ground, --ground)")  # fmt: skip
    setup_logging()
    summary = record_routine(args)
    print(human_summary(summary))
    return 1 if summary["faults"] or summary.get("routine_stopped") else 0


# ------------------------------------------------------------------------------------------------ bench


def cmd_bench(args: argparse.Namespace) -> int:
    from stoch_pi.bench import run_bench

    if not 1.0 <= args.rate <= 1000.0 or not args.jitter_seconds > 0 or args.repeats < 1:
        raise InputError("bench: --rate 1..1000 Hz, --jitter-seconds > 0, --repeats >= 1")
    if args.soak_hours is not None:
        from stoch_pi.soak import run_soak

        result = run_soak(args.soak_hours, args.rate)
    elif args.consoles:
        from stoch_pi.bench import bench_console_requests, bench_consoles

        result = {"machine": os.uname().machine, "repeats": args.repeats,
                  **bench_console_requests(args.library, args.repeats, rate_hz=args.rate),
                  **bench_consoles(args.library, args.repeats, rate_hz=args.rate)}  # fmt: skip
    else:
        result = run_bench(
            library=args.library,
            repeats=args.repeats,
            rate_hz=args.rate,
            jitter_seconds=args.jitter_seconds,
            backend=args.backend,
        )
    for key, value in result.items():
        if not args.json and key != "verdict":
            print(f"{key:<28} {value}")
    if not args.json and "verdict" in result:
        print(f"\n{result['verdict']}")
    if args.json:
        print(json.dumps(result))
    return 0


# ------------------------------------------------------------------------------------------------ parser


def _run_epilog() -> str:
    from stoch_pi.hal.registry import available_backends

    try:
        gaits = ", ".join(load_library_or_shipped(None).names())
    except InputError as exc:
        gaits = f"(the shipped library did not load: {exc})"
    return (
        f"backends: {', '.join(available_backends())} (sim and emulated come with stoch-pi-sim, hardware needs the "
        f"pi extra and a Raspberry Pi). Shipped gaits: {gaits}. Without --seconds a simulated run is paced in real "
        "time and runs until Ctrl-C or SIGTERM."
    )


def _console_description() -> str:
    from stoch_pi.console import keyboard, protocol

    keys = keyboard.__doc__.split("\n\n")[1].strip()
    return (
        "Drive a running `stoch-pi run --listen HOST:PORT` from the keyboard.\n\nkeys:\n  "
        + keys
        + "\n\nThe same console speaks a line protocol over TCP (one JSON reply per line):\n"
        + protocol.help_text()
    )


RUNTIME_COMMANDS = ("gaits", "run", "calibrate", "console", "install-service", "doctor", "identify", "bench")
LAB_DISTRIBUTION = "stoch-pi-sim (in a checkout: pip install -e ./sim_backend)"


def lab_commands() -> dict[str, tuple[str, str]]:
    """name -> (module, help) of the simulator's and the lab's commands, from the ``stoch_pi.commands`` entry
    points of an installed stoch-pi-sim: read only for a command that is not the runtime's own."""
    found: dict[str, tuple[str, str]] = {}
    for ep in metadata.entry_points(group="stoch_pi.commands"):
        found.update(ep.load())
    return found


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The runtime's command line; the lab's commands are listed (not parsed: each parses its own arguments)
    only when ``command`` is not the runtime's, so ``stoch-pi run`` on the robot reads no lab table."""
    from stoch_pi.config import flag

    p = Parser(prog="stoch-pi", description="On-robot runtime for Stoch-class quadrupeds (kMP gaits).")
    p.add_argument("--version", action="version", version=f"stoch-pi {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser, metavar="COMMAND")
    lab = {} if command in RUNTIME_COMMANDS else lab_commands()
    p.epilog = (
        None if lab else f"The simulator's and the lab's commands (learn, kmp, ...) come with {LAB_DISTRIBUTION}."
    )

    gaits = sub.add_parser("gaits", help="list and inspect gait libraries")
    gsub = gaits.add_subparsers(dest="gaits_command", required=True, parser_class=Parser, metavar="{list,show}")
    g = gsub.add_parser("list", help="the gaits of a library")
    _library_arg(g)
    g.add_argument("--json", action="store_true", help="print a JSON array")
    g.set_defaults(func=cmd_gaits_list)
    g = gsub.add_parser("show", help="one gait in detail")
    g.add_argument("name", help="gait name (stoch-pi gaits list shows them)")
    _library_arg(g)
    g.add_argument("--json", action="store_true", help="print one JSON object")
    g.set_defaults(func=cmd_gaits_show)

    r = sub.add_parser("run", help="walk a gait on a backend (sim, emulated, hardware, null)")
    r.lazy_epilog = _run_epilog
    r.add_argument("--config", type=Path, help="YAML run configuration (flags override it)")
    r.add_argument("--backend", help="where to run: sim, emulated, hardware, null (default sim; see below)")
    r.add_argument("--gait", help="gait to walk (default trot; the shipped ones are listed below)")
    r.add_argument("--seconds", type=flag("seconds"), help="stop after this long (default: until SIGTERM or Ctrl-C)")
    r.add_argument(
        "--mode",
        choices=["walk", "stand", "rest", "limp"],
        help="what to do after soft start (default: stand on hardware, walk on sim/emulated/null)",
    )
    r.add_argument(
        "--realtime",
        action="store_true",
        help="pace a simulated loop on the wall clock (the default without --seconds or with --listen); "
        "otherwise sim and emulated run lockstep, as fast as they can",
    )
    r.add_argument("--gui", action="store_true", help="open the PyBullet window (sim)")
    r.add_argument("--rate", dest="rate_hz", type=flag("rate_hz"), help="control rate, 50..250 Hz (default 100)")
    r.add_argument("--seed", type=flag("seed"), help="simulation seed (sim, emulated; default 0)")
    r.add_argument("--record", type=output_file, help="render the run headless to a .gif (sim)")
    r.add_argument("--telemetry", type=output_file, help="write every tick to this .npz (readable by kmp extract)")
    r.add_argument("--calibration", type=Path, help="calibration file (hardware, emulated)")
    r.add_argument("--robot", type=Path, metavar="PROFILE", help="make the simulated robot this one: a "
                   "stoch-robot/1 profile (servos, latency, offsets, payload, feet; sim, emulated)")  # fmt: skip
    r.add_argument("--listen", help="serve the TCP console on HOST:PORT (127.0.0.1 unless --token-file)")
    r.add_argument("--token-file", type=Path, help="console token (owner-only file); required off loopback")
    r.add_argument(
        "--deadman",
        dest="deadman_s",
        type=flag("deadman_s"),
        help="with --listen, stand after S s without a motion command (default 2; 0 turns it off)",
    )
    r.add_argument("--keyboard", action="store_true", help="drive the robot from this terminal")
    r.add_argument(
        "--gamepad",
        nargs="?",
        const="auto",
        metavar="DEVICE",
        help="drive it from a gamepad (evdev): "
        "the first known one, or this /dev/input/eventN; hold L1/LB to move (README: a gamepad)",
    )
    r.add_argument("--gamepad-map", type=Path, metavar="FILE", help="a YAML layout for the gamepad")
    r.add_argument("--web", metavar="HOST:PORT", help="serve the phone page (127.0.0.1 unless --token-file)")
    r.add_argument("--speed", type=flag("speed"), help="initial frequency scale, 0.3..1.5 (default 1)")
    r.add_argument("--turn", type=flag("turn"), help="initial yaw rate, deg/s, + = left (capped per gait; default 0)")
    r.add_argument("--course", help="walk a course by dead reckoning (velocity and heading, no position feedback): "
                   "square:SIDE[:VX] (m, m/s); the run ends when it is done (lockstep on sim/emulated, as fast as it "
                   "can, unless --realtime); the summary gives course_closing_error_m (sim)")  # fmt: skip
    _library_arg(r)
    r.add_argument("--json", action="store_true", help="last line: one JSON summary object")
    r.set_defaults(func=cmd_run)

    k = sub.add_parser("calibrate", help="calibrate the servos and encoders, or --check a calibration file")
    k.add_argument("--check", type=Path, nargs="+", metavar="FILE", help="validate calibration file(s), print each")
    k.add_argument("--backend", default="hardware", choices=["hardware", "emulated"])
    k.add_argument("--out", type=output_file, help="calibration file to write (the previous one is kept as .bak)")
    k.add_argument("--from", dest="start", type=Path, help="start from this file (channels, PWM; default the template)")
    k.add_argument("--auto", action="store_true", help="encoder-assisted: sweep and fit, you confirm the direction")
    k.add_argument("--emulated-mounting", type=Path, help="the emulated robot's hidden true calibration (tests)")
    k.add_argument(
        "--pace",
        type=flag("calibrate.pace"),
        default=1.0,
        help="emulated only: simulated seconds per wall second (default 1; the tests' simulated person uses 8)",
    )
    k.set_defaults(func=cmd_calibrate)

    n = sub.add_parser("identify", help="measure the robot (--record, on its stand) or fit a robot profile to it")
    n.description = ("--record FILE: on the stand, legs free, each joint in turn stepped and swept while the others "
                     "hold, every tick to FILE's telemetry (--ground: standing on the floor, a slow squat). "
                     "TELEMETRY... --out PROFILE: fit a stoch-robot/1 profile (servo stiffness, damping, "
                     "no-load speed, latency, offset per joint; the payload from the ground part's; with their "
                     "uncertainties) to such telemetry (needs stoch-pi-sim).")  # fmt: skip
    n.add_argument("telemetry", nargs="*", type=Path, help="the routine's telemetry to fit")
    n.add_argument("--record", type=output_file, metavar="FILE", help="run the routine, its telemetry to FILE")
    n.add_argument("--out", type=output_file, metavar="PROFILE", help="the fitted robot profile to write")
    n.add_argument("--report", type=output_dir, metavar="DIR", help="with the fit: measured vs re-simulated traces")
    n.add_argument("--backend", default="hardware", help="hardware, or emulated / sim (held on a stand)")
    n.add_argument("--calibration", type=Path, help="calibration file (hardware, emulated)")
    n.add_argument("--robot", type=Path, metavar="PROFILE", help="the simulated robot is this one (sim, emulated)")
    n.add_argument("--gait", default="trot", help="whose stand pose the joints move about (default trot)")
    n.add_argument("--joints", help="comma-separated joints to excite (default all eight)")
    n.add_argument("--legs-free", action="store_true", help="on the robot: it is on its stand, no foot touching")
    n.add_argument("--ground", action="store_true", help="the part on the ground instead: a slow squat (the payload)")
    n.add_argument("--seed", type=flag("seed"), help="simulation seed (sim, emulated; default 0)")
    n.add_argument("--realtime", action="store_true", help="pace a simulated robot on the wall clock")
    _library_arg(n)
    n.set_defaults(func=cmd_identify)

    c = sub.add_parser(
        "console",
        help="keyboard console for a running stoch-pi (TCP)",
        description=_console_description(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    c.add_argument("address", nargs="?", default="127.0.0.1:7600", help="HOST:PORT (default 127.0.0.1:7600)")
    c.add_argument("--token-file", type=Path)
    c.set_defaults(func=cmd_console)

    i = sub.add_parser("install-service", help="write the systemd unit and a starting config")
    i.add_argument("--dry-run", action="store_true", help="print what would be written")
    i.add_argument("--root", type=output_dir, default=Path("/"), help="install under this root (default /)")
    i.set_defaults(func=cmd_install_service)

    d = sub.add_parser("doctor", help="pre-flight checks before the first walk (nothing moves)")
    d.add_argument("--backend", default="hardware", choices=["hardware", "emulated"], help="default hardware")
    d.add_argument(
        "--calibration", type=Path, help="default /etc/stoch-pi/calibration.yaml (emulated: its own calibration)"
    )
    d.add_argument("--robot", type=Path, metavar="PROFILE", help="this robot's profile: are the gaits verified on "
                   "a robot like it (docs/robot-profile.md)")  # fmt: skip
    _library_arg(d)
    d.add_argument("--config", type=Path, help="the run configuration whose gamepad and phone page to check "
                   "(default /etc/stoch-pi/config.yaml on hardware)")  # fmt: skip
    d.set_defaults(func=cmd_doctor)

    b = sub.add_parser("bench", help="the runtime's own figures on this machine")
    _library_arg(b)
    b.add_argument("--repeats", type=int, default=5, help="runs per figure; the median is reported")
    b.add_argument("--rate", type=float, default=100.0, help="loop rate of the tick and jitter figures (default "
                   "100 Hz, as run's)")  # fmt: skip
    b.add_argument("--jitter-seconds", type=float, default=5.0, help="how long to run the real-time loop")
    b.add_argument("--backend", default="null", choices=["null", "emulated"], help="emulated adds bus traffic figures")
    b.add_argument("--json", action="store_true", help="last line: one JSON object")
    b.add_argument(
        "--soak-hours",
        type=float,
        metavar="H",
        help="instead: H hours of loop time with telemetry (lockstep), RSS start/end, rows after kill -9",
    )
    b.add_argument("--consoles", action="store_true", help="instead: the tick with no console, a gamepad, the "
                   "phone page and both connected, side by side (real time, 1 s each, --repeats rounds)")  # fmt: skip
    b.set_defaults(func=cmd_bench)
    for name, (_, summary) in lab.items():
        sub.add_parser(name, help=summary, add_help=False)
    return p


# where a missing module comes from: the runtime's pi extra, or the simulator's distribution and its extras
EXTRAS = {"adafruit_pca9685": "stoch-pi[pi]", "smbus2": "stoch-pi[pi]", "spidev": "stoch-pi[pi]",
          "sim_backend": "stoch-pi-sim", "pybullet": "stoch-pi-sim", "scipy": "stoch-pi-sim[analysis]",
          "matplotlib": "stoch-pi-sim[analysis]", "gymnasium": "stoch-pi-sim[learn]"}  # fmt: skip


def _missing_extra(module: str | None) -> str:
    root = (module or "?").split(".")[0]
    extra = EXTRAS.get(root)
    if extra is None:
        return f"this command needs the Python module {root!r}, which is not installed"
    where = " (in a checkout: pip install -e ./sim_backend" + extra.removeprefix("stoch-pi-sim") + ")"
    return f"this command needs {extra}{where if extra.startswith('stoch-pi-sim') else ''}: no module {root!r}"


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        lab = {} if not argv or argv[0] in RUNTIME_COMMANDS else lab_commands()
        if argv and argv[0] in lab:
            return import_module(lab[argv[0]][0]).main(argv[1:])
        if argv and not lab and argv[0] not in RUNTIME_COMMANDS and not argv[0].startswith("-"):
            raise InputError(f"unknown command {argv[0]!r}: the runtime's are {', '.join(RUNTIME_COMMANDS)}; the "
                             f"simulator's and the lab's come with {LAB_DISTRIBUTION}")  # fmt: skip
        args = build_parser(argv[0] if argv else None).parse_args(argv)
        return args.func(args)
    except InputError as exc:
        print(f"stoch-pi: error: {exc}", file=sys.stderr)
        return 2
    except (FileExistsError, IsADirectoryError, NotADirectoryError) as exc:  # a path of the user's, wrong kind
        print(f"stoch-pi: error: {exc.filename}: {exc.strerror.lower()}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as exc:  # an offline command without its extra
        print(f"stoch-pi: error: {_missing_extra(exc.name)}", file=sys.stderr)
        return 2
    except FaultError as exc:
        print(f"stoch-pi: fault: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # stdout closed early (| head): not an error of ours, and no traceback
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
