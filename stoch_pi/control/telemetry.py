"""Telemetry: every tick into a preallocated ring buffer; a writer thread streams it to disk as the run goes.

The tick only copies ~45 numbers into the ring (no allocation, no I/O, no lock). Every ``flush_s``, or as soon
as the ring is half full, the writer thread appends the rows written since its last visit to ``<file>.partial``
and fsyncs it, so a kill -9, a watchdog kill or a power cut loses at most the last ``flush_s`` (plus what the
disk had not written). Memory stays flat however long the run: nothing but the ring is kept. The stream is
capped: past ``max_bytes / 2`` it is rotated to ``<file>.partial.1`` (replacing the older half), so a service
that runs for days keeps its last ``max_bytes``. At the end of the run (``close``) the stream becomes ``<file>``
(``.npz``) atomically, and only if the run recorded anything: a run that failed to start never replaces the
previous file.

The path is checked when the telemetry is made, before anything moves: a directory that cannot be written (a
read-only file system included), a disk with less than ``MIN_FREE_BYTES`` free, or a stream that is a symbolic
link is bad input. The live stream is claimed (``flock``): a second run on the same path is refused instead of
taking the live stream for a crashed one. A write that fails later (a full disk) is logged once and recording
stops; the robot does not; at the end, a stream that cannot become the ``.npz`` stays as it is, readable. A
stream left by a killed run is kept, as ``<stem>.crashed-<time>.npz`` (or renamed ``.crashed-<time>.partial``
where the disk has no room for the conversion).

The stream (``stoch-telemetry/1``): ``MAGIC``, a 4-byte little-endian header length, a JSON header (the columns
and their widths, the label arrays), then float64 rows; a torn last row is ignored. ``read_telemetry`` reads it
(with its older half) or the ``.npz``; ``stoch-pi kmp extract`` and ``stoch-pi telemetry plot`` take either.

File keys: ``t`` (s), ``q`` (measured joint angles, rad: what ``stoch-pi kmp extract`` reads, as the paper's
experimental kMPs), ``q_commanded``, ``enabled``, ``phase``, ``mode`` and ``gait`` (indices into ``modes`` and
``gaits``), ``imu_quaternion`` (w, x, y, z), ``imu_gyro``, ``imu_accel``, ``fault`` (0 none, else 1 + index into
``fault_kinds``), ``compute_us``, ``yaw_rate_command`` and ``yaw_rate`` (deg/s: the steering's command and the
measured, low-passed IMU rate), ``heading_error`` (deg), ``turn_u`` (the turning amount), ``body_pose`` (x, y in
m and yaw in rad of the body in the world, where the backend knows it: sim and emulated; NaN on the robot),
``joints``, ``notes`` (JSON: what the run was for, e.g. the identification routine's schedule), ``lapped`` (rows
the writer missed), ``dropped`` (rows not written).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import fcntl
import json
import logging
import os
import shutil
import struct
import threading
from pathlib import Path

import numpy as np

from stoch_pi import robot
from stoch_pi.control.controller import Mode
from stoch_pi.control.safety import FAULT_KINDS
from stoch_pi.errors import InputError
from stoch_pi.fileio import clear_leftovers, replaced_atomically

log = logging.getLogger("stoch_pi.telemetry")
MODES = tuple(m.value for m in Mode)
MAGIC = b"STOCHTEL1\n"
MIN_FREE_BYTES = 16 << 20
INT_KEYS = ("enabled", "mode", "gait", "fault")

COLUMNS: dict[str, int] = {  # name -> width, in row order
    "t": 1, "q": 8, "q_commanded": 8, "enabled": 1, "phase": 1, "mode": 1, "gait": 1,
    "imu_quaternion": 4, "imu_gyro": 3, "imu_accel": 3, "fault": 1, "compute_us": 1,
    "yaw_rate_command": 1, "yaw_rate": 1, "heading_error": 1, "turn_u": 1, "body_pose": 3,
}  # fmt: skip
UNKNOWN_POSE = (np.nan, np.nan, np.nan)
WIDTH = sum(COLUMNS.values())


def partial_path(path: Path) -> Path:
    return path.with_name(path.name + ".partial")


class Telemetry:
    def __init__(
        self,
        path: str | os.PathLike,
        gaits: list[str],
        capacity: int = 1 << 13,
        flush_s: float = 1.0,
        max_bytes: int = 256 << 20,
        notes: dict | None = None,
    ):
        self.path = Path(path)
        self.gaits = list(gaits)
        self.notes = dict(notes or {})  # what the run was for (JSON): the identification routine's schedule
        self.stream = partial_path(self.path)
        self.older = self.stream.with_name(self.stream.name + ".1")
        self._header = self._make_header()
        try:
            self._check_path()
            self._recover_leftover()
            self._file = self._open_stream()
            self._check_free_space()
        except OSError as exc:  # a read-only file system, a permission: one line, before anything moves
            raise InputError(f"{self.path}: cannot write telemetry there: {exc.strerror or exc}") from None
        self._gait_index = {g: i for i, g in enumerate(self.gaits)}
        self._mode_index = {m: i for i, m in enumerate(Mode)}  # by member: cheaper in the tick than by .value
        self._ring: list[tuple | None] = [None] * capacity  # rows as the tick made them; numbers in the writer
        self.capacity = capacity
        self._half = capacity // 2
        self.max_bytes = max_bytes
        self._written = 0  # rows the loop has written (monotonic)
        self._collected = 0  # rows the writer has appended to the stream
        self._stream_bytes = len(self._header)
        self._lock = threading.Lock()  # between the writer thread and flush/close, never taken by the tick
        self._stop = threading.Event()
        self._flush_now = threading.Event()
        self.lapped = 0
        self.ground_truth = None  # the backend's ground_truth, where it has one: each row's body_pose
        self.dropped = 0
        self._failed = False
        self._flush_s = flush_s
        self._thread = threading.Thread(target=self._writer, name="telemetry", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------------------------------ start

    def _check_path(self) -> None:
        """Bad paths are bad input, found before the robot moves."""
        where = self.path
        if where.is_dir():
            raise InputError(f"{where}: the telemetry path is a directory; give a file name (e.g. run.npz)")
        try:
            where.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"{where}: cannot write telemetry there: {exc.strerror or exc}") from None
        clear_leftovers(where)  # a conversion a kill -9 interrupted

    def _check_free_space(self) -> None:
        free = shutil.disk_usage(self.stream.parent).free
        if free < MIN_FREE_BYTES:
            self._file.close()
            self.stream.unlink(missing_ok=True)
            raise InputError(f"{self.path}: only {free >> 20} MB free there; telemetry needs {MIN_FREE_BYTES >> 20} MB")

    def _recover_leftover(self) -> None:
        """A stream already there is a live run's (refused) or a killed run's (kept under another name)."""
        if self.stream.is_symlink():
            raise InputError(f"{self.stream}: is a symbolic link; telemetry is not written through one")
        if not self.stream.exists():
            self.older.unlink(missing_ok=True)
            return
        with open(self.stream, "rb") as f:
            try:
                fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                busy = f"{self.path}: a running stoch-pi is writing this telemetry; give another path"
                raise InputError(busy) from None
        when = _dt.datetime.fromtimestamp(self.stream.stat().st_mtime).strftime("%Y%m%d-%H%M%S")
        kept = self.path.with_name(f"{self.path.stem}.crashed-{when}.npz")
        try:
            data = read_telemetry(self.stream)
            _save_npz(kept, data)
            log.warning("telemetry of an interrupted run kept as %s", kept)
        except InputError as exc:
            log.warning("an interrupted run's telemetry could not be read (%s); discarded", exc)
        except OSError as exc:  # no room to convert it (a full disk): keep it as it is, under another name
            kept = kept.with_suffix(".partial")
            os.replace(self.stream, kept)
            log.warning("telemetry of an interrupted run kept as %s (not converted: %s)", kept, exc.strerror or exc)
        self.stream.unlink(missing_ok=True)
        self.older.unlink(missing_ok=True)

    def _make_header(self) -> bytes:
        meta = {
            "format": "stoch-telemetry/1",
            "columns": COLUMNS,
            "joints": list(robot.JOINTS),
            "gaits": self.gaits,
            "modes": list(MODES),
            "fault_kinds": list(FAULT_KINDS),
            "notes": self.notes,
        }
        text = json.dumps(meta).encode()
        return MAGIC + struct.pack("<I", len(text)) + text

    def _open_stream(self):
        """A new stream, made here (never through a link, never over a file) and claimed for this run."""
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC
        f = os.fdopen(os.open(self.stream, flags, 0o644), "wb")
        try:
            fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            f.write(self._header)
            f.flush()
            os.fsync(f.fileno())
        except BaseException:
            f.close()
            self.stream.unlink(missing_ok=True)
            raise
        return f

    # ------------------------------------------------------------------------------------------ the tick

    def __call__(self, record) -> None:
        """The loop's observer: one row per tick, a flat tuple in COLUMNS order; the writer thread turns rows
        into numbers (in the tick, the numpy row assignment cost twice as much as the tuple)."""
        fault = 1 + FAULT_KINDS.index(record.faults[-1].kind) if record.faults else 0
        state, command = record.state, record.command
        imu = state.imu
        self._ring[self._written % self.capacity] = (
            record.t, *state.q.tolist(), *command.q.tolist(), command.enabled, record.phase,
            self._mode_index[record.mode], self._gait_index.get(record.gait, -1),
            *imu.quaternion.tolist(), *imu.gyro.tolist(), *imu.accel.tolist(),
            fault, record.compute_s * 1e6,
            record.turn_command_deg_s, record.yaw_rate_deg_s, record.heading_error_deg, record.turn_u,
            *(UNKNOWN_POSE if self.ground_truth is None else self._pose()),
        )  # fmt: skip
        self._written += 1
        pending = self._written - self._collected
        if fault or pending >= self._half:
            if not self._flush_now.is_set():  # set() takes a lock: once per wake-up is enough
                self._flush_now.set()  # a fault's rows reach the disk now; a filling ring is emptied early
            if pending >= self.capacity - 1 and not record.realtime:
                self._append()  # lockstep outruns the writer: wait for it (a real-time loop never waits)

    def _pose(self) -> tuple[float, float, float]:
        truth = self.ground_truth()
        return float(truth.position[0]), float(truth.position[1]), truth.yaw

    # ------------------------------------------------------------------------------------------ writer

    def _append(self) -> None:
        """Append the rows written since the last visit to the stream, and fsync it."""
        with self._lock:
            written, start = self._written, self._collected
            if written - start > self.capacity:  # the loop lapped us: the oldest rows are gone
                self.lapped += written - start - self.capacity
                start = written - self.capacity
            if written == start:
                return
            a, b = start % self.capacity, written % self.capacity  # one copy (the loop goes on writing the ring)
            rows = np.array(self._ring[a:b] if a < b else self._ring[a:] + self._ring[:b], dtype=float)
            self._collected = written
            if self._failed:
                self.dropped += len(rows)
                return
            try:
                if self._stream_bytes + rows.nbytes > self.max_bytes // 2:
                    self._rotate()
                self._file.write(rows.data)
                self._file.flush()
                os.fsync(self._file.fileno())
                self._stream_bytes += rows.nbytes
            except OSError as exc:
                self._failed = True
                self.dropped += len(rows)
                log.error("telemetry stopped: cannot write %s: %s", self.stream, exc.strerror or exc)

    def _rotate(self) -> None:
        old = self._file
        os.replace(self.stream, self.older)  # the older half; the claim moves to the new stream below
        self._file = self._open_stream()
        old.close()
        self._stream_bytes = len(self._header)

    def _writer(self) -> None:
        while not self._stop.is_set():
            self._flush_now.wait(self._flush_s)
            self._flush_now.clear()
            self._append()

    def flush(self) -> None:
        """Everything recorded so far onto the disk (the stream); safe from any thread."""
        self._append()

    def close(self) -> Path | None:
        """End of the run: the stream becomes the ``.npz`` if anything was recorded; returns its path, or None.
        Never raises for the disk: a stream that cannot be converted (a full disk) stays, readable, and is
        named in one log line (the rows so far are kept)."""
        self._stop.set()
        self._flush_now.set()
        self._thread.join(timeout=5.0)
        self._append()
        with self._lock:
            with contextlib.suppress(OSError):  # a full disk's last flush: the rows already written stand
                self._file.close()
            if self._written == 0:  # nothing to keep: the previous file, if any, stays as it was
                self.stream.unlink(missing_ok=True)
                self.older.unlink(missing_ok=True)
                return None
            try:
                data = read_telemetry(self.stream)
                data["lapped"] = np.array(self.lapped)
                data["dropped"] = np.array(self.dropped)
                _save_npz(self.path, data)
            except OSError as exc:
                log.error("telemetry kept as %s: it could not become %s (%s)", self.stream, self.path,
                          exc.strerror or exc)  # fmt: skip
                return None
            self.stream.unlink(missing_ok=True)
            self.older.unlink(missing_ok=True)
        return self.path


def _save_npz(path: Path, data: dict[str, np.ndarray]) -> None:
    with replaced_atomically(path) as f:
        np.savez_compressed(f, **data)


# ---------------------------------------------------------------------------------------------- reading


def is_stream(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            return f.read(len(MAGIC)) == MAGIC
    except OSError:
        return False


def _read_stream(path: Path) -> tuple[dict, np.ndarray]:
    raw = path.read_bytes()
    if not raw.startswith(MAGIC) or len(raw) < len(MAGIC) + 4:
        raise InputError(f"{path}: not a stoch-pi telemetry stream")
    (n,) = struct.unpack_from("<I", raw, len(MAGIC))
    body = len(MAGIC) + 4 + n
    try:
        meta = json.loads(raw[len(MAGIC) + 4 : body])
        width = sum(meta["columns"].values())
    except (ValueError, KeyError, TypeError, AttributeError):
        raise InputError(f"{path}: the telemetry stream's header is damaged") from None
    rows = (len(raw) - body) // (8 * width)  # a torn last row (killed mid-write) is left out
    return meta, np.frombuffer(raw, dtype="<f8", count=rows * width, offset=body).reshape(rows, width)


def read_telemetry(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """A run's telemetry as arrays, from the ``.npz`` or from a stream (``.partial``, after a kill)."""
    path = Path(path)
    if not is_stream(path):
        try:
            with np.load(path, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}
        except (OSError, ValueError, EOFError) as exc:
            raise InputError(f"{path}: not a readable telemetry file: {exc}") from None
    meta, rows = _read_stream(path)
    older = path.with_name(path.name + ".1")
    if older.exists() and is_stream(older):
        meta_old, rows_old = _read_stream(older)
        if meta_old["columns"] == meta["columns"]:
            rows = np.concatenate([rows_old, rows])
    data: dict[str, np.ndarray] = {}
    i = 0
    for name, n in meta["columns"].items():
        block = rows[:, i : i + n]
        data[name] = block[:, 0] if n == 1 else block.copy()
        if name in INT_KEYS:
            data[name] = data[name].astype(np.int16)
        i += n
    for key in ("joints", "gaits", "modes", "fault_kinds"):
        data[key] = np.array(meta[key])
    data["notes"] = np.array(json.dumps(meta.get("notes", {})))
    return data
