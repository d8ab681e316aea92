"""One runtime per robot: an advisory lock taken before any device is opened.

A second process on the same chips is not a second robot: opening the PCA9685 resets it (the first runtime's
servos go limp), then both write the outputs (up to 35 deg apart per tick). So ``run``, ``calibrate`` and
``doctor`` on a backend that stands for the robot (``hardware``, and ``emulated``, its stand-in) take the lock
first, and a second one is refused with one line naming the holder.

The lock is ``flock`` on ``stoch-pi-robot.lock`` in ``/run/lock`` (every user can write there, so the service's
user and an ssh session's find the same file; ``STOCH_PI_LOCK_DIR`` overrides it). The kernel drops it when its
holder exits, however it exits (kill -9 included): there is no stale lock to clean. The file holds the holder's
PID and command line, for the refusal's message; it is made writable by all, since whoever takes it next may be
another user.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import fcntl
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from stoch_pi.errors import InputError
from stoch_pi.fileio import invoked_command

LOCK_NAME = "stoch-pi-robot.lock"
SHARED_DIR = Path("/run/lock")


def lock_dir() -> Path:
    override = os.environ.get("STOCH_PI_LOCK_DIR")
    if override:
        return Path(override)
    return SHARED_DIR if os.access(SHARED_DIR, os.W_OK | os.X_OK) else Path(tempfile.gettempdir())


def _open(path: Path) -> int:
    """The lock file, opened for writing without following a link; made if missing (by whoever comes first)."""
    flags = os.O_RDWR | os.O_NOFOLLOW | os.O_CLOEXEC
    for _ in range(3):
        with contextlib.suppress(FileNotFoundError):
            return os.open(path, flags)
        try:
            fd = os.open(path, flags | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue  # made by another process just now: open that one
        os.fchmod(fd, 0o666)  # whatever the umask: the next holder may be another user
        return fd
    raise InputError(f"{path}: cannot open the robot's lock file")


def _holder(fd: int) -> str:
    with contextlib.suppress(OSError, UnicodeDecodeError):
        text = os.pread(fd, 512, 0).decode().strip()
        if text:
            return text
    return "another process"


@contextlib.contextmanager
def robot_lock(what: str) -> Iterator[None]:
    """Hold the robot for this process (``what``: the backend, for the message); refuse if another holds it."""
    path = lock_dir() / LOCK_NAME
    try:
        fd = _open(path)
    except OSError as exc:
        raise InputError(f"{path}: cannot open the robot's lock file: {exc.strerror or exc}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise InputError(
                f"the robot ({what}) is in use by {_holder(fd)}; stop that first "
                "(the service: sudo systemctl stop stoch-pi)"
            ) from None
        since = _dt.datetime.now().replace(microsecond=0).isoformat(sep=" ")
        me = f"PID {os.getpid()} ({invoked_command()}, since {since})".encode()
        with contextlib.suppress(OSError):  # only the message needs it
            os.ftruncate(fd, 0)
            os.pwrite(fd, me, 0)
        yield
        with contextlib.suppress(OSError):
            os.ftruncate(fd, 0)
    finally:
        os.close(fd)  # releases the lock


def lock_if_robot(backend: str) -> contextlib.AbstractContextManager:
    """The robot's lock for a backend that stands for it; nothing for the others (many simulations may run)."""
    from stoch_pi.hal.registry import backend_class

    if getattr(backend_class(backend), "drives_robot", False):
        return robot_lock(f"--backend {backend}")
    return contextlib.nullcontext()
