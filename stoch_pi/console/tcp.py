"""The TCP console: newline-terminated commands from ``nc`` or a script, one JSON reply per line.

* Binds 127.0.0.1 by default. Any other address needs a token (read from a file only the service user can
  read); then every client's first line must be ``auth TOKEN``.
* At most ``max_clients`` clients; one more is told so and closed. Lines over ``MAX_LINE`` bytes are refused
  (the rest of that line is discarded). A client silent for ``idle_timeout_s`` is closed.
* One thread, non-blocking sockets (selectors): a slow or hostile client can't stall the loop or another
  client; the loop only ever sees whole, parsed requests through its inbox.
* Deadman: with ``deadman_s`` set, while walking, if no client has sent anything for that long, the robot
  stops (stand).
"""

from __future__ import annotations

import contextlib
import hmac
import os
import selectors
import socket
import stat
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from stoch_pi.console.protocol import MAX_LINE, encode, handle_line
from stoch_pi.errors import InputError
from stoch_pi.fileio import read_text

LOOPBACK = ("127.0.0.1", "localhost", "::1")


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


def parse_listen(text: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise InputError(f"--listen: expected HOST:PORT (e.g. 127.0.0.1:7600), got {text!r}")
    return host.strip("[]") or "127.0.0.1", int(port)


@dataclass
class _Client:
    sock: socket.socket
    buffer: bytearray = field(default_factory=bytearray)
    outbox: bytearray = field(default_factory=bytearray)
    authed: bool = False
    discarding: bool = False
    last_seen: float = field(default_factory=time.monotonic)
    closing: bool = False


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
    ):
        check_bind(host, token)
        self.runtime = runtime
        self.token = token
        self.max_clients = max_clients
        self.idle_timeout_s = idle_timeout_s
        self.deadman_s = deadman_s
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self.listener = socket.socket(family, socket.SOCK_STREAM)
        self.listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.listener.bind((host, port))
        except OSError as exc:
            self.listener.close()
            raise InputError(f"cannot listen on {host}:{port}: {exc.strerror}") from None
        self.listener.listen(8)
        self.listener.setblocking(False)
        self.address = self.listener.getsockname()[:2]
        self._selector = selectors.DefaultSelector()
        self._selector.register(self.listener, selectors.EVENT_READ)
        self._clients: dict[socket.socket, _Client] = {}
        self._stop = threading.Event()
        self._last_command = time.monotonic()
        self.refused = 0
        self.deadman_trips = 0
        self._thread = threading.Thread(target=self._serve, name="tcp-console", daemon=True)

    def start(self) -> TcpConsole:
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        for client in list(self._clients.values()):
            self._drop(client)
        self._selector.close()
        self.listener.close()

    # ------------------------------------------------------------------------------------------ serving

    def _serve(self) -> None:
        while not self._stop.is_set():
            for key, events in self._selector.select(timeout=0.05):
                if key.fileobj is self.listener:
                    self._accept()
                else:
                    client = self._clients.get(key.fileobj)
                    if client is None:
                        continue
                    if events & selectors.EVENT_READ:
                        self._receive(client)
                    if events & selectors.EVENT_WRITE and client.sock in self._clients:
                        self._flush(client)
            self._housekeeping()

    def _accept(self) -> None:
        try:
            sock, _ = self.listener.accept()
        except OSError:
            return
        sock.setblocking(False)
        if len(self._clients) >= self.max_clients:
            self.refused += 1
            with contextlib.suppress(OSError):
                sock.send(encode({"ok": False, "error": f"too many clients (max {self.max_clients})"}))
            sock.close()
            return
        client = _Client(sock, authed=self.token is None)
        self._clients[sock] = client
        self._selector.register(sock, selectors.EVENT_READ)

    def _receive(self, client: _Client) -> None:
        try:
            data = client.sock.recv(4096)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            data = b""
        if not data:
            self._drop(client)
            return
        client.last_seen = time.monotonic()
        client.buffer += data
        while True:
            newline = client.buffer.find(b"\n")
            if newline < 0:
                if len(client.buffer) > MAX_LINE:
                    if not client.discarding:
                        self._reply(client, {"ok": False, "error": f"line longer than {MAX_LINE} bytes"})
                    client.discarding = True
                    client.buffer.clear()
                return
            line = bytes(client.buffer[:newline]).rstrip(b"\r")
            del client.buffer[: newline + 1]
            if client.discarding:  # the tail of an oversize line
                client.discarding = False
                continue
            self._line(client, line)
            if client.closing:
                return

    def _line(self, client: _Client, line: bytes) -> None:
        if not client.authed:
            word, _, token = line.partition(b" ")
            ok = word == b"auth" and hmac.compare_digest(token.strip(), self.token.encode())
            if not ok:
                self._reply(client, {"ok": False, "error": "authenticate first: auth TOKEN"})
                client.closing = True
                self._flush(client)
                self._drop(client)
                return
            client.authed = True
            self._reply(client, {"ok": True, "auth": True})
            return
        self._last_command = time.monotonic()
        reply = handle_line(line, self.runtime)
        self._reply(client, reply)
        if reply.get("bye"):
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
        if client.sock in self._clients:
            events = selectors.EVENT_READ | (selectors.EVENT_WRITE if client.outbox else 0)
            self._selector.modify(client.sock, events)
            if len(client.outbox) > 1 << 16:  # it does not read its replies: let it go
                self._drop(client)

    def _drop(self, client: _Client) -> None:
        if self._clients.pop(client.sock, None) is not None:
            with contextlib.suppress(KeyError, ValueError):
                self._selector.unregister(client.sock)
        with contextlib.suppress(OSError):
            client.sock.close()

    def _housekeeping(self) -> None:
        now = time.monotonic()
        for client in list(self._clients.values()):
            if now - client.last_seen > self.idle_timeout_s:
                self._reply(client, {"ok": False, "error": "idle timeout"})
                self._drop(client)
        if self.deadman_s is not None and now - self._last_command > self.deadman_s:
            from stoch_pi.control.controller import Mode

            if self.runtime.controller.mode is Mode.WALK:
                self.runtime.submit(lambda rt: rt.controller.request_mode(Mode.STAND) or {"ok": True})
                self.deadman_trips += 1
            self._last_command = now
