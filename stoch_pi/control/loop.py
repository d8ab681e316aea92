"""The fixed-rate loop. One tick, in this order (the numbers mark the code below):

1. t = clock.wait_next()        absolute deadline; overruns counted, never caught up in a burst; a pause
                                (stopped process) counted apart, the loop's time held over it. The tick's one
                                dt (0 on the first) is passed to every step below
2. state = backend.read()       joint angles, IMU, fault flags
3. inbox                        console commands, applied here and only here (thread-safe queue)
4. state = safety.validate      readings that cannot be true marked invalid: what every step below sees
5. safety.check(state)          a new fault hands the controller its safe action
6. command = controller.update  q = P·S + Z, blended, faded, turned; modes
7. command = safety.limit       joint limits, rate limit (dt, at most a period), soft start from the measured pose
8. backend.write(command)       one bus transaction for the 8 servos where the hardware allows
9. observers (telemetry...)     preallocated; nothing here blocks

Any exception inside a tick ends in ``stop_outputs`` (documented never to raise), then re-raises.
"""

from __future__ import annotations

import contextlib
import math
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from stoch_pi import robot
from stoch_pi.control.clock import RealtimeClock, SimulatedClock
from stoch_pi.control.controller import Controller, Mode
from stoch_pi.control.safety import Fault, Safety
from stoch_pi.errors import BusError, InputError
from stoch_pi.hal.base import Backend, Command, ImuSample, State


@dataclass(slots=True)
class TickRecord:
    """What one tick did, for the observers (telemetry, the run's summary, the watchdog, a course): the loop
    fills the same record every tick, so watching costs no allocation; an observer copies what it keeps."""

    t: float = 0.0  # loop time, s (pauses left out)
    state: State | None = None  # validated
    command: Command | None = None  # as written (after the limiter)
    mode: Mode = Mode.LIMP
    gait: str = ""  # the gait asked for last (a switch to it may be under way)
    phase: float = 0.0
    turn_command_deg_s: float = math.nan  # the yaw-rate command; NaN while the steering is not engaged
    yaw_rate_deg_s: float = 0.0  # measured (IMU, low-passed)
    heading_error_deg: float = 0.0
    turn_u: float = 0.0
    faults: tuple[Fault, ...] = ()  # recorded in this tick (usually none)
    compute_s: float = 0.0  # the tick's own time, waiting left out
    pauses: int = 0  # of the loop so far (a stopped process), and their time
    paused_s: float = 0.0
    realtime: bool = False  # paced on the wall clock (else lockstep)


Observer = Callable[[TickRecord], None]
NOT_APPLIED = {"ok": False, "error": "the control loop did not answer in time; the command was not applied"}


@dataclass
class Request:
    """A console command for the loop: ``apply(runtime)`` runs inside a tick and returns the reply."""

    apply: Callable[[Runtime], dict]
    done: threading.Event = field(default_factory=threading.Event)
    reply: dict | None = None
    applied_tick: int | None = None
    on_done: Callable[[], None] | None = None  # called from the loop's thread once the reply is set; must not block
    _claim: threading.Lock = field(default_factory=threading.Lock)  # taken once: by the loop, or by a withdrawal

    def withdraw(self) -> bool:
        """From the asker's thread, when it gave up waiting: True if the loop will now never apply it; False if
        the loop has already taken it (its reply follows at once)."""
        return self._claim.acquire(blocking=False)


class Runtime:
    def __init__(
        self,
        backend: Backend,
        controller: Controller,
        safety: Safety | None = None,
        clock: SimulatedClock | RealtimeClock | None = None,
        observers: list[Observer] | None = None,
    ):
        self.backend = backend
        self.controller = controller
        self.safety = safety or Safety()
        self.clock = clock or (
            SimulatedClock(backend.rate_hz) if backend.simulated_clock else RealtimeClock(backend.rate_hz)
        )
        self.observers = list(observers or [])
        self.record = TickRecord(realtime=self.clock.realtime)
        self._faults_seen = 0
        self.inbox: queue.SimpleQueue[Request] = queue.SimpleQueue()
        self.ticks = 0
        self.t = 0.0
        self._last_t: float | None = None
        self._overruns_seen = 0
        self.started = time.monotonic()
        self.stop_requested = threading.Event()

    # ------------------------------------------------------------------------------------------ tick

    def tick(self) -> None:
        """One read -> update -> write cycle; any exception cuts the outputs first, then propagates."""
        try:
            self._tick()
        except BaseException as exc:
            self.stop_outputs()
            if isinstance(exc, BusError):
                self.safety.record("bus", str(exc), self.t)
                self._observe_cut(getattr(exc, "state", None))
            raise

    def _observe_cut(self, state: State | None) -> None:
        """The observers' last row after a bus fault: the outputs off, the fault named, so the telemetry ends on
        the cut. The state is this tick's, or, when its read is what failed, unknown (NaN)."""
        if state is None:
            q = np.full(robot.N_JOINTS, np.nan)
            imu = ImuSample(np.full(4, np.nan), np.full(3, np.nan), np.full(3, np.nan), valid=False)
            state = State(t=self.t, q=q, q_valid=np.zeros(robot.N_JOINTS, bool), imu=imu)
        self._fill_record(state, Command(q=state.q, enabled=False))
        for observe in self.observers:
            with contextlib.suppress(Exception):  # the loop is ending on the fault: record what can be recorded
                observe(self.record)

    def _tick(self) -> None:
        t = self.t = self.clock.wait_next()  # 1
        dt = 0.0 if self._last_t is None else t - self._last_t
        self._last_t = t
        t0 = time.perf_counter()
        state = self.backend.read()  # 2
        try:
            self._drain_inbox()  # 3
            state = self.safety.validate(state)  # 4
            overruns = self.clock.stats.overruns - self._overruns_seen
            self._overruns_seen = self.clock.stats.overruns
            fault = self.safety.check(state, t, dt, overruns, self.controller.starting)  # 5
            if fault is not None:
                self.controller.enter_fault(f"{fault.kind}: {fault.detail}", limp=fault.limp)
            command = self.controller.update(state, t, dt)  # 6
            period = self.backend.period  # a late tick's step is still one period's, and so is the first's
            command = self.safety.limit(command, state, dt if 0.0 < dt < period else period)  # 7
            self.backend.write(command)  # 8
        except BusError as exc:  # (free until raised) the cut's telemetry row wants this tick's state
            exc.state = state
            raise
        self.clock.stats.add_compute(time.perf_counter() - t0)
        self.ticks += 1
        self.backend.after_tick()
        if self.observers:  # 9
            self._fill_record(state, command)
            for observe in self.observers:
                observe(self.record)
        else:  # an observer added later sees the faults of its own ticks only
            self._faults_seen = self.safety.fault_count

    def _fill_record(self, state: State, command: Command) -> None:
        r, c, stats, safety = self.record, self.controller, self.clock.stats, self.safety
        steering = c.steering
        r.t, r.state, r.command = self.t, state, command
        r.mode, r.gait, r.phase, r.compute_s = c.modes.mode, c.gait, c.phase, stats.last_compute_s
        r.turn_command_deg_s = steering.command_deg_s if steering.engaged else math.nan
        r.yaw_rate_deg_s, r.heading_error_deg, r.turn_u = steering.yaw_rate_deg_s, steering.error_deg, steering.u
        new = safety.fault_count - self._faults_seen
        if new or r.faults:
            self._faults_seen = safety.fault_count
            r.faults = tuple(safety.faults[-new:]) if new else ()
        r.pauses, r.paused_s = stats.pauses, stats.paused_s

    def _drain_inbox(self) -> None:
        while not self.inbox.empty():  # only this thread takes from it: not empty means a request is there
            request = self.inbox.get_nowait()  # (asking first: an empty get_nowait raises, a microsecond a tick)
            if not request._claim.acquire(blocking=False):
                continue  # withdrawn: its asker stopped waiting and said it was not applied
            try:
                request.reply = request.apply(self)
            except Exception as exc:  # a bad request must never stop the loop
                request.reply = {"ok": False, "error": str(exc)}
            request.applied_tick = self.ticks
            request.done.set()
            if request.on_done is not None:
                with contextlib.suppress(Exception):
                    request.on_done()

    def submit_nowait(self, apply: Callable[[Runtime], dict], on_done: Callable[[], None] | None = None) -> Request:
        """From another thread: queue ``apply`` for the next tick and return at once (``request.done`` tells)."""
        request = Request(apply, on_done=on_done)
        self.inbox.put(request)
        return request

    def submit(self, apply: Callable[[Runtime], dict], timeout: float = 1.0) -> dict:
        """From another thread: run ``apply`` at the next tick and wait for its reply."""
        request = self.submit_nowait(apply)
        if not request.done.wait(timeout) and request.withdraw():
            return dict(NOT_APPLIED)
        if not request.done.wait(timeout):  # taken by the loop just now: its reply is a moment away
            return {"ok": False, "error": "the control loop took the command but did not finish it"}
        return {**(request.reply or {}), "applied_tick": request.applied_tick}

    # ------------------------------------------------------------------------------------------- run

    def run(self, seconds: float | None = None, until: Callable[[Runtime], bool] | None = None) -> None:
        """Tick for ``seconds`` more of loop time, or until ``until`` says so, or until a stop is requested."""
        end = None if seconds is None else self.ticks + round(seconds * self.backend.rate_hz)
        while not self.stop_requested.is_set() and (end is None or self.ticks < end):
            self.tick()
            if until is not None and until(self):
                break

    def settle_to_rest(self, timeout_s: float = 3.0) -> None:
        """The orderly stop: crouch into the rest pose at soft-start speed, then cut the outputs. A robot whose
        outputs are already off (limp, a limp fault) stays so: the stop must not power a robot on its side."""
        if not self.controller.outputs_off:
            self.controller.request_mode(Mode.REST)
            deadline = self.ticks + round(timeout_s * self.backend.rate_hz)
            while self.ticks < deadline:
                self.tick()
                if not self.controller.pose_move:
                    break
        self.controller.request_mode(Mode.LIMP)
        self.tick()

    def stop_outputs(self) -> None:
        """Cut the servo outputs. Never raises: it is what runs when everything else has failed, so it reads
        nothing first (the sensor bus may be what failed) and goes straight to the backend's cut."""
        with contextlib.suppress(BaseException):  # a cut is documented never to raise; this guards a broken one
            self.backend.cut()
        with contextlib.suppress(BaseException):  # the controller must know the outputs are off
            if self.controller.mode is not Mode.FAULT:
                self.controller.request_mode(Mode.LIMP)

    def request_mode(self, mode: Mode | str) -> None:
        """A mode request from outside the loop (console, service), refused while a fault's cause persists:
        a tilted robot or one with invalid readings may go limp, nothing else."""
        mode = Mode(mode)
        self.refuse_while_blocked(mode)
        self.safety.acknowledge()
        self.controller.request_mode(mode)

    def refuse_while_blocked(self, mode: Mode) -> None:
        """The console's rule, checked before anything is set: no mode but limp while a fault's cause is present."""
        why = self.safety.blocking()
        if mode is not Mode.LIMP and why is not None:
            raise InputError(f"refused: {why} (limp is always accepted)")

    def status(self) -> dict:
        return {
            **self.controller.status(),
            "t": round(self.t, 3),
            "uptime_s": round(time.monotonic() - self.started, 1),
            "loop": self.clock.stats.snapshot(),  # the asker's thread summarises it (protocol.finish)
            "faults": self.safety.status(),
        }
