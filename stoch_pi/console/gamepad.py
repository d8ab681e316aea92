"""The gamepad console: a Bluetooth or USB controller read through Linux's evdev, speaking the console protocol.

    hold L1 (LB)       deadman: the robot moves only while it is held; let go and it stands at the next tick
    left stick         vel VX WZ: up = forward, 0..the gait's fastest; sideways = yaw rate, left = +
    D-pad left/right   the previous / next gait
    cross (A)          stand            triangle (Y)   rest
    circle (B)         limp, at any time, the deadman held or not

Stand, rest and gait switches need the deadman held too: from limp, stand powers the servos. The layouts
(``LAYOUTS``) are the kernel's gamepad codes for the DualShock 4 / DualSense, the Xbox pads and 8BitDo pads in
X-input mode, chosen by the device's vendor id, else its name; ``--gamepad-map FILE`` overrides them
(``load_layout``). The stick's range is the device's own (its absinfo), the dead zone and expo ``Stick``'s.

Loss: a controller that goes (out of range, batteries, unplugged) fails its next read: the robot stands at the
next tick, and the controller is looked for again every second. The DualShock 4 and DualSense report their
motion sensors without pause, so their silence (``SILENT_S``) is a loss too; pads that only report changes
cannot be told apart from a thumb held still, and are lost when the kernel drops them. After a loss or a
start, nothing moves until the deadman is pressed afresh: one held down through a reconnection does not count.

Every command goes through the console's one layer (``Link``): the same refusals, the same arbiter.
"""

from __future__ import annotations

import contextlib
import logging
import math
import select
import time
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from pathlib import Path

import evdev
from evdev import ecodes

from stoch_pi.console.arbiter import Arbiter
from stoch_pi.console.protocol import in_tick, parse
from stoch_pi.errors import InputError, field_error
from stoch_pi.fileio import load_yaml
from stoch_pi.validate import known_keys, text

log = logging.getLogger("stoch_pi.gamepad")
SOURCE = "gamepad"
SILENT_S = 0.14  # a streaming pad silent this long is lost: with the looks below and a tick, stopped within 0.2 s
ARM_AFTER_S = 0.25  # a deadman press this soon after connecting may be the button held through it: not counted
STATUS_EVERY_S = 0.5  # how often the gait's speed range and the gait names are asked for
VEL_EVERY_S = 0.05  # a moving stick's vel at most this often (the page's rate): each costs the tick a speed-curve fit
HEARTBEAT_EVERY_S = 0.02  # how often the motion sensors' device is read (its reports only say the pad is there)
RETRY_S = 1.0


@dataclass(frozen=True)
class Layout:
    """Which evdev code does what (names as in linux/input-event-codes.h)."""

    name: str
    deadman: str = "BTN_TL"
    limp: str = "BTN_EAST"
    stand: str = "BTN_SOUTH"
    rest: str = "BTN_NORTH"
    stick_x: str = "ABS_X"
    stick_y: str = "ABS_Y"
    gait: str = "ABS_HAT0X"
    streams: bool = False  # it reports without pause (a motion-sensor device beside it): silence is a loss

    def code(self, role: str) -> int:
        return ecodes.ecodes[getattr(self, role)]


BUTTONS = ("deadman", "limp", "stand", "rest")
AXES = ("stick_x", "stick_y", "gait")
# Sony's driver (hid-playstation) names the face buttons by place: triangle is BTN_NORTH. xpad (Xbox, 8BitDo in
# X-input mode) sends Y, the top button, as BTN_Y, which is the code named BTN_WEST.
LAYOUTS = {
    "dualshock": Layout("DualShock 4 / DualSense", streams=True),
    "xbox": Layout("Xbox", rest="BTN_WEST"),
    "8bitdo": Layout("8BitDo (X-input)", rest="BTN_WEST"),
}
VENDORS = {0x054C: "dualshock", 0x045E: "xbox", 0x2DC8: "8bitdo"}
NAMES = (("8bitdo", "8bitdo"), ("dualsense", "dualshock"), ("wireless controller", "dualshock"), ("xbox", "xbox"))


def layout_for(vendor: int, name: str) -> Layout | None:
    """The known layout of a device, by its USB/Bluetooth vendor id, else by its name; None: not a known pad."""
    key = VENDORS.get(vendor) or next((k for part, k in NAMES if part in name.lower()), None)
    return LAYOUTS.get(key) if key else None


def load_layout(path: str | Path) -> Layout:
    """A mapping file: any of Layout's fields, names of the right kind of code, no button twice."""
    src = str(path)
    data = load_yaml(path, "gamepad mapping")
    known_keys(src, "", data, [f.name for f in fields(Layout)])
    values = {}
    for role in (*BUTTONS, *AXES):
        if role not in data:
            continue
        name = text(src, role, data[role], 32)
        prefixes = ("BTN_", "KEY_") if role in BUTTONS else ("ABS_",)
        if not name.startswith(prefixes) or name not in ecodes.ecodes:
            kind = "a button (BTN_... or KEY_...)" if role in BUTTONS else "an axis (ABS_...)"
            raise field_error(src, role, f"must name {kind} of linux/input-event-codes.h, got {name!r}")
        values[role] = name
    if "streams" in data:
        if not isinstance(data["streams"], bool):
            raise field_error(src, "streams", f"must be true or false, got {data['streams']!r}")
        values["streams"] = data["streams"]
    layout = replace(Layout(text(src, "name", data.get("name", Path(path).stem), 64)), **values)
    codes = [layout.code(role) for role in BUTTONS]
    if len(set(codes)) != len(codes):
        raise field_error(src, "deadman", "deadman, limp, stand and rest need a button each")
    return layout


@dataclass(frozen=True)
class Stick:
    dead_zone: float = 0.12
    expo: float = 0.5  # 0 linear; 1 cubic: fine control near the centre, all of the range at the edge

    def shape(self, u: float) -> float:
        """A stick's position, -1..1, after the dead zone and the expo curve."""
        a = abs(u)
        if not a > self.dead_zone:  # NaN too
            return 0.0
        s = min(1.0, (a - self.dead_zone) / (1.0 - self.dead_zone))
        return math.copysign(self.expo * s**3 + (1.0 - self.expo) * s, u)


class Link:
    """The gamepad's way into the loop: protocol lines applied in the tick under the arbiter, as the TCP
    console's. Never waits on the loop; a stick's stream of ``vel`` is coalesced to one request in flight and
    one every ``VEL_EVERY_S``, the latest position."""

    def __init__(self, runtime, arbiter: Arbiter, source: str = SOURCE):
        self.runtime, self.arbiter, self.source = runtime, arbiter, source
        self._vel = None  # the vel request in flight
        self._vel_at = -math.inf
        self._vel_next: str | None = None
        self._status = None
        self._status_at = -math.inf
        self._said: list = []  # (request, what) of the buttons' commands, until their outcome is logged
        self.vel_max: tuple[float, float] | None = None  # the gait's fastest m/s and yaw rate, from its status
        self.gaits: list[str] = []
        self.gait: str | None = None

    def send(self, line: str) -> None:
        request = parse(line, self.runtime.controller.config.speed_range)
        self._submit(in_tick(request, self.source, self.arbiter), line)

    def send_vel(self, line: str, now: float) -> None:
        if (self._vel is not None and not self._vel.done.is_set()) or now - self._vel_at < VEL_EVERY_S:
            self._vel_next = line  # the stick moved again before the last one was due: only the latest counts
            return
        self._vel_next, self._vel_at = None, now
        self._vel = self.runtime.submit_nowait(in_tick(parse(line), self.source, self.arbiter))

    def hold(self) -> None:
        self._submit(self._hold, "deadman pressed")

    def let_go(self, why: str) -> None:
        self._vel_next = None
        self._submit(lambda rt: {"ok": True, "stood": self.arbiter.let_go(self.source, rt)}, f"let go ({why})")

    def _hold(self, rt) -> dict:
        try:
            self.arbiter.hold(self.source)
        except InputError as exc:
            return {"ok": False, "error": str(exc)}
        return {"ok": True}

    def _submit(self, apply, what: str) -> None:
        self._said.append((self.runtime.submit_nowait(apply), what))

    def poll(self, now: float) -> None:
        """What came of the buttons (logged here, never in the loop's thread); the latest stick position once
        the one before is applied; the gait's range every STATUS_EVERY_S."""
        done = [r for r in self._said if r[0].done.is_set()]
        for request, what in done:
            reply = request.reply or {}
            if reply.get("ok"):
                log.info("gamepad: %s -> ok", what)
            else:
                log.warning("gamepad: %s -> refused: %s", what, reply.get("error"))
        self._said = [r for r in self._said if r not in done]
        if self._vel_next is not None:
            self.send_vel(self._vel_next, now)
        if self._status is not None and self._status.done.is_set():
            reply = self._status.reply or {}
            self.vel_max = tuple(reply["vel_max"]) if reply.get("vel_max") else None
            self.gaits, self.gait = reply.get("gaits", []), reply.get("gait")
            self._status = None
        if self._status is None and now - self._status_at >= STATUS_EVERY_S:
            self._status_at = now
            self._status = self.runtime.submit_nowait(self.status_in_tick)

    @staticmethod
    def status_in_tick(rt) -> dict:
        """What the gamepad asks of the loop every ``STATUS_EVERY_S``: the gait, its speed range, the gaits."""
        return {**rt.controller.status(), "gaits": rt.controller.library.names()}


class Gamepad:
    """One controller's state and the commands it gives: fed its evdev events (``feed``) and the time
    (``check``), it calls the ``Link``. The device loop and the tests feed it alike."""

    def __init__(self, layout: Layout, link: Link, now: float, axis_ranges: dict[int, tuple[int, int]],
                 deadman_down: bool = False, stick: Stick = Stick()):  # fmt: skip
        self.layout, self.link, self.stick = layout, link, stick
        self.codes = {role: layout.code(role) for role in (*BUTTONS, *AXES)}
        self.ranges = axis_ranges
        self.connected_at = self.last_heard = now
        self.armed = not deadman_down  # a deadman held at connection must be let go before it counts
        self.held = False
        self.axes = {self.codes["stick_x"]: 0.0, self.codes["stick_y"]: 0.0}
        self.sent = (0.0, 0.0)
        self.lost = False

    def feed(self, event, now: float) -> None:
        self.last_heard = now
        if event.type == ecodes.EV_KEY and event.value in (0, 1):  # 2 is the keyboard's auto-repeat
            self._button(event.code, event.value == 1, now)
        elif event.type == ecodes.EV_ABS:
            self._axis(event.code, event.value)
        elif event.type == ecodes.EV_SYN and event.code == ecodes.SYN_REPORT and self.held:
            self._stick(now)

    def heard(self, now: float) -> None:
        """Its motion sensors reported: the controller is there."""
        self.last_heard = now

    def check(self, now: float) -> None:
        """A streaming pad that has gone silent is lost."""
        if self.layout.streams and not self.lost and now - self.last_heard > SILENT_S:
            self.lose(f"silent for {now - self.last_heard:.2f} s")

    def lose(self, why: str) -> None:
        log.warning("gamepad lost (%s): stand", why)
        self.lost = True
        self.armed = False
        if self.held:
            self.held = False
            self.link.let_go(why)

    def _button(self, code: int, down: bool, now: float) -> None:
        c = self.codes
        if code == c["limp"] and down:
            self.link.send("limp")
        elif code == c["deadman"]:
            if not down:
                self.armed = True
                if self.held:
                    self.held = False
                    self.link.let_go("deadman released")
            elif self.armed and now - self.connected_at >= ARM_AFTER_S:
                self.held = True
                self.sent = (0.0, 0.0)
                self.link.hold()
            else:
                self.armed = False
                log.info("gamepad: deadman was down as the controller connected: let go and press it again")
        elif code in (c["stand"], c["rest"]) and down:
            if self.held:
                self.link.send("stand" if code == c["stand"] else "rest")
            else:
                log.info("gamepad: hold the deadman (%s) to stand or rest", self.layout.deadman)

    def _axis(self, code: int, value: int) -> None:
        if code == self.codes["gait"]:
            if value and self.held and self.link.gaits and self.link.gait in self.link.gaits:
                i = (self.link.gaits.index(self.link.gait) + (1 if value > 0 else -1)) % len(self.link.gaits)
                self.link.gait = self.link.gaits[i]  # a second press before the status comes back goes on from it
                self.link.send(f"gait {self.link.gait}")
        elif code in self.axes:
            lo, hi = self.ranges.get(code, (-32768, 32767))
            self.axes[code] = max(-1.0, min(1.0, 2.0 * (value - lo) / (hi - lo) - 1.0)) if hi > lo else 0.0

    def _stick(self, now: float) -> None:
        if self.link.vel_max is None:
            return  # the gait's range is not known yet (a moment after connecting), or it cannot be steered
        vx_max, wz_max = self.link.vel_max
        forward = max(0.0, self.stick.shape(-self.axes[self.codes["stick_y"]]))  # up is negative
        yaw = self.stick.shape(-self.axes[self.codes["stick_x"]])  # left is negative: a left turn is +
        vel = (round(forward * vx_max, 2), round(yaw * wz_max * 2) / 2)
        if vel != self.sent:
            self.sent = vel
            self.link.send_vel(f"vel {vel[0]:.2f} {vel[1]:.1f}", now)


def axis_ranges(device) -> dict[int, tuple[int, int]]:
    with contextlib.suppress(OSError):
        return {code: (info.min, info.max) for code, info in device.capabilities().get(ecodes.EV_ABS, [])}
    return {}


def find_gamepads() -> list[tuple[str, str, Layout]]:
    """The known controllers connected now: (path, name, layout)."""
    found = []
    for path in evdev.list_devices():
        with contextlib.suppress(OSError):
            device = evdev.InputDevice(path)
            layout = layout_for(device.info.vendor, device.name)
            keys = device.capabilities().get(ecodes.EV_KEY, [])
            if layout is not None and ecodes.BTN_SOUTH in keys:
                found.append((path, device.name, layout))
            device.close()
    return found


def _companions(device) -> list:
    """The motion-sensor device of the same controller (DualShock 4 / DualSense), by its unique id."""
    out = []
    for path in evdev.list_devices():
        with contextlib.suppress(OSError):
            other = evdev.InputDevice(path)
            if other.path != device.path and device.uniq and other.uniq == device.uniq:
                out.append(other)
                continue
            other.close()
    return out


def _open(path: str | None) -> tuple | None:
    if path is None:
        found = find_gamepads()
        path = found[0][0] if found else None
    if path is None:
        return None
    try:
        device = evdev.InputDevice(path)
    except OSError:
        return None
    return device, layout_for(device.info.vendor, device.name)


def run_device(link: Link, stopping: Callable[[], bool], device: str | None = None,
               layout: Layout | None = None) -> None:  # fmt: skip
    """The gamepad's thread: open the controller (``device``, else the first known one), feed it to a
    ``Gamepad``, and on a loss look for it again, until ``stopping()``."""
    waiting_logged = False
    while not stopping():
        opened = _open(device)
        if opened is None:
            if not waiting_logged:
                log.info("gamepad: none connected%s; looking every %g s", f" at {device}" if device else "", RETRY_S)
                waiting_logged = True
            time.sleep(RETRY_S)
            continue
        waiting_logged = False
        pad_device, known = opened
        chosen = layout or known or LAYOUTS["xbox"]
        companions = _companions(pad_device) if chosen.streams else []
        chosen = replace(chosen, streams=chosen.streams and bool(companions))
        log.info("gamepad: %s at %s, layout %s", pad_device.name, pad_device.path, chosen.name)
        down = False
        with contextlib.suppress(OSError):
            down = chosen.code("deadman") in pad_device.active_keys()
        pad = Gamepad(chosen, link, time.monotonic(), axis_ranges(pad_device), deadman_down=down)
        _serve(pad, link, [pad_device, *companions], stopping)
        for d in (pad_device, *companions):
            with contextlib.suppress(OSError):
                d.close()
        if not stopping():
            time.sleep(RETRY_S)


def _serve(pad: Gamepad, link: Link, devices: list, stopping: Callable[[], bool]) -> None:
    main, companions = devices[0], devices[1:]
    checked = -math.inf
    while not stopping() and not pad.lost:
        try:
            ready, _, _ = select.select([main], [], [], 0.02)
            now = time.monotonic()
            if ready:
                for event in main.read():
                    pad.feed(event, now)
            if companions and now - checked >= HEARTBEAT_EVERY_S:  # not woken by each of its 250 reports a second
                checked = now
                for d in companions:
                    with contextlib.suppress(BlockingIOError):  # nothing since the last look
                        if any(True for _ in d.read()):
                            pad.heard(now)
        except OSError as exc:  # ENODEV: the controller went
            pad.lose(f"disconnected: {exc.strerror or exc}")
            return
        pad.check(time.monotonic())
        link.poll(time.monotonic())
    if pad.held:
        pad.lose("the gamepad console stopped")
