"""``stoch-pi run``: put a gait library on a backend and walk, from soft start to an orderly rest.

Order of events: load and check everything (library, calibration, config) before any output is enabled;
open the backend; one limp tick, so the safety layer has looked at the robot; then the start mode, refused as on
the console while a fault's cause is present (a tilted robot stays limp); serve the console; tick until the time
is up or a stop signal (TERM, INT, HUP, QUIT); then crouch into the rest pose, cut the outputs, flush the
telemetry, and report.

After a run that had a fault (its exit 1), under systemd (``$STATE_DIRECTORY``), a marker stays behind (the unit's
``ExecStopPost`` leaves it after an end the run could not record: the watchdog's kill, a crash): the next start
comes up limp, whatever its configured mode, until an operator's command powers the robot (``FaultMarker``).
A service restarted after a fault must not stand the robot up with nobody beside it.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import signal
import threading
import time
from pathlib import Path

from stoch_pi.calibration import load_calibration
from stoch_pi.config import RunOptions
from stoch_pi.console.arbiter import Arbiter
from stoch_pi.console.tcp import TcpConsole, check_bind, listen_socket, parse_listen, read_token
from stoch_pi.control.controller import Controller, Mode, limit_mps
from stoch_pi.control.loop import Runtime, TickRecord
from stoch_pi.control.odometry import TruthTracker
from stoch_pi.control.safety import Safety
from stoch_pi.control.telemetry import Telemetry
from stoch_pi.course import CourseDriver, closing_error, parse_course
from stoch_pi.data import default_gait_library
from stoch_pi.errors import InputError
from stoch_pi.gait_file import load_library
from stoch_pi.hal.registry import open_backend
from stoch_pi.robot_lock import lock_if_robot
from stoch_pi.service import Notifier

log = logging.getLogger("stoch_pi.run")
STOP_BUDGET_S = 1.5  # SIGTERM -> rest -> limp within this much loop time
# Every signal that would otherwise end the process at once ends it in order instead: rest, limp, telemetry.
# SIGHUP is an ssh session that dropped; SIGQUIT is Ctrl-\. (SIGKILL cannot be caught: the telemetry stream
# is on disk up to its last flush.)
STOP_SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP, signal.SIGQUIT)


class WalkTimer:
    """Observer: the time spent walking, the IMU's yaw rate and the heading error meanwhile, and the distance
    covered (ground truth, where known)."""

    def __init__(self, tracker: TruthTracker | None, period: float):
        self.tracker, self.period = tracker, period
        self.walk_s = 0.0
        self.walk_distance = 0.0
        self.yaw_rate_sum = 0.0
        self.heading_error_max = 0.0
        self._walk_ticks = 0
        self._d_prev = 0.0
        self.first_tick: float | None = None

    def __call__(self, record: TickRecord) -> None:
        if self.first_tick is None:
            self.first_tick = time.monotonic()
        walking = record.mode is Mode.WALK
        if walking:
            self.walk_s += self.period
            self._walk_ticks += 1
            self.yaw_rate_sum += record.yaw_rate_deg_s
            self.heading_error_max = max(self.heading_error_max, abs(record.heading_error_deg))
        if self.tracker is None:
            return
        self.tracker.after_tick()
        d = self.tracker.distance()
        if walking:
            self.walk_distance += d - self._d_prev
        self._d_prev = d

    def yaw_rate(self) -> float:
        return self.yaw_rate_sum / self._walk_ticks if self._walk_ticks else 0.0


class FaultMarker:
    """The state directory's record of a run that had a fault. ``pending`` while it exists; the observer
    removes it once the robot is powered again, which from a limp start only an operator's command does."""

    NAME = "fault-exit"

    def __init__(self, state_dir: str | None):
        self.path = Path(state_dir) / self.NAME if state_dir else None
        self.pending = self.path is not None and self.path.exists()

    def reason(self) -> str:
        with contextlib.suppress(OSError, UnicodeDecodeError):
            return self.path.read_text(encoding="utf-8").strip()[:200]
        return "unknown"

    def leave(self, why: str) -> None:
        if self.path is None:
            return
        try:
            self.path.write_text(why + "\n", encoding="utf-8")
        except OSError as exc:
            log.error("cannot leave the fault marker %s: %s", self.path, exc.strerror or exc)

    def __call__(self, record: TickRecord) -> None:
        if self.pending and record.command.enabled:
            self.pending = False
            with contextlib.suppress(OSError):
                self.path.unlink()
            log.info("fault marker cleared: an operator powered the robot")


class FaultLogger:
    """Observer: one log line per new fault, per pause of the loop, and per mode change (never per tick)."""

    def __init__(self):
        self._mode = None
        self._pauses = 0

    def __call__(self, record: TickRecord) -> None:
        for f in record.faults:
            log.warning("fault %s at t=%.2f s: %s", f.kind, f.t, f.detail)
        if record.pauses != self._pauses:
            self._pauses = record.pauses
            log.warning("the loop was paused (%d so far, %.1f s in all): resumed where it was held",
                        record.pauses, record.paused_s)  # fmt: skip
        if record.mode is not self._mode:
            log.info("mode %s (gait %s)", record.mode, record.gait)
            self._mode = record.mode


def _backend_options(options: RunOptions) -> dict:
    out = {"rate_hz": options.rate_hz, "realtime": options.realtime, "seed": options.seed}
    if options.gui:
        out["gui"] = True
    if options.record is not None:
        out["record"] = options.record
    if options.calibration is not None:
        out["calibration"] = options.calibration
    if options.output_enable_gpio is not None:
        out["output_enable_gpio"] = options.output_enable_gpio
    if options.robot is not None:
        out["robot_profile"] = options.robot
    if options.on_stand:
        out["on_stand"] = True
    return out


def run(options: RunOptions, routine=None) -> dict:
    """``routine(controller)``: makes an observer that drives that controller (``identify.ExcitationDriver``); the
    run ends a second after the observer is ``over``."""
    library = load_library(options.library or default_gait_library())
    library[options.gait]  # an unknown gait is bad input, before anything moves
    if options.robot is not None and options.backend not in ("sim", "emulated"):
        raise InputError(f"--robot: a profile makes a simulated robot (sim, emulated), not the {options.backend} one")
    if options.calibration is not None:  # a file given is a file checked, whether this backend reads it or not
        load_calibration(options.calibration)
    token = read_token(options.token_file) if options.token_file else None
    console_args = None
    if options.listen:  # checked before the backend opens: a bad console setting moves nothing
        host, port = parse_listen(options.listen)
        check_bind(host, token)
        console_args = (host, port, token)
    web_address = _web_address(options.web, token) if options.web else None
    gamepad_layout = _gamepad_layout(options) if options.gamepad or options.gamepad_map else None
    controller = Controller(library, options.gait, options.controller)
    if options.speed is not None:
        controller.request_speed(options.speed)
    if options.turn is not None:  # a gait that cannot turn refuses it here, before anything moves
        controller.request_turn(options.turn)
    course = CourseDriver(parse_course(options.course), controller, 1.0 / options.rate_hz) if options.course else None
    if course is not None:
        v_max = controller.require_forward_speed("--course")  # the course needs the speed curve and turning
        if not controller.require_steering().turning.max_yaw_rate_deg_s > 0.0:
            raise InputError(f"--course: {options.gait} cannot turn (its yaw rate is capped at 0 deg/s); walk another")
        if course.vx is not None and not course.vx <= v_max:
            raise InputError(f"--course: VX must be at most {limit_mps(v_max)} m/s for {options.gait}")
    with contextlib.ExitStack() as claims:  # released in reverse: the lock last
        claims.enter_context(lock_if_robot(options.backend))  # first of all: one runtime per robot
        telemetry = None
        if options.telemetry:  # the path is claimed (the stream opened) before anything moves
            telemetry = Telemetry(options.telemetry, library.names(), max_bytes=options.telemetry_max_mb << 20,
                                  notes=options.telemetry_notes)  # fmt: skip
            claims.callback(telemetry.close)  # after the backend is closed; no ticks: the old file stays
        if console_args is not None:  # bound before the backend opens: a port in use touches nothing
            host, port, token = console_args
            console_args = (claims.enter_context(listen_socket(host, port)), token)
        consoles = Consoles(console_args, token, gamepad_layout)
        if web_address is not None:
            consoles.web_listener = claims.enter_context(listen_socket(*web_address))
        notifier = Notifier()
        marker = FaultMarker(os.environ.get("STATE_DIRECTORY", "").split(":")[0])
        mode = options.start_mode()
        if marker.pending and mode != "limp":
            log.warning("the last run ended on a fault (%s): starting limp, not %s, until an operator's command",
                        marker.reason(), mode)  # fmt: skip
            mode = "limp"
        log.debug("settings: %s", options.summary())
        try:
            driver = course or (routine(controller) if routine is not None else None)
            summary = _run(options, library, controller, notifier, telemetry, consoles, driver, mode, marker)
        except BaseException as exc:
            if not isinstance(exc, InputError):
                marker.leave(f"{type(exc).__name__}: {exc}")
            raise
    if summary["faults"]:
        last = summary["faults"][-1]
        marker.leave(f"{last['kind']}: {last['detail']}")
    return summary


def _web_address(text: str, token: str | None) -> tuple[str, int]:
    try:
        import websockets  # noqa: F401
    except ImportError:
        raise InputError("--web needs the websockets library: pip install 'stoch-pi[web]'") from None
    host, port = parse_listen(text, "--web")
    check_bind(host, token)
    return host, port


def _gamepad_layout(options: RunOptions):
    """The mapping file's layout (None: the device's own), checked before anything moves."""
    try:
        from stoch_pi.console.gamepad import load_layout
    except ImportError:
        raise InputError(
            "--gamepad needs evdev: pip install 'stoch-pi[gamepad]' (or apt install python3-evdev)"
        ) from None
    return load_layout(options.gamepad_map) if options.gamepad_map else None


class Consoles:
    """Every console a run serves, on one arbiter: the TCP console, the phone page, the gamepad, the keyboard."""

    def __init__(self, tcp_args, token: str | None, gamepad_layout):
        self.tcp_args, self.token, self.gamepad_layout = tcp_args, token, gamepad_layout
        self.web_listener = None
        self.arbiter = Arbiter()
        self._closing: list = []
        self._stop = threading.Event()

    def start(self, runtime: Runtime, options: RunOptions) -> None:
        if self.tcp_args is not None:
            listener, token = self.tcp_args
            deadman = options.console_deadman_s()
            tcp = TcpConsole(runtime, token=token, deadman_s=deadman, listener=listener, arbiter=self.arbiter)
            self._closing.append(tcp.start())
            log.info("console on %s:%d (deadman %s)", *tcp.address, f"{deadman:g} s" if deadman else "off")
        if self.web_listener is not None:
            from stoch_pi.console.web import WebConsole

            web = WebConsole(runtime, self.web_listener, self.token, self.arbiter)
            self._closing.append(web.start())
            log.info("phone page on http://%s:%d/", *web.address)
        if options.gamepad:
            from stoch_pi.console.gamepad import Link, run_device

            device = None if options.gamepad == "auto" else options.gamepad
            link = Link(runtime, self.arbiter)
            pad = threading.Thread(target=run_device, args=(link, self._stop.is_set, device, self.gamepad_layout),
                                   name="gamepad", daemon=True)  # fmt: skip
            pad.start()
            self._closing.append(pad)

    def start_keyboard(self, runtime: Runtime) -> None:
        from stoch_pi.console.keyboard import run_in_process

        keyboard = threading.Thread(target=run_in_process, args=(runtime, self.arbiter), name="keyboard", daemon=True)
        keyboard.start()

    def close(self) -> None:
        self._stop.set()
        for each in reversed(self._closing):
            if isinstance(each, threading.Thread):
                each.join(timeout=2.0)
            else:
                each.close()


def _run(options: RunOptions, library, controller, notifier, telemetry, consoles, driver, mode, marker) -> dict:
    course = driver if isinstance(driver, CourseDriver) else None
    with open_backend(options.backend, **_backend_options(options)) as backend:
        log.info("starting on the %s backend: %s at %s Hz, %s after the soft start%s%s", backend.name, options.gait,
                 f"{options.rate_hz:g}", mode, f", {options.seconds:g} s" if options.seconds else "",
                 f", telemetry {options.telemetry}" if options.telemetry else "")  # fmt: skip
        truth = TruthTracker(backend) if backend.ground_truth() is not None else None
        if telemetry is not None and truth is not None:
            telemetry.ground_truth = backend.ground_truth  # the body's path, for telemetry plot's path.png
        timer = WalkTimer(truth, backend.period)
        observers = [timer, FaultLogger(), notifier] + [o for o in (driver, telemetry) if o is not None]
        if marker.pending:
            observers.append(marker)
        runtime = Runtime(backend, controller, Safety(options.safety), observers=observers)
        if options.record is not None:  # the sim's recording (the emulated backend's is its sim's) is captioned
            sim = getattr(backend, "sim", backend)
            sim.label_recording(lambda: f"{controller.gait}   {controller.mode}")
            if course is not None:  # where walking starts, heading along x: the course's frame
                sim.mark_points(course.course.waypoints)
        stop = runtime.stop_requested
        previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in STOP_SIGNALS}
        try:
            consoles.start(runtime, options)
            _start(runtime, mode)
            notifier.ready(f"{backend.name}: {options.gait}")
            if options.keyboard:
                consoles.start_keyboard(runtime)
            runtime.run(options.seconds, until=None if driver is None else _driver_over(driver))
            ran_s = runtime.t + backend.period
            notifier.stopping()
            log.info("stopping: rest, then limp")
            runtime.settle_to_rest(timeout_s=STOP_BUDGET_S)
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            consoles.close()
            notifier.close()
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
            "first_tick_monotonic": timer.first_tick,
            "yaw_rate_deg_s": round(timer.yaw_rate(), 3),
            "heading_error_deg_max": round(timer.heading_error_max, 3),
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
        if course is not None:
            summary["course_done"] = course.done
            summary["course_closing_error_m"] = (
                round(closing_error(truth.start_xy, truth.last.position[:2]), 4) if truth is not None else None
            )
        return summary


def _start(runtime: Runtime, mode: str) -> None:
    """The start mode, under the console's rules: one limp tick first, so the safety layer has seen the robot
    (before, a robot tilted 37 deg was powered for 17 ticks by a start that bypassed the refusal)."""
    runtime.tick()
    try:
        runtime.request_mode(mode)
    except InputError as exc:
        log.warning("start mode %s %s; staying limp until a console command", mode, exc)


def _driver_over(driver):
    """The run ends one second after the driver is over: a course stood still at its end or was abandoned (a side
    given up, walking ended); a routine done, or stopped by a fault."""
    end: list[float] = []

    def over(runtime: Runtime) -> bool:
        if driver.over and not end:
            end.append(runtime.t + 1.0)
        return bool(end) and runtime.t >= end[0]

    return over
