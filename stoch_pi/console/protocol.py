"""The console protocol: one text command per line in, one JSON object per line out.

Parsing is strict and total: every possible line (empty, huge, binary, unknown, wrong arguments, out of
range) parses to either a Request or a one-line error, and an error changes nothing. Requests are applied by
the control loop at its next tick (``Runtime.submit``); the reply carries the tick that applied them.

    auth TOKEN        first line on a non-loopback console (within 2 s, or the connection is closed)
    status            mode, gait, phase, speed, turn, yaw rate, heading error, faults, loop statistics, uptime
    gait NAME         switch gait (blended over one cycle); `help` lists the names
    speed X           frequency scale 0.3..1.5 (1 = the gait's own frequency; `help` gives the range)
    turn W            yaw rate, deg/s, + = left (counter-clockwise); capped at the gait's maximum (the reply
                      says what it was set to); `turn 0` holds the heading the robot has now
    vel VX WZ         forward speed m/s (0..the gait's fastest) and yaw rate deg/s, walking (from stand, rest or
                      limp too: a soft start first); `vel 0 0` stands still
    stand | stop      stop walking, finish in the stand pose (speed and turn reset)
    walk              walk, holding the heading it starts with (soft start first if the servos are off)
    rest              crouch and hold (speed and turn reset)
    limp              servo outputs off (always accepted, even during a fault)
    ping              keep the deadman alive
    help              this list, the gait names and the speed range
    quit              close this connection

    Every reply is one JSON line: {"ok": true, "command": ..., "mode": ..., "gait": ..., "applied_tick": N}
    (status and help add their fields), or {"ok": false, "error": "..."} and nothing changed.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass

from stoch_pi.console.arbiter import Arbiter
from stoch_pi.control.clock import StatsSnapshot
from stoch_pi.control.controller import MAX_TURN_DEG_S
from stoch_pi.errors import InputError

MAX_LINE = 256
COMMANDS = ("status", "gait", "speed", "turn", "vel", "stand", "stop", "walk", "rest", "limp", "ping", "help", "quit")
MAX_VX_MPS = 5.0  # parse-level bound; the gait's own fastest speed is checked when the command is applied
_NO_ARGS = {"status", "stand", "stop", "walk", "rest", "limp", "ping", "help", "quit"}


@dataclass(frozen=True)
class Request:
    command: str
    argument: str | float | tuple[float, float] | None = None


def _number(text: str, name: str, lo: float, hi: float) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{name} needs a number, got {text!r}") from None
    if not math.isfinite(value) or not lo <= value <= hi:
        raise InputError(f"{name} must be in {lo:g}..{hi:g}, got {text}")
    return value


def parse(line: bytes | str, speed_range: tuple[float, float] = (0.3, 1.5)) -> Request:
    """One line (without its newline) -> Request; anything else raises InputError with a one-line reason."""
    if isinstance(line, bytes):
        if len(line) > MAX_LINE:
            raise InputError(f"line longer than {MAX_LINE} bytes")
        try:
            line = line.decode("ascii")
        except UnicodeDecodeError:
            raise InputError("only printable ASCII is accepted") from None
    if len(line) > MAX_LINE:
        raise InputError(f"line longer than {MAX_LINE} bytes")
    line = line.strip()
    if not line.isprintable():
        raise InputError("only printable ASCII is accepted")
    words = line.split()
    if not words:
        raise InputError("empty line; try 'help'")
    name, args = words[0].lower(), words[1:]
    if name not in COMMANDS:
        raise InputError(f"unknown command {words[0][:32]!r}; try 'help'")
    if name in _NO_ARGS:
        if args:
            raise InputError(f"{name} takes no argument")
        return Request(name)
    if name == "vel":
        if len(args) != 2:
            raise InputError("vel takes two arguments: VX (m/s) and WZ (deg/s)")
        return Request("vel", (_number(args[0], "vel VX", 0.0, MAX_VX_MPS),
                               _number(args[1], "vel WZ", -MAX_TURN_DEG_S, MAX_TURN_DEG_S)))  # fmt: skip
    if len(args) != 1:
        raise InputError(f"{name} takes exactly one argument")
    if name == "gait":
        if not args[0].replace("_", "").replace("-", "").isalnum() or len(args[0]) > 32:
            raise InputError(f"bad gait name {args[0][:32]!r}")
        return Request("gait", args[0])
    if name == "speed":
        return Request("speed", _number(args[0], "speed", *speed_range))
    return Request("turn", _number(args[0], "turn", -MAX_TURN_DEG_S, MAX_TURN_DEG_S))


def help_text() -> str:
    return "\n\n".join(__doc__.split("\n\n")[2:4])


def encode(reply: dict) -> bytes:
    """One reply line."""
    return (json.dumps(reply, separators=(",", ":"), default=str) + "\n").encode()


def apply(request: Request, runtime) -> dict:
    """Run a parsed request *inside a tick* (called through Runtime.submit): returns the reply."""
    from stoch_pi.control.controller import Mode

    c = runtime.controller
    cmd = request.command
    if cmd == "status":
        return {"ok": True, "command": cmd, **runtime.status()}
    if cmd == "help":
        return {"ok": True, "command": cmd, "help": help_text(), "gaits": c.library.names(),
                "speed_range": c.config.speed_range}  # fmt: skip
    if cmd == "ping":
        return {"ok": True, "command": cmd, "pong": True}
    extra: dict = {}
    if cmd == "gait":
        c.request_gait(request.argument)
    elif cmd == "speed":
        c.request_speed(request.argument)
    elif cmd == "turn":
        extra = {"turn": c.request_turn(request.argument)}
    elif cmd == "vel":
        moving = any(request.argument) and c.mode is not Mode.WALK  # cmd_vel: asking for motion walks
        if moving:
            runtime.refuse_while_blocked(Mode.WALK)  # before anything is set: a refusal changes nothing
        extra = c.request_velocity(*request.argument)
        if moving:
            runtime.request_mode(Mode.WALK)
    elif cmd in ("stand", "stop"):
        runtime.request_mode(Mode.STAND)
    elif cmd in ("walk", "rest", "limp"):
        runtime.request_mode(Mode(cmd))
    if cmd in ("speed", "turn") and c.mode is not Mode.WALK:
        extra["note"] = "not walking: it applies from the next walk"
    if c.walking_next:  # `walk` from rest or limp replies mode stand: the soft start comes first
        extra["then"] = "walk"
    return {"ok": True, "command": cmd, "mode": str(c.mode), "gait": c.gait, **extra}


def in_tick(request: Request, source: str = "console", arbiter: Arbiter | None = None) -> Callable[[object], dict]:
    """What the loop runs for a parsed request from ``source``: the arbiter's say first (when consoles share the
    robot), then its reply; an InputError (an unknown gait, a refusal...) is a refusal that changed nothing."""

    def run_in_tick(rt) -> dict:
        try:
            if arbiter is not None:
                arbiter.admit(source, request.command, request.argument)
            reply = apply(request, rt)
        except InputError as exc:  # nothing changed
            return {"ok": False, "error": str(exc)}
        if arbiter is not None:
            arbiter.applied(source, request.command)
        return reply

    return run_in_tick


def finish(reply: dict) -> dict:
    """The part of a reply that is computed outside the tick (in the asker's thread): loop statistics."""
    loop = reply.get("loop")
    if isinstance(loop, StatsSnapshot):
        reply = {**reply, "loop": loop.summary()}
    return reply


def handle_line(line: bytes | str, runtime, source: str = "console", arbiter: Arbiter | None = None) -> dict:
    """Parse, apply at the next tick and wait; every failure is an {"ok": false} reply, never an exception."""
    try:
        request = parse(line, runtime.controller.config.speed_range)
    except InputError as exc:
        return {"ok": False, "error": str(exc)}
    if request.command == "quit":
        return {"ok": True, "bye": True}
    return finish(runtime.submit(in_tick(request, source, arbiter)))
