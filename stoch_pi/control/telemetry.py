"""Telemetry: every tick into a preallocated ring buffer; a writer thread moves it to disk as ``.npz``.

The tick only copies ~40 numbers into the ring (no allocation, no I/O, no lock). The writer thread wakes every
``flush_s`` and copies the rows written since its last visit into chunks; ``save()`` (on stop, on SIGTERM, on a
fault) writes every chunk so far atomically. The ring must not lap the writer between two visits: at 200 Hz
the default 2^15 rows give it 160 s.

File keys: ``t`` (s), ``q`` (measured joint angles, rad: what ``stoch-pi kmp extract`` reads, as the paper's
experimental kMPs), ``q_commanded``, ``enabled``, ``phase``, ``mode`` and ``gait`` (indices into ``modes`` and
``gaits``), ``imu_quaternion`` (w, x, y, z), ``imu_gyro``, ``imu_accel``, ``fault`` (0 none, else 1 + index into
``fault_kinds``), ``compute_us``, ``joints``.
"""

from __future__ import annotations

import os
import tempfile
import threading
from pathlib import Path

import numpy as np

from stoch_pi import robot
from stoch_pi.control.controller import Mode
from stoch_pi.control.safety import FAULT_KINDS

MODES = tuple(m.value for m in Mode)


COLUMNS: dict[str, int] = {  # name -> width, in row order
    "t": 1, "q": 8, "q_commanded": 8, "enabled": 1, "phase": 1, "mode": 1, "gait": 1,
    "imu_quaternion": 4, "imu_gyro": 3, "imu_accel": 3, "fault": 1, "compute_us": 1,
}  # fmt: skip


class Telemetry:
    def __init__(self, path: str | os.PathLike, gaits: list[str], capacity: int = 1 << 15, flush_s: float = 1.0):
        self.path = Path(path)
        self.gaits = list(gaits)
        self._gait_index = {g: i for i, g in enumerate(self.gaits)}
        self._mode_index = {m: i for i, m in enumerate(MODES)}
        width = sum(COLUMNS.values())
        self._ring = np.zeros((capacity, width))
        self._slices = {}
        i = 0
        for name, n in COLUMNS.items():
            self._slices[name] = slice(i, i + n)
            i += n
        self.capacity = capacity
        self._written = 0  # rows the loop has written (monotonic)
        self._collected = 0  # rows the writer has copied out
        self._chunks: list[np.ndarray] = []
        self._lock = threading.Lock()  # between the writer thread and save(), never taken by the tick
        self._stop = threading.Event()
        self.lapped = 0
        self._flush_s = flush_s
        self._thread = threading.Thread(target=self._writer, name="telemetry", daemon=True)
        self._thread.start()
        self._last_fault_count = 0

    def __call__(self, runtime, state, command) -> None:
        """The loop's observer: one row per tick."""
        row = self._ring[self._written % self.capacity]
        s = self._slices
        row[s["t"]] = runtime.t
        row[s["q"]] = state.q
        row[s["q_commanded"]] = command.q
        row[s["enabled"]] = command.enabled
        c = runtime.controller
        row[s["phase"]] = c.phase
        row[s["mode"]] = self._mode_index[c.mode.value]
        row[s["gait"]] = self._gait_index.get(c.gait, -1)
        row[s["imu_quaternion"]] = state.imu.quaternion
        row[s["imu_gyro"]] = state.imu.gyro
        row[s["imu_accel"]] = state.imu.accel
        safety = runtime.safety
        fault = 0
        if safety.fault_count != self._last_fault_count:
            self._last_fault_count = safety.fault_count
            fault = 1 + FAULT_KINDS.index(safety.faults[-1].kind)
        row[s["fault"]] = fault
        row[s["compute_us"]] = runtime.clock.stats.last_compute() * 1e6
        self._written += 1
        if fault:
            threading.Thread(target=self.save, name="telemetry-save", daemon=True).start()

    # ------------------------------------------------------------------------------------------ writer

    def _collect(self) -> None:
        with self._lock:
            written = self._written
            start = self._collected
            if written - start > self.capacity:  # the loop lapped us: the oldest rows are gone
                self.lapped += written - start - self.capacity
                start = written - self.capacity
            if written == start:
                return
            idx = np.arange(start, written) % self.capacity
            self._chunks.append(self._ring[idx].copy())
            self._collected = written

    def _writer(self) -> None:
        while not self._stop.wait(self._flush_s):
            self._collect()

    def save(self) -> Path:
        """Write everything recorded so far (atomically); safe from any thread, any number of times."""
        self._collect()
        with self._lock:
            data = np.concatenate(self._chunks) if self._chunks else np.zeros((0, self._ring.shape[1]))
            arrays = {name: data[:, sl].squeeze(axis=1) if sl.stop - sl.start == 1 else data[:, sl]
                      for name, sl in self._slices.items()}  # fmt: skip
            for key in ("enabled", "mode", "gait", "fault"):
                arrays[key] = arrays[key].astype(np.int16)
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".npz", dir=self.path.parent)
            os.close(fd)
            try:
                np.savez_compressed(
                    tmp, **arrays, joints=np.array(robot.JOINTS), gaits=np.array(self.gaits),
                    modes=np.array(MODES), fault_kinds=np.array(FAULT_KINDS), lapped=np.array(self.lapped),
                )  # fmt: skip
                os.chmod(tmp, 0o644)
                os.replace(tmp, self.path)
            except BaseException:
                Path(tmp).unlink(missing_ok=True)
                raise
        return self.path

    def close(self) -> Path:
        self._stop.set()
        self._thread.join(timeout=5.0)
        return self.save()
