"""The gamepad console: each layout's evdev event stream through the reader the device uses, into a loop on the
null backend ticked by hand (a tick is a tick: latencies are counted in ticks), under the one arbiter."""

import os

import pytest

evdev = pytest.importorskip("evdev", reason="the gamepad console needs the gamepad extra (evdev)")
from evdev import InputEvent, ecodes  # noqa: E402

from stoch_pi.console.arbiter import Arbiter  # noqa: E402
from stoch_pi.console.gamepad import LAYOUTS, SILENT_S, VEL_EVERY_S, Gamepad, Link, Stick, layout_for, load_layout  # noqa: E402
from stoch_pi.console.protocol import in_tick, parse  # noqa: E402
from stoch_pi.control.controller import Controller, Mode  # noqa: E402
from stoch_pi.control.loop import Runtime  # noqa: E402
from stoch_pi.errors import InputError  # noqa: E402
from stoch_pi.hal.null import NullBackend  # noqa: E402

RANGES = {  # each driver's stick range: hid-playstation 0..255, xpad +-32767
    "dualshock": (0, 255),
    "xbox": (-32768, 32767),
    "8bitdo": (-32768, 32767),
}


class Robot:
    """A loop ticked by hand, a gamepad on it, and the clock the gamepad is fed."""

    def __init__(self, library, layout_key="dualshock", arbiter=None):
        self.rt = Runtime(NullBackend(rate_hz=100.0), Controller(library, "trot"))
        self.arbiter = arbiter or Arbiter()
        self.link = Link(self.rt, self.arbiter)
        lo, hi = RANGES[layout_key]
        self.lo, self.hi = lo, hi
        self.layout = LAYOUTS[layout_key]
        self.now = 0.0
        self.streaming = self.layout.streams  # its motion sensors report, as a DualShock's do without pause
        x, y = self.layout.code("stick_x"), self.layout.code("stick_y")
        self.pad = Gamepad(self.layout, self.link, self.now, {x: (lo, hi), y: (lo, hi)})
        self.rt.tick()
        self.rt.request_mode("stand")
        self.ticks(300)  # the soft start, and the gait's range known to the gamepad

    def ticks(self, n=1):
        for _ in range(n):
            self.now += self.rt.backend.period
            self.link.poll(self.now)
            if self.streaming:
                self.pad.heard(self.now)
            self.pad.check(self.now)
            self.rt.tick()

    def events(self, *events):
        """One report: the events, then SYN_REPORT, as the kernel sends them."""
        for type_, code, value in (*events, (ecodes.EV_SYN, ecodes.SYN_REPORT, 0)):
            self.pad.feed(InputEvent(int(self.now), 0, type_, code, value), self.now)

    def button(self, role, down):
        self.events((ecodes.EV_KEY, self.layout.code(role), int(down)))

    def stick(self, forward=0.0, left=0.0):
        def raw(u):  # -1..1 -> the driver's range
            return round(self.lo + (u + 1.0) / 2.0 * (self.hi - self.lo))

        self.events((ecodes.EV_ABS, self.layout.code("stick_y"), raw(-forward)),
                    (ecodes.EV_ABS, self.layout.code("stick_x"), raw(-left)))  # fmt: skip

    @property
    def mode(self):
        return self.rt.controller.mode


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_hold_to_move_walks_and_turns_and_letting_go_stands_at_the_next_tick(steerable_library, layout):
    r = Robot(steerable_library, layout)
    assert r.mode is Mode.STAND and r.link.vel_max is not None
    r.stick(forward=1.0)  # no deadman: nothing moves
    r.ticks(5)
    assert r.mode is Mode.STAND and r.rt.controller.velocity in (None, (0.0, 0.0))
    r.button("deadman", True)  # the stick is already forward: it walks at the next tick
    r.ticks()
    assert r.mode is Mode.WALK
    r.stick(forward=1.0, left=0.6)
    r.ticks(round(VEL_EVERY_S * 100))  # a moving stick's vel goes at most every VEL_EVERY_S, the latest position
    vx, wz = r.rt.controller.velocity
    assert vx == pytest.approx(r.link.vel_max[0], abs=0.01) and wz > 0.0  # full stick: the gait's fastest; left +
    r.ticks(50)
    r.button("deadman", False)
    r.ticks()  # one tick
    assert r.mode is Mode.STAND


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_limp_at_any_time_the_others_only_with_the_deadman(steerable_library, layout):
    r = Robot(steerable_library, layout)
    r.button("rest", True)
    r.ticks(3)
    assert r.mode is Mode.STAND  # rest without the deadman: nothing
    r.button("limp", True)
    r.ticks()
    assert r.mode is Mode.LIMP  # limp: no deadman needed
    r.button("limp", False)
    r.button("deadman", True)
    r.button("stand", True)
    r.ticks(300)
    assert r.mode is Mode.STAND
    r.button("rest", True)
    r.ticks()
    assert r.mode is Mode.REST


def test_the_dpad_steps_through_the_gaits(steerable_library):
    r = Robot(steerable_library)
    names = r.rt.controller.library.names()
    r.button("deadman", True)
    r.events((ecodes.EV_ABS, ecodes.ABS_HAT0X, 1))
    r.events((ecodes.EV_ABS, ecodes.ABS_HAT0X, 0))
    r.ticks(2)
    assert r.rt.controller.gait == names[(names.index("trot") + 1) % len(names)]


def test_the_stick_has_a_dead_zone_and_expo():
    s = Stick(dead_zone=0.1, expo=0.5)
    assert s.shape(0.09) == 0.0 and s.shape(float("nan")) == 0.0
    assert s.shape(1.0) == 1.0 and s.shape(-1.0) == -1.0
    half = s.shape(0.55)  # halfway out of the dead zone: below half, by the expo
    assert 0.0 < half < 0.5 and s.shape(-0.55) == -half


def test_a_deadman_held_through_a_reconnection_moves_nothing_until_pressed_afresh(steerable_library):
    r = Robot(steerable_library)
    r.button("deadman", True)
    r.stick(forward=1.0)
    r.ticks()
    assert r.mode is Mode.WALK
    r.pad.lose("disconnected: No such device")  # what the device loop does on ENODEV
    r.ticks()
    assert r.mode is Mode.STAND  # within one tick of the loss
    x, y = r.layout.code("stick_x"), r.layout.code("stick_y")
    r.pad = Gamepad(r.layout, r.link, r.now, {x: (r.lo, r.hi), y: (r.lo, r.hi)}, deadman_down=True)
    r.button("deadman", True)  # the kernel's first report after reconnecting: the button still down
    r.stick(forward=1.0)
    r.ticks(20)
    assert r.mode is Mode.STAND
    r.button("deadman", False)
    r.now += 1.0
    r.button("deadman", True)
    r.stick(forward=0.5)
    r.ticks()
    assert r.mode is Mode.WALK


def test_a_streaming_pad_gone_silent_stands_the_robot_within_0_2_s(steerable_library):
    r = Robot(steerable_library, "dualshock")
    r.button("deadman", True)
    r.stick(forward=1.0)
    r.ticks()
    assert r.mode is Mode.WALK
    r.streaming = False  # Bluetooth out of range: nothing from now on
    silent_for = 0.0
    while r.mode is Mode.WALK:
        r.ticks()
        silent_for += r.rt.backend.period
    assert silent_for <= 0.2 and silent_for > SILENT_S


def test_the_arbiter_the_first_hold_wins_and_anyone_may_stop(steerable_library):
    arbiter = Arbiter()
    r = Robot(steerable_library, arbiter=arbiter)
    r.button("deadman", True)
    r.stick(forward=1.0)
    r.ticks()

    def tcp(line):
        request = r.rt.submit_nowait(in_tick(parse(line), "tcp console", arbiter))
        r.ticks()
        return request.reply

    refused = tcp("vel 0.1 0")
    assert not refused["ok"] and "the gamepad holds the robot" in refused["error"]
    assert not tcp("gait walk")["ok"] and r.rt.controller.gait == "trot"
    assert tcp("stop")["ok"] and r.mode is Mode.STAND  # any console may stop it
    r.button("deadman", False)
    r.ticks()
    assert tcp("walk")["ok"]  # once the gamepad lets go, the TCP console may move it
    r.ticks(2)
    assert r.mode is Mode.WALK
    r.button("deadman", True)  # the gamepad takes over the TCP console's walk...
    r.ticks()
    r.button("deadman", False)  # ...and its walk is then the gamepad's: letting go stands it
    r.ticks()
    assert r.mode is Mode.STAND and arbiter.holder is None


def test_layouts_are_known_by_vendor_then_name():
    assert layout_for(0x054C, "whatever") is LAYOUTS["dualshock"]
    assert layout_for(0, "Sony Interactive Entertainment Wireless Controller") is LAYOUTS["dualshock"]
    assert layout_for(0, "8BitDo Pro 2") is LAYOUTS["8bitdo"]
    assert layout_for(0x045E, "Xbox Wireless Controller") is LAYOUTS["xbox"]
    assert layout_for(0x1234, "a keyboard") is None
    # the kernel's codes: xpad's Y is BTN_Y, the code named BTN_WEST; Sony's triangle is BTN_NORTH
    assert LAYOUTS["xbox"].code("rest") == ecodes.BTN_Y == ecodes.BTN_WEST
    assert LAYOUTS["dualshock"].code("rest") == ecodes.BTN_NORTH


def test_a_mapping_file_overrides_and_bad_ones_are_refused_with_the_field(tmp_path):
    good = tmp_path / "pad.yaml"
    good.write_text("name: my pad\ndeadman: BTN_TR\nlimp: BTN_SELECT\nstick_y: ABS_RY\n")
    layout = load_layout(good)
    assert (layout.name, layout.deadman, layout.limp, layout.stick_y, layout.stand) == (
        "my pad", "BTN_TR", "BTN_SELECT", "ABS_RY", "BTN_SOUTH")  # fmt: skip
    for body, match in [
        ("deadman: ABS_X\n", "deadman: must name a button"),
        ("stick_x: BTN_TL\n", "stick_x: must name an axis"),
        ("deadman: BTN_NOPE\n", "deadman: must name a button"),
        ("dedman: BTN_TL\n", "dedman"),
        ("limp: BTN_TL\n", "a button each"),
        ("streams: 1\n", "streams: must be true or false"),
    ]:
        bad = tmp_path / "bad.yaml"
        bad.write_text(body)
        with pytest.raises(InputError, match=match) as err:
            load_layout(bad)
        assert str(bad) in str(err.value) and "\n" not in str(err.value)


@pytest.mark.skipif(not os.access("/dev/uinput", os.W_OK), reason="no writable /dev/uinput here (on a Pi: sudo "
                    "modprobe uinput, and run as a user who may write it)")  # fmt: skip
def test_a_virtual_controller_end_to_end(steerable_library):
    """A uinput device the kernel sees as a DualShock 4, found and read by the device loop itself."""
    import threading
    import time

    from evdev import AbsInfo, UInput

    from stoch_pi.console.gamepad import run_device

    caps = {ecodes.EV_KEY: [ecodes.BTN_SOUTH, ecodes.BTN_EAST, ecodes.BTN_NORTH, ecodes.BTN_WEST, ecodes.BTN_TL],
            ecodes.EV_ABS: [(c, AbsInfo(128, 0, 255, 0, 0, 0)) for c in (ecodes.ABS_X, ecodes.ABS_Y)]
            + [(ecodes.ABS_HAT0X, AbsInfo(0, -1, 1, 0, 0, 0))]}  # fmt: skip
    from stoch_pi.control.safety import Safety

    safety = Safety(enabled_checks=("tilt", "tracking", "sensor", "wiring"))  # a busy machine's late ticks: not here
    rt = Runtime(NullBackend(rate_hz=100.0, realtime=True), Controller(steerable_library, "trot"), safety)
    done = threading.Event()
    with UInput(caps, name="Wireless Controller", vendor=0x054C, product=0x09CC) as ui:
        loop = threading.Thread(target=rt.run, daemon=True)
        loop.start()
        rt.submit(lambda r: r.request_mode("stand") or {"ok": True})
        pad = threading.Thread(target=run_device, args=(Link(rt, Arbiter()), done.is_set, ui.device.path),
                               kwargs={"layout": LAYOUTS["xbox"]}, daemon=True)  # fmt: skip
        pad.start()
        time.sleep(3.0)
        ui.write(ecodes.EV_KEY, ecodes.BTN_TL, 1)
        ui.syn()
        time.sleep(0.1)
        ui.write(ecodes.EV_ABS, ecodes.ABS_Y, 0)
        ui.syn()
        time.sleep(0.3)
        assert rt.controller.mode is Mode.WALK
        ui.write(ecodes.EV_KEY, ecodes.BTN_TL, 0)
        ui.syn()
        time.sleep(0.1)
        assert rt.controller.mode is Mode.STAND
    done.set()
    rt.stop_requested.set()
    pad.join(3)


def test_run_refuses_a_bad_mapping_or_an_open_page_without_a_token_before_anything_moves(tmp_path):
    from tests.conftest import stoch_pi

    bad = tmp_path / "pad.yaml"
    bad.write_text("deadman: ABS_X\n")
    proc = stoch_pi("run", "--backend", "null", "--seconds", "1", "--gamepad", "--gamepad-map", bad)
    assert proc.returncode == 2 and f"{bad}: deadman: must name a button" in proc.stderr
    proc = stoch_pi("run", "--backend", "null", "--seconds", "1", "--web", "0.0.0.0:0")
    assert proc.returncode == 2 and "needs --token-file" in proc.stderr and "Traceback" not in proc.stderr


def test_run_with_a_gamepad_that_is_not_there_walks_and_says_so(caplog):
    from tests.conftest import stoch_pi

    proc = stoch_pi("run", "--backend", "null", "--seconds", "0.5", "--gamepad", "/dev/input/event-none", "--json")
    assert proc.returncode == 0, proc.stderr
    assert "gamepad: none connected at /dev/input/event-none" in proc.stderr + caplog.text
