"""How well the shipped gaits steer, in simulation, through the whole runtime: the figures of the steering work.

    stoch-pi bench-steering tracking            # yaw-rate command -> achieved: nominal, randomised
    stoch-pi bench-steering hold --trials 20    # heading hold: 30 s nominal and on randomised robots
    stoch-pi bench-steering course --trials 10  # square:2 closing error, nominal and randomised
    stoch-pi bench-steering step                # what bounds the hold: dead time and own wander
    stoch-pi bench-steering arcs                # the trot's fastest turns while walking on (vel)
    stoch-pi bench-steering trace --gaits pace --robot 15   # one walk, second by second: why it failed

Heading error is the true heading's largest deviation from the one walking started with (ground truth), while
walking with its heading held, as ``walk`` does (and, to compare, open loop: ``hold_heading`` off):
instantaneous, and cycle-averaged (the body yaws back and forth within every stride by the gait's own design; the
average over one gait cycle is where the robot is heading; ``heading_errors``). Randomised robots are
``stoch-pi bench-randomised``'s (seeded: trial k is the same robot in every run); ``tracking``, ``hold`` and
``course`` also walk the nominal robot nudged (``randomised.nudged``: every joint started within 1e-5 rad of the
model's pose), because one nominal run of a gait that wanders is one draw of a chaotic walk, whose last bits
differ from machine to machine with the BLAS kernel numpy runs on. Results are Markdown tables.

``step`` measures the two things no heading loop can beat: how long after a step of u (0 to the arc, +-0.5, at
``STEP_AT_S`` of open-loop walking) the heading starts to move the commanded way (the *dead time*, from a ramp
fitted to the cycle-averaged heading; ``step_figures``), and how fast the gait's own cycle-averaged heading
wanders with u held at 0 (its largest change over any one second before the step). A loop that waits L seconds
to see its correction act lets a wander of w deg/s grow to about w·L before it is caught, on top of the swing
within a cycle.

``trace`` walks one gait on one robot (``--robot K``, ``--nudge K``, default nominal) with its heading held, or
``--turn`` a yaw rate, and prints a row per second: the turning amount u (mean, least, most), the controller's
heading error and integral, the true heading and the forward speed. ``hold --per-robot`` lists every robot's
figures after a gait's row: which robots a median and a worst come from.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing as mp
import sys
from pathlib import Path

import numpy as np

from sim_backend.backend import SimBackend
from sim_backend.lab.evaluate import heading_wander_deg
from sim_backend.lab.randomised import backend_for
from sim_backend.lab.turning_search import walk
from stoch_pi.cli import Parser, output_dir
from stoch_pi.control.controller import Controller, ControllerConfig, Mode
from stoch_pi.control.loop import Runtime
from stoch_pi.control.odometry import TruthTracker
from stoch_pi.control.steering import SteeringConfig
from stoch_pi.course import CourseDriver, closing_error, parse_course
from stoch_pi.data import default_gait_library
from stoch_pi.errors import InputError
from stoch_pi.fileio import invoked_command, provenance
from stoch_pi.gait_file import load_library

STEP_AT_S, STEP_SECONDS = 8.0, 14.0
TRACK_SECONDS = 6.0
TRACK_SETTLE_S = 5.0  # the command is given with walk; the first seconds of walking close its initial lag


def _library():
    return load_library(default_gait_library())


def _track(job):
    gait, command, k = job
    lib = _library()
    backend = backend_for(k)
    w = walk(lib, gait, None, TRACK_SETTLE_S + TRACK_SECONDS, backend=backend, yaw_rate_deg_s=command,
             settle_s=TRACK_SETTLE_S)  # fmt: skip
    return gait, command, k, w


def heading_errors(yaw_deg, rate_hz: float, frequency_hz: float) -> tuple[float, float]:
    """The largest |heading - first heading| of a trace (deg, one sample a tick): instantaneous, and of the
    heading averaged over one gait cycle (the stride's own yaw swing averaged out)."""
    yaw = np.asarray(yaw_deg, dtype=float) - yaw_deg[0]
    n = max(1, round(rate_hz / frequency_hz))
    mean = np.convolve(yaw, np.ones(n) / n, mode="valid") if yaw.size >= n else yaw[:1]
    return float(np.abs(yaw).max()), float(np.abs(mean).max())


def _robots(args) -> tuple:
    """What a figure walks, in order: the nominal robot, ``args.nudges`` nudged ones, ``args.trials`` randomised."""
    return (None, *(("nudged", k) for k in range(args.nudges)), *range(args.trials))


def _hold(job):
    gait, k, seconds, hold = job
    backend = backend_for(k)
    truth = TruthTracker(backend)
    controller = Controller(_library(), gait, ControllerConfig(steering=SteeringConfig(hold_heading=hold)))
    yaw = []

    def observe(record):
        truth.after_tick()
        if controller.mode is Mode.WALK and not controller.status()["pose_move"]:
            yaw.append(math.degrees(truth.yaw_unwrapped))

    rt = Runtime(backend, controller, observers=[observe])
    controller.request_mode(Mode.WALK)
    with backend:
        rt.run(seconds, until=lambda r: truth.fell)
    worst, averaged = heading_errors(yaw or [0.0], backend.rate_hz, controller.library[gait].frequency_hz)
    return gait, k, worst, averaged, truth.distance() / seconds, truth.fell, [f.kind for f in rt.safety.faults]


def step_figures(yaw_deg, rate_hz: float, frequency_hz: float) -> tuple[float, float, float]:
    """From a heading trace (deg, one sample a tick; u stepped at STEP_AT_S): the dead time L (s) and yaw rate w
    (deg/s) of the ramp ``heading = h0 + w·max(0, t - L)`` that fits the cycle-averaged heading best after the
    step (least squares over L in 10 ms steps: the whole response, not one noisy crossing), and the gait's own
    wander before it (the largest change of the cycle-averaged heading over one second, u = 0)."""
    n = max(1, round(rate_hz / frequency_hz))  # one gait cycle of ticks
    mean = np.convolve(yaw_deg, np.ones(n) / n, mode="valid")  # mean[i]: ticks i .. i+n-1, centred at i+(n-1)/2
    t = (np.arange(mean.size) + (n - 1) / 2) / rate_hz - STEP_AT_S
    faded_in = math.ceil(4.0 * rate_hz - (n - 1) / 2)  # the first cycle centred 4 s in (faded in, u = 0)
    wander = heading_wander_deg(yaw_deg[faded_in : round(STEP_AT_S * rate_hz)], rate_hz, frequency_hz)
    after = t >= 0.0
    t, h = t[after], mean[after] - mean[after][0]
    best = (math.inf, 0.0, 0.0)
    for lag in np.arange(0.0, t[-1] - 1.0, 0.01):
        ramp = np.maximum(t - lag, 0.0)
        w = float(ramp @ h / (ramp @ ramp))
        best = min(best, (float(np.sum((h - w * ramp) ** 2)), float(lag), w))
    return best[1], best[2], wander


def _step(job):
    gait, u = job
    backend = SimBackend()
    truth = TruthTracker(backend)
    controller = Controller(_library(), gait)
    yaw = []

    def observe(record):
        truth.after_tick()
        controller.steering.open_loop_u = 0.0 if record.t < STEP_AT_S else u
        yaw.append(math.degrees(truth.yaw_unwrapped))

    rt = Runtime(backend, controller, observers=[observe])
    controller.request_mode(Mode.WALK)
    with backend:
        rt.run(STEP_SECONDS, until=lambda r: truth.fell)
    return gait, u, *step_figures(yaw, backend.rate_hz, controller.library[gait].frequency_hz), truth.fell


TRACE_COLUMNS = ("t_s", "u_mean", "u_min", "u_max", "error_deg", "bias_deg_s", "heading_deg", "forward_mps")


def trace_rows(gait: str, which, seconds: float, turn_deg_s: float | None = None) -> list[tuple[float, ...]]:
    """One walk of ``gait`` on robot ``which`` (``randomised.backend_for``), one row (TRACE_COLUMNS) per whole
    second from the first: the heading relative to the one at the start, the speed along the body's heading."""
    backend = backend_for(which)
    truth = TruthTracker(backend)
    controller = Controller(_library(), gait)
    ticks: list[tuple[float, ...]] = []

    def observe(record):
        truth.after_tick()
        s, gt = controller.steering, truth.last
        forward = float(gt.velocity[0] * math.cos(gt.yaw) + gt.velocity[1] * math.sin(gt.yaw))
        ticks.append((truth.t, s.u, s.error_deg, s.bias_deg_s, math.degrees(truth.yaw_unwrapped), forward))

    rt = Runtime(backend, controller, observers=[observe])
    controller.request_mode(Mode.WALK)
    if turn_deg_s is not None:
        controller.request_turn(turn_deg_s)
    with backend:
        rt.run(seconds, until=lambda r: truth.fell)
    if not ticks:  # --seconds 0
        return []
    a = np.array(ticks)
    rows = []
    for second in range(math.ceil(a[-1, 0] - 1e-9)):  # the last one partial if it fell
        w = a[(a[:, 0] > second) & (a[:, 0] <= second + 1)]
        u = w[:, 1]
        rows.append((float(second), u.mean(), u.min(), u.max(), w[:, 2].mean(), w[:, 3].mean(), w[-1, 4],
                     w[:, 5].mean()))  # fmt: skip
    return rows


def trace(args, pool) -> None:
    gait = (args.gaits or ["trot"])[0]
    which = ("nudged", args.nudge) if args.nudge is not None else args.robot
    print(f"| {' | '.join(TRACE_COLUMNS)} |")
    print("|" + "---|" * len(TRACE_COLUMNS))
    for row in trace_rows(gait, which, args.seconds, args.turn):
        print("| " + " | ".join(f"{v:+.2f}" if i else f"{v:g}" for i, v in enumerate(row)) + " |", flush=True)


ARC_COMMANDS = [(vx, wz) for wz in (15.0, -15.0, 18.0, -18.0, 20.0, -20.0) for vx in (0.2, 0.3, 0.4)]


def _arc(job):
    gait, vx, wz = job
    return gait, vx, wz, walk(_library(), gait, None, TRACK_SETTLE_S + TRACK_SECONDS, velocity=(vx, wz),
                              settle_s=TRACK_SETTLE_S)  # fmt: skip


def _course(job):
    gait, k, spec = job
    backend = backend_for(k)
    truth = TruthTracker(backend)
    controller = Controller(_library(), gait)
    course = CourseDriver(parse_course(spec), controller, backend.period)
    rt = Runtime(backend, controller, observers=[lambda *_: truth.after_tick(), course])
    controller.request_mode(Mode.WALK)
    with backend:
        rt.run(180.0, until=lambda r: course.over or truth.fell)
        rt.run(1.0)
    return gait, k, closing_error(truth.start_xy, truth.last.position[:2]), course.done, truth.fell, truth.t


def tracking(args, pool) -> None:
    """Nominal, a row per command, with the median and worst error of the nominal robot nudged (as ``hold``);
    then on the randomised robots, a row per gait: how many of its trials (every command on every robot) tracked
    within 20 %, and the median and worst error."""
    lib = _library()
    commands = []
    for gait in args.gaits or lib.names():
        cap = lib[gait].turning.max_yaw_rate_deg_s
        commands += [(gait, float(c)) for c in (5, -5, 10, -10, cap, -cap) if abs(c) <= cap + 1e-9]
    robots = _robots(args)
    window = f"{TRACK_SETTLE_S:g}..{TRACK_SETTLE_S + TRACK_SECONDS:g} s"
    print(f"| gait | command deg/s | achieved deg/s (mean over {window}) | error | "
          f"nominal nudged error, median / worst of {args.nudges} | forward m/s | fell |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    randomised: dict[str, list[float]] = {}
    for gait, command in commands:
        rows = pool.map(_track, [(gait, command, k) for k in robots])
        errs = [abs(w.yaw_rate_deg_s - command) / abs(command) for *_, w in rows]
        near = errs[1 : 1 + args.nudges]
        randomised.setdefault(gait, []).extend(errs[1 + args.nudges :])
        w = rows[0][3]
        spread = f"{100 * np.median(near):.0f} / {100 * max(near):.0f} %" if near else "-"
        cells = [gait, f"{command:+.1f}", f"{w.yaw_rate_deg_s:+.2f}", f"{100 * errs[0]:.0f} %", spread,
                 f"{w.forward_mps:.3f}", str(w.fell)]  # fmt: skip
        print("| " + " | ".join(cells) + " |", flush=True)
    if args.trials:
        print("\n| gait | randomised robots x commands | within 20 % | median error | worst error |")
        print("|---|---|---|---|---|")
        for gait, errs in randomised.items():
            print(f"| {gait} | {args.trials} x {len(errs) // args.trials} | {sum(e < 0.2 for e in errs)}/{len(errs)} | "
                  f"{100 * np.median(errs):.0f} % | {100 * max(errs):.0f} % |")  # fmt: skip


def hold(args, pool) -> None:
    """A row per gait and steering: the nominal robot, the nominal one nudged (``args.nudges`` draws: a gait whose
    heading wanders is chaotic, and its one nominal figure is a draw of these), the randomised robots."""
    lib = _library()
    lines = [f"| gait | steering | max heading error ({args.seconds:g} s), instantaneous / cycle-averaged: nominal | "
             f"nominal nudged, median / worst of {args.nudges} | randomised median | worst ({args.trials} trials) | "
             "speed nominal / randomised median / worst m/s | backwards | falls | faults |",
             "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    print("\n".join(lines))
    robots = _robots(args)
    walked = {}  # (gait, held) -> rows, for the results page
    for gait in args.gaits or lib.names():
        for hold in (True, False):
            rows = walked[gait, hold] = pool.map(_hold, [(gait, k, args.seconds, hold) for k in robots])
            nominal, near, rand = rows[0], rows[1 : 1 + args.nudges], rows[1 + args.nudges :]
            errs, averaged = [r[2] for r in rand], [r[3] for r in rand]
            faults = sorted({f for r in rows for f in r[6]})
            speeds = [r[4] for r in rand]
            spread = _median_worst([r[2] for r in near], [r[3] for r in near])
            lines.append(f"| {gait} | {'held' if hold else 'off'} | {nominal[2]:.1f} / {nominal[3]:.1f} deg | "
                         f"{spread} | {np.median(errs):.1f} / {np.median(averaged):.1f} deg | "
                         f"{max(errs):.1f} / {max(averaged):.1f} deg | "
                         f"{nominal[4]:.2f} / {np.median(speeds):.2f} / {min(speeds):.2f} | "
                         f"{sum(v < 0.0 for v in speeds)} | {sum(r[5] for r in rows)} | "
                         f"{faults or 'none'} |")  # fmt: skip
            print(lines[-1], flush=True)
            if args.per_robot:
                for _, k, worst, averaged, speed, fell, kinds in rows:
                    print(f"|  | {_robot_name(k)} | {worst:.1f} / {averaged:.1f} deg | | | | {speed:.2f} | | "
                          f"{fell} | {kinds or 'none'} |")  # fmt: skip

    if args.out is not None:
        for path in _hold_page(args, lines, walked):
            print(path)


def _hold_page(args, lines: list[str], walked: dict) -> list[Path]:
    """``hold``'s results page: the table as printed, and a figure of every robot's largest heading error."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    args.out.mkdir(parents=True, exist_ok=True)
    gaits = list(dict.fromkeys(g for g, _ in walked))
    fig, ax = plt.subplots(figsize=(8.5, 0.55 * len(gaits) + 1.4))
    for k, gait in enumerate(gaits):
        y = len(gaits) - 1 - k
        for held, dy, colour in ((True, 0.15, "tab:blue"), (False, -0.15, "0.55")):
            rows = walked[gait, held]
            rand = [r[2] for r in rows[1 + args.nudges :]]
            label = ("heading held" if held else "open loop") + ": randomised robots" if k == 0 else None
            ax.plot(rand, [y + dy] * len(rand), "|", color=colour, ms=9, mew=1.5, label=label)
            ax.plot(rows[0][2], y + dy, "D", color=colour, ms=6, label="its nominal robot" if k == 0 else None)
    ax.set_yticks(range(len(gaits)), gaits[::-1])
    ax.set_xscale("log")
    ax.set_xlabel(f"largest heading error over {args.seconds:g} s (deg, log scale)")
    ax.grid(axis="x", alpha=0.3, which="both")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    figure = args.out / "heading-hold.png"
    fig.savefig(figure, dpi=110, bbox_inches="tight")
    plt.close(fig)
    page = args.out / "heading-hold.md"
    text = [f"# Heading hold, {args.seconds:g} s, written by `{invoked_command()}`", "",
            f"Each gait walks straight {args.seconds:g} s on the nominal robot, the nominal one nudged "
            f"({args.nudges} draws) and {args.trials} randomised robots, with the heading held (as `walk` walks) and "
            "open loop (as the gaits were searched). Made from commit "
            f"{provenance(invoked_command())['commit']}.", "", *lines, "",
            f"![heading hold]({figure.name})", ""]  # fmt: skip
    page.write_text("\n".join(text))
    return [page, figure]


def _robot_name(k) -> str:
    return "nominal" if k is None else f"nudged {k[1]}" if isinstance(k, tuple) else f"robot {k}"


def _median_worst(errors: list[float], averaged: list[float]) -> str:
    if not errors:
        return "-"
    return (f"{np.median(errors):.1f} / {np.median(averaged):.1f}, "
            f"{max(errors):.1f} / {max(averaged):.1f} deg")  # fmt: skip


def step(args, pool) -> None:
    lib = _library()
    print(f"| gait | step of u at {STEP_AT_S:g} s | dead time (ramp fit) | yaw rate after it | "
          "own heading wander with u = 0, over 1 s | fell |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    for gait, u, dead, rate, wander, fell in pool.imap(
        _step, [(g, u) for g in args.gaits or lib.names() for u in (0.5, -0.5)]
    ):
        print(f"| {gait} | 0 -> {u:+g} | {dead:.2f} s | {rate:+.1f} deg/s | {wander:.1f} deg | {fell} |", flush=True)


def arcs(args, pool) -> None:
    """``vel VX WZ`` at fast yaw rates: how fast a gait turns while still walking on (the trot at least 15 deg/s
    at 0.2 m/s or more is asked of it)."""
    window = f"{TRACK_SETTLE_S:g}..{TRACK_SETTLE_S + TRACK_SECONDS:g} s"
    print(f"| gait | vel VX WZ | achieved deg/s (mean over {window}) | forward m/s | fell |")
    print("|---|---|---|---|---|")
    jobs = [(g, vx, wz) for g in args.gaits or ["trot"] for vx, wz in ARC_COMMANDS]
    for gait, vx, wz, w in pool.imap(_arc, jobs):
        print(f"| {gait} | {vx:g} {wz:+g} | {w.yaw_rate_deg_s:+.2f} | {w.forward_mps:.3f} | {w.fell} |", flush=True)


def course(args, pool) -> None:
    """A row per gait: the nominal robot, the nominal one nudged (as ``hold``), the randomised robots."""
    lib = _library()
    print(f"| gait | course | nominal closing error | nominal nudged, median / worst of {args.nudges} | "
          f"randomised median | worst ({args.trials} trials) | done | falls |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    robots = _robots(args)
    for gait in args.gaits or ["trot"]:
        lib[gait]
        rows = pool.map(_course, [(gait, k, args.course) for k in robots])
        near = [r[2] for r in rows[1 : 1 + args.nudges]]
        rand = [r[2] for r in rows[1 + args.nudges :]] or [float("nan")]
        spread = f"{np.median(near):.2f} / {max(near):.2f} m" if near else "-"
        print(f"| {gait} | {args.course} | {rows[0][2]:.2f} m | {spread} | {np.median(rand):.2f} m | "
              f"{max(rand):.2f} m | {sum(r[3] for r in rows)}/{len(rows)} | {sum(r[4] for r in rows)} |",
              flush=True)  # fmt: skip


def parser() -> Parser:
    p = Parser(prog="stoch-pi bench-steering", description=__doc__.split("\n\n")[0])
    p.add_argument("figure", choices=["tracking", "hold", "course", "step", "arcs", "trace"])
    p.add_argument("--gaits", type=lambda s: [g for g in s.split(",") if g], default=[])
    p.add_argument("--trials", type=int, default=20, help="randomised robots (tracking, hold, course)")
    p.add_argument("--seconds", type=float, default=30.0, help="heading-hold (and trace) horizon")
    p.add_argument("--nudges", type=int, default=10, help="nominal robots nudged (randomised.nudged)")
    p.add_argument("--course", default="square:2", help="course spec (see stoch-pi run --help)")
    p.add_argument("--per-robot", action="store_true", help="hold: every robot's figures after its gait's row")
    p.add_argument(
        "--out",
        type=output_dir,
        help="hold, tracking, course: also write a results page here "
        "(heading-hold.md and .png, steering-tracking.md, steering-course.md)",
    )
    p.add_argument("--robot", type=int, default=None, help="trace: randomised robot K (default the nominal one)")
    p.add_argument("--nudge", type=int, default=None, help="trace: the nominal robot nudged, draw K")
    p.add_argument("--turn", type=float, default=None, help="trace: a yaw-rate command (deg/s), not a held heading")
    p.add_argument("--workers", type=int, default=max(1, mp.cpu_count()))
    return p


PAGES = {
    "tracking": (
        "Yaw-rate tracking",
        "Each gait told yaw rates while walking (5..11 s after the command): the "
        "rate achieved on the nominal robot, the nominal one nudged and the randomised robots.",
    ),
    "course": (
        "Courses by dead reckoning",
        "Each gait walks the course with no position feedback: how far from "
        "its start it ends, on the nominal robot, the nominal one nudged and the randomised robots.",
    ),
}


class _Tee:
    """Standard output, kept as well: a results page is the tables as printed."""

    def __init__(self, out):
        self.out, self.lines = out, []

    def write(self, text: str) -> int:
        self.lines.append(text)
        return self.out.write(text)

    def flush(self) -> None:
        self.out.flush()


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.out is not None and args.figure not in ("hold", *PAGES):
        raise InputError(f"--out: {args.figure} writes no results page (hold, {', '.join(PAGES)} do)")
    tee = _Tee(sys.stdout) if args.out is not None and args.figure in PAGES else None
    with mp.get_context("fork").Pool(args.workers) as pool, contextlib.redirect_stdout(tee or sys.stdout):
        figures = {"tracking": tracking, "hold": hold, "course": course, "step": step, "arcs": arcs, "trace": trace}
        figures[args.figure](args, pool)
    if tee is not None:
        title, what = PAGES[args.figure]
        args.out.mkdir(parents=True, exist_ok=True)
        page = args.out / f"steering-{args.figure}.md"
        page.write_text(f"# {title}, written by `{invoked_command()}`\n\n{what} Made from commit "
                        f"{provenance(invoked_command())['commit']}.\n\n{''.join(tee.lines).strip()}\n")  # fmt: skip
        print(page)
    return 0
