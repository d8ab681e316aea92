"""The TCP console: newline-terminated commands from ``nc`` or a script, one JSON reply per line.

* Binds 127.0.0.1 by default. Any other address needs a token (read from a file only the service user can
  read); then every client's first line must be ``auth TOKEN``, within ``auth_timeout_s``, or it is dropped.
* At most ``max_clients`` clients. A client is *proven* once it has authenticated (token) or sent one valid
  command (loopback). When every slot is taken, a newcomer takes the slot of the oldest unproven client, else of
  the proven client silent longest if it has been silent ``SILENT_EVICT_S`` or more (a phone whose Wi-Fi dropped
  sends no FIN): silent sockets cannot lock the operator out. TCP keepalive finds such a peer gone within
  ~11 s even when no slot is wanted. Beyond that, a newcomer is refused.
* End of input is not the end of the conversation: every line received before it (a last one without its
  newline included) is applied in order and answered, then the connection closes. So
  ``printf 'walk\nstop\n' | nc -q1 HOST PORT`` walks, then stops.
* Lines over ``MAX_LINE`` bytes are refused (the rest of that line is discarded). A client silent for
  ``idle_timeout_s`` is closed.
* Fairness: one thread, non-blocking sockets, and never a wait on the loop. Each client has at most one
  request in the loop at a time; its next line is read only after that reply. So whatever one client sends
  (20 000 pipelined pings), every other client's command, ``stop`` included, reaches the loop's inbox at once
  and is applied at the next tick. The loop wakes this thread through a socket pair when a reply is ready.
* A client that does not read its replies stops being served once ``MAX_OUTBOX`` bytes wait for it, and is
  dropped if they are still waiting ``write_timeout_s`` later (or at 4x that size at once).
* Deadman: with ``deadman_s`` set, while walking, if no client has sent a *valid* command that sets motion
  (``FEEDS_DEADMAN``: ``ping`` is the explicit heartbeat) for that long, the robot stops (stand). ``status`` and
  ``help`` do not feed it (a screen that polls its status would keep a robot walking with nobody at the keys),
  nor do empty lines, unknown commands and bad arguments.
* A request the loop has not taken within ``LOOP_TIMEOUT_S`` is withdrawn, never applied later: its reply
  says it was not applied.
"""

from __future__ import annotations

import contextlib
import hmac
import logging
import os
import selectors
import socket
import stat
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from stoch_pi.console.arbiter import Arbiter
from stoch_pi.console.protocol import MAX_LINE, encode, finish, in_tick, parse
from stoch_pi.control.loop import NOT_APPLIED
from stoch_pi.errors import InputError
from stoch_pi.fileio import read_text

LOOPBACK = ("127.0.0.1", "localhost", "::1")
log = logging.getLogger("stoch_pi.console")
QUIET = frozenset({"status", "help", "ping"})  # polled many times a second: not logged


def read_token(path: str | os.PathLike) -> str:
    """The console token, from a file that nobody but its owner may read."""
    p = Path(path)
    token = read_text(p, "token", max_bytes=4096).strip()
    if p.stat().st_mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise InputError(f"{p}: the token file must be readable by its owner only (chmod 600)")
    if len(token) < 16:
        raise InputError(f"{p}: the token must be at least 16 characters")
    return token


def check_bind(host: str, token: str | None) -> None:
    """Loopback is open to local users only; anything else needs a token."""
    if host not in LOOPBACK and not token:
        raise InputError(f"refusing to listen on {host}: a non-loopback console needs --token-file")


def parse_listen(text: str, what: str = "--listen") -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise InputError(f"{what}: expected HOST:PORT (e.g. 127.0.0.1:7600), got {text!r}")
    return host.strip("[]") or "127.0.0.1", int(port)


FEEDS_DEADMAN = frozenset({"gait", "speed", "turn", "vel", "stand", "stop", "walk", "rest", "limp", "ping"})
SILENT_EVICT_S = 1.0  # a proven client silent this long may give its slot to a newcomer
KEEPALIVE = (5, 2, 3)  # TCP keepalive: idle s before the first probe, s between probes, probes before giving up
MAX_OUTBOX = 1 << 14  # bytes of unread replies after which a client's further lines wait
MAX_INBUF = 8 * MAX_LINE  # bytes of unprocessed input after which a client's socket is not read
LOOP_TIMEOUT_S = 1.0  # a request the loop has not applied by then is answered with an error


@dataclass
class _Client:
    sock: socket.socket
    since: float
    buffer: bytearray = field(default_factory=bytearray)
    outbox: bytearray = field(default_factory=bytearray)
    proven: bool = False
    discarding: bool = False
    last_seen: float = 0.0
    closing: bool = False
    eof: bool = False  # the peer has sent all it will: answer what it sent, then close
    pending: object | None = None  # the Request in the loop's inbox
    pending_line: str = ""  # its line, for the log
    peer: str = ""
    pending_since: float = 0.0
    blocked_since: float | None = None  # when the outbox first went over MAX_OUTBOX
    events: int = selectors.EVENT_READ  # what the selector watches for it (0: parked, not registered)


def listen_socket(host: str, port: int) -> socket.socket:
    """The console's socket, bound and listening: done before the backend opens, so a port in use is refused
    before anything on the robot is touched."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    listener = socket.socket(family, socket.SOCK_STREAM)
    listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        listener.bind((host, port))
    except OSError as exc:
        listener.close()
        raise InputError(f"cannot listen on {host}:{port}: {exc.strerror}") from None
    listener.listen(8)
    listener.setblocking(False)
    return listener


def _peer(sock: socket.socket) -> str:
    with contextlib.suppress(OSError):
        host, port = sock.getpeername()[:2]
        return f"{host}:{port}"
    return "?"


def _keepalive(sock: socket.socket) -> None:
    """Probe an idle peer, so that one gone without a FIN (Wi-Fi out of range) is found and dropped."""
    with contextlib.suppress(OSError, AttributeError):  # the TCP_KEEP* names are Linux's
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_KEEPALIVE, 1)
        idle, interval, count = KEEPALIVE
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_KEEPIDLE, idle)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_KEEPINTVL, interval)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_KEEPCNT, count)


class TcpConsole:
    def __init__(
        self,
        runtime,
        host: str = "127.0.0.1",
        port: int = 7600,
        token: str | None = None,
        max_clients: int = 4,
        idle_timeout_s: float = 300.0,
        deadman_s: float | None = None,
        auth_timeout_s: float = 2.0,
        write_timeout_s: float = 2.0,
        listener: socket.socket | None = None,
        arbiter: Arbiter | None = None,
    ):
        if listener is not None:
            host = listener.getsockname()[0]
        check_bind(host, token)
        self.runtime = runtime
        self.arbiter = arbiter or Arbiter()
        self.token = token
        self.max_clients = max_clients
        self.idle_timeout_s = idle_timeout_s
        self.deadman_s = deadman_s
        self.auth_timeout_s = auth_timeout_s
        self.write_timeout_s = write_timeout_s
        self.listener = listener or listen_socket(host, port)
        self.address = self.listener.getsockname()[:2]
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._wake_w.setblocking(False)
        self._selector = selectors.DefaultSelector()
        self._selector.register(self.listener, selectors.EVENT_READ)
        self._selector.register(self._wake_r, selectors.EVENT_READ)
        self._clients: dict[socket.socket, _Client] = {}
        self._stop = threading.Event()
        self._last_command = time.monotonic()
        self.refused = 0
        self.evicted = 0
        self.deadman_trips = 0
        self._thread = threading.Thread(target=self._serve, name="tcp-console", daemon=True)

    @property
    def connected(self) -> int:
        return len(self._clients)

    def start(self) -> TcpConsole:
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        self._wake()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        for client in list(self._clients.values()):
            self._drop(client)
        self._selector.close()
        self.listener.close()
        self._wake_r.close()
        self._wake_w.close()

    def _wake(self) -> None:
        """Called by the loop's thread when a reply is ready: never blocks, never raises."""
        with contextlib.suppress(OSError):
            self._wake_w.send(b"\0")

    # ------------------------------------------------------------------------------------------ serving

    def _serve(self) -> None:
        while not self._stop.is_set():
            for key, events in self._selector.select(timeout=0.05):
                if key.fileobj is self.listener:
                    self._accept()
                elif key.fileobj is self._wake_r:
                    with contextlib.suppress(OSError):
                        while self._wake_r.recv(4096):
                            pass
                else:
                    client = self._clients.get(key.fileobj)
                    if client is None:
                        continue
                    if events & selectors.EVENT_READ:
                        self._receive(client)
                    if events & selectors.EVENT_WRITE and client.sock in self._clients:
                        self._flush(client)
            for client in list(self._clients.values()):
                self._advance(client)
            self._housekeeping()

    def _accept(self) -> None:
        try:
            sock, _ = self.listener.accept()
        except OSError:
            return
        sock.setblocking(False)
        now = time.monotonic()
        if len(self._clients) >= self.max_clients:
            victim = self._slot_for_newcomer(now)
            if victim is None:
                self.refused += 1
                with contextlib.suppress(OSError):
                    sock.send(encode({"ok": False, "error": f"too many clients (max {self.max_clients})"}))
                sock.close()
                return
            self.evicted += 1
            why = "authenticate sooner" if not victim.proven else f"silent for {now - victim.last_seen:.0f} s"
            self._reply(victim, {"ok": False, "error": f"slot given to a newer client ({why})"})
            self._drop(victim)
        _keepalive(sock)
        client = _Client(sock, since=now, last_seen=now, peer=_peer(sock))
        self._clients[sock] = client
        self._selector.register(sock, selectors.EVENT_READ)

    def _slot_for_newcomer(self, now: float) -> _Client | None:
        """Whose slot a newcomer takes when all are in use: the oldest unproven client, else the proven one silent
        longest if silent ``SILENT_EVICT_S`` or more, else nobody's."""
        unproven = [c for c in self._clients.values() if not c.proven]
        if unproven:
            return min(unproven, key=lambda c: c.since)
        silent = min(self._clients.values(), key=lambda c: c.last_seen)
        return silent if now - silent.last_seen >= SILENT_EVICT_S and silent.pending is None else None

    def _receive(self, client: _Client) -> None:
        try:
            data = client.sock.recv(4096)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:  # reset, or keepalive gave up: nobody is there to answer
            self._drop(client)
            return
        if not data:  # end of input: what was sent is still answered (_advance closes it after)
            client.eof = True
            if client.buffer and not client.buffer.endswith(b"\n") and not client.discarding:
                client.buffer += b"\n"  # a last line without its newline is a line
            self._set_events(client)
            return
        client.last_seen = time.monotonic()
        client.buffer += data
        if client.discarding or (b"\n" not in client.buffer and len(client.buffer) > MAX_LINE):
            self._discard_long_line(client)

    def _discard_long_line(self, client: _Client) -> None:
        newline = client.buffer.find(b"\n")
        if not client.discarding:
            self._reply(client, {"ok": False, "error": f"line longer than {MAX_LINE} bytes"})
            client.discarding = True
        if newline < 0:
            client.buffer.clear()
        else:  # the tail of the oversize line ends here
            del client.buffer[: newline + 1]
            client.discarding = False

    def _advance(self, client: _Client) -> None:
        """Reply to a finished request, then take this client's next lines until one goes to the loop."""
        if client.sock not in self._clients:
            return
        if client.pending is not None:
            if not client.pending.done.is_set():
                late = time.monotonic() - client.pending_since > LOOP_TIMEOUT_S  # the loop stopped, or is stuck
                if late and client.pending.withdraw():
                    client.pending = None
                    self._reply(client, dict(NOT_APPLIED))
                return
            reply = {**(client.pending.reply or {}), "applied_tick": client.pending.applied_tick}
            client.pending = None
            if client.pending_line.split(" ", 1)[0] not in QUIET:  # who, what, and what came of it
                outcome = f"ok, mode {reply.get('mode')}" if reply.get("ok") else f"refused: {reply.get('error')}"
                log.info("console %s: %r -> %s", client.peer, client.pending_line, outcome)
            self._reply(client, finish(reply))
        while client.pending is None and not client.closing and len(client.outbox) <= MAX_OUTBOX:
            newline = client.buffer.find(b"\n")
            if newline < 0:
                break
            line = bytes(client.buffer[:newline]).rstrip(b"\r")
            del client.buffer[: newline + 1]
            self._line(client, line)
        if client.eof and client.pending is None and not client.closing and b"\n" not in client.buffer:
            self._close_after_reply(client)  # every line it sent has its answer
        if client.sock in self._clients:
            self._set_events(client)

    def _line(self, client: _Client, line: bytes) -> None:
        if self.token is not None and not client.proven:
            word, _, token = line.partition(b" ")
            ok = word == b"auth" and hmac.compare_digest(token.strip(), self.token.encode())
            if not ok:
                self._reply(client, {"ok": False, "error": "authenticate first: auth TOKEN"})
                self._close_after_reply(client)
                return
            client.proven = True
            self._reply(client, {"ok": True, "auth": True})
            return
        try:
            request = parse(line, self.runtime.controller.config.speed_range)
        except InputError as exc:
            self._reply(client, {"ok": False, "error": str(exc)})
            return
        client.proven = True
        if request.command in FEEDS_DEADMAN:
            self._last_command = time.monotonic()
        if request.command == "quit":
            self._reply(client, {"ok": True, "bye": True})
            self._close_after_reply(client)
            return
        client.pending = self.runtime.submit_nowait(in_tick(request, "tcp console", self.arbiter), on_done=self._wake)
        client.pending_line = line.decode("ascii", "replace").strip()
        client.pending_since = time.monotonic()

    def _close_after_reply(self, client: _Client) -> None:
        client.closing = True
        self._flush(client)
        self._drop(client)

    def _reply(self, client: _Client, reply: dict) -> None:
        client.outbox += encode(reply)
        self._flush(client)

    def _flush(self, client: _Client) -> None:
        if client.outbox:
            try:
                sent = client.sock.send(client.outbox)
                del client.outbox[:sent]
            except (BlockingIOError, InterruptedError):
                pass
            except OSError:
                self._drop(client)
                return
        if client.sock not in self._clients:
            return
        if len(client.outbox) > 4 * MAX_OUTBOX:  # it does not read its replies: let it go
            self._drop(client)
            return
        client.blocked_since = None if len(client.outbox) <= MAX_OUTBOX else client.blocked_since or time.monotonic()
        self._set_events(client)

    def _set_events(self, client: _Client) -> None:
        reading = not client.eof and (client.pending is None or len(client.buffer) < MAX_INBUF)  # else: backpressure
        events = (selectors.EVENT_READ if reading else 0) | (selectors.EVENT_WRITE if client.outbox else 0)
        if events == client.events:
            return
        with contextlib.suppress(KeyError, ValueError):
            if not events:  # nothing to read or write until its request comes back: park it
                self._selector.unregister(client.sock)
            elif not client.events:
                self._selector.register(client.sock, events)
            else:
                self._selector.modify(client.sock, events)
        client.events = events

    def _drop(self, client: _Client) -> None:
        if self._clients.pop(client.sock, None) is not None and client.events:
            with contextlib.suppress(KeyError, ValueError):
                self._selector.unregister(client.sock)
        with contextlib.suppress(OSError):
            client.sock.close()

    def _housekeeping(self) -> None:
        now = time.monotonic()
        for client in list(self._clients.values()):
            if self.token is not None and not client.proven and now - client.since > self.auth_timeout_s:
                self._reply(client, {"ok": False, "error": "authentication timeout"})
                self._drop(client)
            elif now - client.last_seen > self.idle_timeout_s:
                self._reply(client, {"ok": False, "error": "idle timeout"})
                self._drop(client)
            elif client.blocked_since is not None and now - client.blocked_since > self.write_timeout_s:
                self._drop(client)  # its replies have waited too long: it does not read them
        if self.deadman_s is not None and now - self._last_command > self.deadman_s:
            from stoch_pi.control.controller import Mode

            if self.runtime.controller.mode is Mode.WALK and self.arbiter.driver in (None, "tcp console"):
                self.runtime.submit_nowait(self._deadman_stand)
            self._last_command = now

    def _deadman_stand(self, rt) -> dict:
        """In the tick: stand, if the walk is still this console's (a gamepad may have taken over meanwhile)."""
        from stoch_pi.control.controller import Mode

        if self.arbiter.driver in (None, "tcp console") and rt.controller.mode is Mode.WALK:
            rt.controller.request_mode(Mode.STAND)
            self.deadman_trips += 1
            log.warning("deadman: no motion command for %g s: stand", self.deadman_s)
        return {"ok": True}
