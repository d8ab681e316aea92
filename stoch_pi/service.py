"""Running as a systemd service: sd_notify (READY, WATCHDOG, STOPPING, STATUS) and a journald log format.

The watchdog ping is sent from the control loop itself (an observer called at the end of every tick), at half
of ``WatchdogSec``: if the loop hangs, the pings stop and systemd kills and restarts the service. Nothing is
sent when ``NOTIFY_SOCKET`` is not set (a terminal, a test), so this costs one attribute check per tick.
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import sys
import time


class Notifier:
    def __init__(self, environ: dict | None = None, clock=time.monotonic):
        env = os.environ if environ is None else environ
        address = env.get("NOTIFY_SOCKET", "")
        self._address = "\0" + address[1:] if address.startswith("@") else address
        self._socket = None
        if self._address:
            self._socket = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC)
        usec = env.get("WATCHDOG_USEC", "")
        self.interval = int(usec) / 2e6 if usec.isdigit() and int(usec) > 0 else None
        self._clock = clock
        self._last_ping = float("-inf")

    @property
    def enabled(self) -> bool:
        return self._socket is not None

    def send(self, message: str) -> None:
        if self._socket is None:
            return
        with contextlib.suppress(OSError):  # systemd gone: nothing to tell
            self._socket.sendto(message.encode(), self._address)

    def ready(self, status: str = "") -> None:
        self.send("READY=1" + (f"\nSTATUS={status}" if status else ""))

    def stopping(self) -> None:
        self.send("STOPPING=1")

    def __call__(self, record) -> None:
        """Loop observer: WATCHDOG=1 at half the watchdog interval, only while ticks happen."""
        if self.interval is None:
            return
        now = self._clock()
        if now - self._last_ping >= self.interval:
            self._last_ping = now
            self.send("WATCHDOG=1")

    def close(self) -> None:
        if self._socket is not None:
            self._socket.close()
            self._socket = None


_PRIORITY = {logging.DEBUG: 7, logging.INFO: 6, logging.WARNING: 4, logging.ERROR: 3, logging.CRITICAL: 2}


class _JournalFormatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        return f"<{_PRIORITY.get(record.levelno, 6)}>{record.name}: {record.getMessage()}"


def setup_logging(level: int = logging.INFO) -> None:
    """One line per event: with a syslog priority prefix under journald, timestamps on a terminal."""
    handler = logging.StreamHandler(sys.stderr)
    if os.environ.get("JOURNAL_STREAM"):
        handler.setFormatter(_JournalFormatter())
    else:
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger("stoch_pi")
    root.handlers[:] = [handler]
    root.setLevel(level)
    root.propagate = False
