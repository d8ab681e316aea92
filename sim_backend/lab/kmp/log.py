"""Joint-angle logs: ``.npz`` with ``t`` (T,) s and ``q`` (T, 8) rad (optional ``joints``), ``.csv``, or the
telemetry stream a killed run left (``run.npz.partial``). A run's telemetry has two sets of angles: ``measured``
(``q``, the encoders: the paper's experimental kMPs come from these) and ``commanded`` (``q_commanded``, what the
runtime sent); ``angles`` chooses, measured by default."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stoch_pi import robot
from stoch_pi.errors import InputError


@dataclass
class JointLog:
    t: np.ndarray  # (T,) seconds, strictly increasing
    q: np.ndarray  # (T, 8) radians, in robot.JOINTS order
    source: str


ANGLES = {"measured": "q", "commanded": "q_commanded"}


def load_log(path: str | os.PathLike, angles: str = "measured") -> JointLog:
    """Read and check a joint-angle log; every problem is one InputError naming the file."""
    path = Path(path)
    src = str(path)
    if path.is_dir():
        raise InputError(f"{src}: is a directory; give a log file (.npz, .csv, or a run's telemetry)")
    if not path.is_file():
        raise InputError(f"{src}: no such log file")
    from stoch_pi.control.telemetry import is_stream, read_telemetry

    key = ANGLES[angles]
    if is_stream(path):  # the telemetry stream of a run that was killed (run.npz.partial)
        data = read_telemetry(path)
        t, q, joints = data["t"], data[key], [str(j) for j in data["joints"]]
    elif path.suffix == ".npz":
        t, q, joints = _read_npz(path, key)
    elif path.suffix == ".csv":
        if angles != "measured":
            raise InputError(f"{src}: a CSV log has one set of angles; --angles {angles} reads a run's telemetry")
        t, q, joints = _read_csv(path)
    else:
        raise InputError(f"{src}: unknown log type {path.suffix!r}; expected .npz or .csv")
    return check_log(t, q, joints, src)


def _read_npz(path: Path, key: str = "q"):
    try:
        with np.load(path, allow_pickle=False) as z:
            if key != "q" and key not in z.files:
                raise InputError(f"{path}: has no {key} (commanded angles): --angles commanded reads a run's telemetry")
            missing = {"t", "q"} - set(z.files)
            if missing:
                raise InputError(f"{path}: missing array(s) {', '.join(sorted(missing))}; expected t and q")
            joints = [str(j) for j in z["joints"]] if "joints" in z.files else list(robot.JOINTS)
            return z["t"], z[key], joints
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: not a readable .npz file: {exc}") from None


def _read_csv(path: Path):
    try:
        with path.open(encoding="utf-8") as f:
            header = [h.strip() for h in f.readline().split(",")]
            data = np.loadtxt(f, delimiter=",", ndmin=2)
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not a readable CSV log: {exc}") from None
    if not header or header[0] != "t":
        raise InputError(f"{path}: the CSV header must start with 't', then the joint names")
    if data.shape[1] != len(header):
        raise InputError(f"{path}: {data.shape[1]} columns of data but {len(header)} in the header")
    return data[:, 0], data[:, 1:], header[1:]


def check_log(t, q, joints, src: str = "<log>") -> JointLog:
    """Validate shapes, joint names, finiteness and time order; reorder columns to robot.JOINTS."""
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if t.ndim != 1:
        raise InputError(f"{src}: t must be one-dimensional (T,), got shape {t.shape}")
    if q.ndim != 2 or q.shape[0] != t.shape[0]:
        raise InputError(f"{src}: q must have shape (T, 8) with T = len(t) = {t.shape[0]}, got {q.shape}")
    if sorted(joints) != sorted(robot.JOINTS) or q.shape[1] != robot.N_JOINTS:
        raise InputError(f"{src}: joints must be the 8 joints {', '.join(robot.JOINTS)}; got {', '.join(joints)}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
        raise InputError(f"{src}: the log contains NaN or infinite values")
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise InputError(f"{src}: t must be strictly increasing")
    order = [list(joints).index(j) for j in robot.JOINTS]
    return JointLog(t=t, q=q[:, order], source=src)


def save_log(path: str | os.PathLike, t: np.ndarray, q: np.ndarray, **extra: np.ndarray) -> Path:
    """Write a log in the same ``.npz`` form the pipeline (and the telemetry writer) use."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, t=np.asarray(t), q=np.asarray(q), joints=np.array(robot.JOINTS), **extra)
    return path
