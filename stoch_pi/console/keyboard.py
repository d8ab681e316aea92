"""The keyboard console: a small curses screen that speaks the console protocol.

    w walk   s stop (stand)   r rest   l limp   1..9 gait   q quit
    up/down forward speed +-0.05 m/s   left/right yaw rate +-5 deg/s   c straight on (yaw rate 0)

The arrows send ``vel VX WZ`` (a velocity command, stepped from the last one, or from what the robot is doing);
the gait picks its cadence and turning. The status line shows the forward speed the gait's speed curve gives.
A listening console's deadman (2 s by default) stands the robot after the last motion key: the status this
screen polls does not feed it, so hold a key (``w``, an arrow: the terminal repeats it) to keep walking.

``stoch-pi console HOST:PORT`` drives a running service over TCP; ``stoch-pi run ... --keyboard`` drives the
loop in the same process. Either way every key becomes one protocol line, so the keyboard can do nothing the
TCP console cannot, and the status line is the ``status`` reply.
"""

from __future__ import annotations

import contextlib
import curses
import json
import socket
from collections.abc import Callable

from stoch_pi.errors import InputError

HOLD_HINT = "hold w or an arrow to keep walking: the deadman stands the robot after the last key"
VX_STEP_MPS = 0.05
WZ_STEP_DEG_S = 5.0


class TcpLink:
    """A line-oriented client of the TCP console that outlives the runtime it talks to: when the connection goes
    (a service restart, a Wi-Fi drop), each later line tries once to connect again, and until it does the reply
    says so (the screen shows it). A line sent while disconnected is not sent later: a motion command is never
    replayed into a robot that may be doing something else by then."""

    def __init__(self, host: str, port: int, token: str | None = None, timeout: float = 1.0):
        self.address, self.token, self.timeout = (host, port), token, timeout
        self.sock = None
        try:
            self._connect()
        except OSError as exc:
            raise InputError(f"cannot connect to the console at {host}:{port}: {exc.strerror or exc}") from None

    def _connect(self) -> None:
        self.sock = socket.create_connection(self.address, timeout=self.timeout)
        self.file = self.sock.makefile("rwb")
        if self.token:
            self._exchange(f"auth {self.token}")

    def _exchange(self, line: str) -> dict:
        self.file.write(line.encode() + b"\n")
        self.file.flush()
        reply = self.file.readline()
        if not reply:
            raise ConnectionError("the console closed the connection")
        return json.loads(reply)

    def send(self, line: str) -> dict:
        try:
            if self.sock is None:
                self._connect()
            return self._exchange(line)
        except (OSError, ValueError) as exc:  # ConnectionError is an OSError; ValueError: a torn reply
            self.close()
            host, port = self.address
            return {
                "ok": False,
                "disconnected": True,
                "error": f"disconnected from {host}:{port} ({exc}); reconnecting (that line was not sent)",
            }

    def close(self) -> None:
        if self.sock is not None:
            with contextlib.suppress(OSError):
                self.sock.close()
        self.sock = None


def _status_line(status: dict) -> str:
    if not status.get("ok"):
        return f"error: {status.get('error')}"
    loop = status.get("loop", {})
    fault = f"  FAULT {status['fault']}" if status.get("fault") else ""
    vx = status.get("vx_mps")
    return (
        f"mode {status.get('mode'):<6} gait {status.get('gait'):<7} "
        f"{'' if vx is None else f'{vx:.2f} m/s '}(cadence x{status.get('speed'):.2f}) "
        f"turn {_turn(status.get('turn'))} (yaw {status.get('yaw_rate_deg_s'):+.1f}) deg/s "
        f"phase {status.get('phase'):.2f}  ticks {loop.get('ticks')} "
        f"overruns {loop.get('overruns')}{fault}"
    )


def _turn(turn: float | None) -> str:
    return "off" if turn is None else f"{turn:+.1f}"


def key_to_line(key: int, gaits: list[str], vel: tuple[float, float]) -> str | None:
    """The protocol line a key stands for (None: not a command key); ``vel`` is the last velocity command."""
    simple = {ord("w"): "walk", ord("s"): "stop", ord(" "): "stop", ord("r"): "rest", ord("l"): "limp"}
    if key in simple:
        return simple[key]
    if ord("1") <= key <= ord("9") and key - ord("1") < len(gaits):
        return f"gait {gaits[key - ord('1')]}"
    vx, wz = vel
    step = {curses.KEY_UP: (VX_STEP_MPS, 0.0), curses.KEY_DOWN: (-VX_STEP_MPS, 0.0),
            curses.KEY_LEFT: (0.0, WZ_STEP_DEG_S), curses.KEY_RIGHT: (0.0, -WZ_STEP_DEG_S)}.get(key)  # fmt: skip
    if step is not None:
        return f"vel {max(0.0, vx + step[0]):.2f} {wz + step[1]:.1f}"
    if key == ord("c"):
        return f"vel {vx:.2f} 0"
    return None


def current_velocity(status: dict) -> tuple[float, float]:
    """What the arrows step from: the last ``vel`` command, else what the robot is doing (its speed curve's
    forward speed, its yaw-rate command), so Up from a walk speeds it up rather than starting from zero."""
    if status.get("vel"):
        return tuple(status["vel"])
    return (status.get("vx_mps") or 0.0, status.get("turn") or 0.0)


def _screen(stdscr, send: Callable[[str], dict]) -> None:
    curses.curs_set(0)
    stdscr.timeout(200)  # refresh the status 5x a second
    info = send("help")
    gaits = info.get("gaits", [])
    last = ""
    while True:
        status = send("status")
        stdscr.erase()
        stdscr.addstr(0, 0, "stoch-pi  w walk  s stop  r rest  l limp  arrows vel/turn  c straight  q quit")
        stdscr.addstr(1, 0, "gaits: " + "  ".join(f"{i + 1} {g}" for i, g in enumerate(gaits)))
        stdscr.addstr(2, 0, HOLD_HINT[: curses.COLS - 1])
        stdscr.addstr(3, 0, _status_line(status)[: curses.COLS - 1])
        stdscr.addstr(4, 0, last[: curses.COLS - 1])
        stdscr.refresh()
        key = stdscr.getch()
        if key in (ord("q"), 27):
            return
        line = key_to_line(key, gaits, current_velocity(status))
        if line is not None:
            reply = send(line)
            last = f"> {line}: " + ("ok" if reply.get("ok") else reply.get("error", "?"))


def run_tcp(host: str, port: int, token: str | None = None) -> None:
    link = TcpLink(host, port, token)
    try:
        curses.wrapper(_screen, link.send)
    finally:
        link.close()


def run_in_process(runtime, arbiter=None) -> None:
    """The keyboard for a loop in this process; quitting the screen stops the run."""
    from stoch_pi.console.protocol import handle_line

    try:
        curses.wrapper(_screen, lambda line: handle_line(line, runtime, "keyboard", arbiter))
    finally:
        runtime.stop_requested.set()
