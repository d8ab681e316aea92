"""The phone page's server, spoken to as a browser would (the websockets client, real sockets), on a real-time
loop on the null backend: access rules, the protocol's replies, the heartbeat and the socket's loss."""

import asyncio
import json
import threading
import time
import urllib.error
import urllib.request

import pytest

pytest.importorskip("websockets", reason="the phone page needs the web extra (websockets)")
from websockets.asyncio.client import connect
from websockets.exceptions import InvalidStatus

from stoch_pi.console.arbiter import Arbiter
from stoch_pi.console.protocol import in_tick, parse
from stoch_pi.console.tcp import listen_socket
from stoch_pi.console.web import HOLD_S, WebConsole
from stoch_pi.control.controller import Controller, Mode
from stoch_pi.control.loop import Runtime
from stoch_pi.control.safety import Safety
from stoch_pi.hal.null import NullBackend

TOKEN = "a-token-of-sixteen-or-more"


@pytest.fixture
def served(steerable_library):
    """A loop in a thread, standing, and its page served on an ephemeral port: (runtime, console, base URL)."""
    safety = Safety(enabled_checks=("tilt", "tracking", "sensor", "wiring"))  # late ticks are not under test
    rt = Runtime(NullBackend(rate_hz=100.0, realtime=True), Controller(steerable_library, "trot"), safety)
    thread = threading.Thread(target=rt.run, daemon=True)
    thread.start()
    rt.submit(lambda r: r.request_mode("stand") or {"ok": True})
    consoles = []

    def serve(host="127.0.0.1", token=None):
        console = WebConsole(rt, listen_socket(host, 0), token, Arbiter()).start()
        consoles.append(console)
        return console, f"127.0.0.1:{console.address[1]}"

    yield rt, serve
    for console in consoles:
        console.close()
    rt.stop_requested.set()
    thread.join(2)


def _wait(predicate, timeout=3.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.005)
    return False


def _mode_within(rt, mode, timeout: float):
    """True once the robot is in ``mode``, waited for without holding up the page's event loop."""
    return asyncio.to_thread(_wait, lambda: rt.controller.mode is mode, timeout)


def _page(where: str):
    """A WebSocket as the page opens it: to its own origin."""
    return connect(f"ws://{where}/ws", origin=f"http://{where}")


def _from_tcp(rt, console, line: str) -> dict:
    """A line from the TCP console, under the page's arbiter, applied at the next tick."""
    return rt.submit(in_tick(parse(line), "tcp console", console.arbiter))


async def _replies(ws, n):
    """The next ``n`` replies, the status pushes skipped."""
    out = []
    while len(out) < n:
        m = json.loads(await asyncio.wait_for(ws.recv(), 3))
        if "status" not in m:
            out.append(m)
    return out


def test_the_page_is_served_and_nothing_moves_over_plain_http(served):
    rt, serve = served
    _, where = serve()
    page = urllib.request.urlopen(f"http://{where}/").read().decode()
    assert "<title>stoch-pi</title>" in page and "http" not in page.split("<script>")[1].replace("https:", "")
    for path in ("/walk", "/ws?line=walk", "/vel?vx=1"):
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(f"http://{where}{path}")
        assert err.value.code in (403, 404)  # /ws without its upgrade and Origin: forbidden
    assert rt.controller.mode is Mode.STAND


def test_a_websocket_from_another_origin_is_refused(served):
    _, serve = served
    _, where = serve()

    async def go():
        with pytest.raises(InvalidStatus) as err:
            async with connect(f"ws://{where}/ws", origin="http://evil.example"):
                pass
        assert err.value.response.status_code == 403
        with pytest.raises(InvalidStatus):  # no Origin at all: not a page of ours
            async with connect(f"ws://{where}/ws"):
                pass

    asyncio.run(go())


def test_off_loopback_the_token_is_required_and_a_wrong_one_closes_with_4001(served):
    rt, serve = served
    _, where = serve("0.0.0.0", TOKEN)
    origin = f"http://{where}"

    async def go():
        async with connect(f"ws://{where}/ws", origin=origin) as ws:
            await ws.send("auth wrong-token-wrong-token")
            assert json.loads(await ws.recv()) == {"ok": False, "line": "auth", "error": "wrong token"}
            await asyncio.wait_for(ws.wait_closed(), 3)
            assert ws.close_code == 4001
        async with connect(f"ws://{where}/ws", origin=origin) as ws:
            await ws.send("walk")  # before auth: not a command
            await asyncio.wait_for(ws.wait_closed(), 3)
            assert ws.close_code == 4001
        async with connect(f"ws://{where}/ws", origin=origin) as ws:
            await ws.send(f"auth {TOKEN}")
            assert json.loads(await ws.recv())["auth"] is True
            await ws.send("rest")
            (reply,) = await _replies(ws, 1)
            assert reply["ok"] and reply["line"] == "rest"

    asyncio.run(go())
    assert rt.controller.mode is Mode.REST


def test_refusals_come_back_with_their_reason_and_status_at_10_hz(served):
    _, serve = served
    _, where = serve()

    async def go():
        async with _page(where) as ws:
            await ws.send("gait moonwalk")
            await ws.send("vel 99 0")
            bad_gait, bad_vel = await _replies(ws, 2)
            assert not bad_gait["ok"] and "moonwalk" in bad_gait["error"] and bad_gait["line"] == "gait moonwalk"
            assert not bad_vel["ok"] and "vel VX must be in" in bad_vel["error"]
            t0, stamps = time.monotonic(), []
            while time.monotonic() - t0 < 1.0:
                m = json.loads(await ws.recv())
                if "status" in m:
                    stamps.append(m["status"]["t"])
                    assert {"mode", "gait", "vel", "yaw_rate_deg_s", "heading_error_deg", "faults", "loop"} <= set(
                        m["status"]
                    )
            return stamps

    stamps = asyncio.run(go())
    assert len(stamps) >= 9  # 10 Hz, a push or so lost to the timing at either end


def test_the_joystick_holds_the_robot_and_its_heartbeat_stopping_stands_it_within_0_3_s(served):
    rt, serve = served
    _, where = serve()
    vx = rt.controller.fastest_mps() / 2

    async def go():
        async with _page(where) as ws:
            for _ in range(10):  # a finger on the joystick: 20 Hz
                await ws.send(f"vel {vx:.2f} 5")
                stopped = time.monotonic()  # after the last: the tab went to the background, with no goodbye
                await asyncio.sleep(0.05)
            assert rt.controller.mode is Mode.WALK
            assert await _mode_within(rt, Mode.STAND, 1.0)
            return time.monotonic() - stopped

    took = asyncio.run(go())
    assert HOLD_S <= took <= 0.3


def test_a_dropped_socket_stands_the_robot_and_the_holder_wins(served):
    rt, serve = served
    console, where = serve()
    vx = rt.controller.fastest_mps() / 2

    async def go():
        async with _page(where) as ws:
            await ws.send(f"vel {vx:.2f} 0")
            await asyncio.sleep(0.05)
            assert console.arbiter.holder == "phone page"
            refused = _from_tcp(rt, console, "gait walk")
            assert not refused["ok"] and "phone page holds the robot" in refused["error"]
            assert await _mode_within(rt, Mode.WALK, 0.15)
            await ws.send(f"vel {vx:.2f} 0")
            dropped = time.monotonic()
            ws.transport.abort()  # the phone's Wi-Fi went: no close frame
        assert await _mode_within(rt, Mode.STAND, 1.0)
        return time.monotonic() - dropped

    took = asyncio.run(go())
    assert took <= 0.3 and console.arbiter.holder is None


def test_a_finger_held_still_is_a_heartbeat_only_and_does_not_undo_another_consoles_stop(served):
    rt, serve = served
    console, where = serve()
    vx = rt.controller.fastest_mps() / 2

    async def go():
        async with _page(where) as ws:
            await ws.send(f"vel {vx:.2f} 0")
            assert await _mode_within(rt, Mode.WALK, 1.0)
            assert _from_tcp(rt, console, "stop")["ok"]  # anyone may stop it
            for _ in range(6):  # the finger still there, not moving: the heartbeat keeps the hold, moves nothing
                await ws.send(f"vel {vx:.2f} 0")
                await asyncio.sleep(0.05)
            assert rt.controller.mode is Mode.STAND and console.arbiter.holder == "phone page"
            await ws.send(f"vel {vx:.2f} 4")  # the finger moves: that is a command
            assert await _mode_within(rt, Mode.WALK, 1.0)

    asyncio.run(go())
