"""The phone page: one page and one WebSocket, served by the robot (``stoch-pi run --web HOST:PORT``).

* ``GET /`` is the page (``page.html`` beside this file: no build step, nothing fetched from the internet);
  ``GET /ws`` opens the WebSocket. Nothing else is served: no command goes over plain HTTP.
* The WebSocket speaks the console protocol: one protocol line per message in, one JSON reply per message out
  (with ``line``, the line it answers), applied at the next tick under the arbiter, as the TCP console's are.
  Every ``STATUS_EVERY_S`` the page is also sent the status (``{"status": {...}}``).
* 127.0.0.1 by default; any other address needs the console's token: the first message must be ``auth TOKEN``
  within ``AUTH_TIMEOUT_S`` (compared in constant time), else the socket closes with code 4001. The Origin
  must be the page's own (a page elsewhere in the phone's browser cannot drive the robot).
* The joystick is hold-to-move: the page sends ``vel VX WZ`` every ``HEARTBEAT_S`` while a finger is on it, and
  the first one holds the robot for this page (``Arbiter``); one that repeats the last is a heartbeat only
  (nothing goes to the loop: another console's ``stop`` is not undone by a finger held still). When they stop
  coming for ``HOLD_S`` (the tab went to the background, the phone locked, the finger lifted without a
  goodbye) or the socket drops, the page lets go: the robot stands. Any other line lets go first.
"""

from __future__ import annotations

import asyncio
import contextlib
import hmac
import json
import logging
import socket
import threading
import time
from http import HTTPStatus
from pathlib import Path
from urllib.parse import urlsplit

from websockets.asyncio.server import ServerConnection, serve
from websockets.datastructures import Headers
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response

from stoch_pi.console.arbiter import Arbiter
from stoch_pi.console.protocol import finish, in_tick, parse
from stoch_pi.console.tcp import LOOP_TIMEOUT_S
from stoch_pi.control.loop import NOT_APPLIED
from stoch_pi.errors import InputError

log = logging.getLogger("stoch_pi.web")
PAGE = Path(__file__).with_name("page.html")
SOURCE = "phone page"
STATUS_EVERY_S = 0.1  # 10 Hz
HEARTBEAT_S = 0.05  # the page's, while a finger is on the joystick (page.html's HEARTBEAT_MS)
HOLD_S = 0.2  # no heartbeat for this long: let go (stand at the next tick: within the 0.3 s promised)
AUTH_TIMEOUT_S = 5.0
MAX_MESSAGE = 256


def page_status(rt, arbiter: Arbiter) -> dict:
    """What each page is sent every ``STATUS_EVERY_S``, made in the tick."""
    return {**rt.status(), "holder": arbiter.holder, "gaits": rt.controller.library.names()}


def _same_origin(request: Request) -> bool:
    origin, host = request.headers.get("Origin"), request.headers.get("Host")
    return bool(origin and host) and urlsplit(origin).netloc == host


class WebConsole:
    """The server, on an asyncio loop in a thread of its own; commands reach the control loop only through
    ``Runtime.submit_nowait`` (it never waits on the loop's thread, nor the loop on it)."""

    def __init__(self, runtime, listener: socket.socket, token: str | None = None, arbiter: Arbiter | None = None):
        self.runtime, self.listener, self.token = runtime, listener, token
        self.arbiter = arbiter or Arbiter()
        self.address = listener.getsockname()[:2]
        self.page = PAGE.read_bytes()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stopped: asyncio.Event | None = None
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="web-console", daemon=True)

    def start(self) -> WebConsole:
        self._thread.start()
        self._ready.wait(5.0)
        return self

    def close(self) -> None:
        if self._loop is not None and self._stopped is not None:
            with contextlib.suppress(RuntimeError):  # its loop already ended
                self._loop.call_soon_threadsafe(self._stopped.set)
        self._thread.join(timeout=3.0)

    def _serve(self) -> None:
        asyncio.run(self._main())

    async def _main(self) -> None:
        self._loop, self._stopped = asyncio.get_running_loop(), asyncio.Event()
        async with serve(self._connection, sock=self.listener, process_request=self._http,
                         max_size=MAX_MESSAGE, ping_interval=1.0, ping_timeout=1.0):  # fmt: skip
            self._ready.set()
            await self._stopped.wait()

    # ------------------------------------------------------------------------------------------ HTTP

    def _http(self, connection: ServerConnection, request: Request) -> Response | None:
        path = urlsplit(request.path).path
        if path == "/":
            headers = Headers({"Content-Type": "text/html; charset=utf-8", "Cache-Control": "no-store",
                               "Content-Security-Policy": "default-src 'self'; style-src 'unsafe-inline'; "
                               "script-src 'unsafe-inline'; connect-src 'self'"})  # fmt: skip
            return Response(HTTPStatus.OK, "OK", headers, self.page)
        if path != "/ws":
            return connection.respond(HTTPStatus.NOT_FOUND, "not found\n")
        if not _same_origin(request):
            log.warning("web console: refused a WebSocket from origin %r", request.headers.get("Origin"))
            return connection.respond(HTTPStatus.FORBIDDEN, "this console answers its own page only\n")
        return None  # the WebSocket handshake goes on

    # ------------------------------------------------------------------------------------------ one page

    async def _connection(self, ws: ServerConnection) -> None:
        peer = "{}:{}".format(*ws.remote_address[:2])
        if self.token is not None and not await self._authenticated(ws):
            return
        log.info("web console: %s connected", peer)
        page = _Page(self, ws)
        tasks = [asyncio.create_task(page.push_status()), asyncio.create_task(page.watch_heartbeat())]
        try:
            async for message in ws:
                await page.line(message if isinstance(message, str) else "")
        except ConnectionClosed:
            pass
        finally:
            for task in tasks:
                task.cancel()
            if page.holding:
                await page.let_go("the page's socket closed")
            log.info("web console: %s gone", peer)

    async def _authenticated(self, ws: ServerConnection) -> bool:
        try:
            first = await asyncio.wait_for(ws.recv(), AUTH_TIMEOUT_S)
        except (TimeoutError, ConnectionClosed):
            await ws.close(4001, "authenticate first: auth TOKEN")
            return False
        word, _, token = (first if isinstance(first, str) else "").partition(" ")
        if word != "auth" or not hmac.compare_digest(token.strip().encode(), self.token.encode()):
            log.warning("web console: a wrong token from %s", ws.remote_address[0])
            await ws.send(json.dumps({"ok": False, "line": "auth", "error": "wrong token"}))
            await ws.close(4001, "wrong token")
            return False
        await ws.send(json.dumps({"ok": True, "line": "auth", "auth": True}))
        return True

    async def apply(self, fn) -> dict:
        """Run ``fn`` at the next tick and await its reply, never blocking either thread."""
        loop = asyncio.get_running_loop()
        ready = loop.create_future()

        def done() -> None:  # the loop's thread
            loop.call_soon_threadsafe(lambda: ready.done() or ready.set_result(None))

        request = self.runtime.submit_nowait(fn, on_done=done)
        try:
            await asyncio.wait_for(asyncio.shield(ready), LOOP_TIMEOUT_S)
        except TimeoutError:
            if request.withdraw():
                return dict(NOT_APPLIED)
            await ready
        return {**(request.reply or {}), "applied_tick": request.applied_tick}


class _Page:
    """One connected page: its hold on the robot and its heartbeat."""

    def __init__(self, console: WebConsole, ws: ServerConnection):
        self.console, self.ws = console, ws
        self.holding = False
        self.last_vel = 0.0
        self.applied: str | None = None  # the joystick's last line, applied: its repeats are heartbeats only

    async def line(self, text: str) -> None:
        c = self.console
        if text.split(" ", 1)[0] == "auth":  # the page always starts with it; here none was needed
            await self._send({"ok": True, "line": "auth", "auth": "not needed"})
            return
        try:
            request = parse(text, c.runtime.controller.config.speed_range)
        except InputError as exc:
            await self._send({"ok": False, "line": text[:64], "error": str(exc)})
            return
        if request.command == "quit":
            await self.ws.close()
            return
        joystick = request.command == "vel"
        if joystick:
            self.last_vel = time.monotonic()
            if self.holding and text == self.applied:
                return  # the heartbeat: the same stick position again asks nothing more of the loop
        elif self.holding and request.command not in ("status", "help", "ping"):
            await self.let_go(f"{request.command} from the page")
        step = in_tick(request, SOURCE, c.arbiter)
        if joystick and not self.holding:
            step = self._holding_then(step)
        reply = finish(await c.apply(step))
        self.applied = text if joystick and reply.get("ok") else None
        if request.command in ("status", "help", "ping") or not joystick or not reply.get("ok"):
            await self._send({**reply, "line": text})  # the heartbeat's own replies are not sent back

    def _holding_then(self, step):
        """The first joystick line: hold the robot for this page, then apply it (one tick, so no race)."""

        def run(rt) -> dict:
            try:
                self.console.arbiter.hold(SOURCE)
            except InputError as exc:
                return {"ok": False, "error": str(exc)}
            self.holding = True
            return step(rt)

        return run

    async def let_go(self, why: str) -> None:
        self.holding, self.applied = False, None
        stood = await self.console.apply(lambda rt: {"ok": True, "stood": self.console.arbiter.let_go(SOURCE, rt)})
        if stood.get("stood"):
            log.info("web console: let go (%s): stand", why)

    async def watch_heartbeat(self) -> None:
        """Wakes when the heartbeat would be overdue, not on a fixed beat (the loop's thread shares the
        interpreter with this one)."""
        while True:
            overdue = self.last_vel + HOLD_S - time.monotonic()
            if self.holding and overdue < 0.0:
                await self.let_go("the page's heartbeat stopped")
            await asyncio.sleep(overdue + 0.005 if self.holding and overdue > 0.0 else HEARTBEAT_S)

    async def push_status(self) -> None:
        c = self.console
        while True:
            status = finish(await c.apply(lambda rt: page_status(rt, c.arbiter)))
            await self._send({"status": status})
            await asyncio.sleep(STATUS_EVERY_S)

    async def _send(self, reply: dict) -> None:
        with contextlib.suppress(ConnectionClosed):
            await self.ws.send(json.dumps(reply, separators=(",", ":"), default=str))
