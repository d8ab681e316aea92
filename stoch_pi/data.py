"""Where the shipped gait libraries and calibration files are: inside the wheel, or at the top of a checkout."""

from __future__ import annotations

from pathlib import Path

from stoch_pi.errors import InputError

_PACKAGE = Path(__file__).resolve().parent


def shipped_dir(kind: str) -> Path:
    """The folder of shipped files of one kind ("gaits" or "calibration")."""
    for candidate in (_PACKAGE / "_data" / kind, _PACKAGE.parent / kind):
        if candidate.is_dir():
            return candidate
    raise InputError(f"no shipped {kind} folder found (looked in {_PACKAGE / '_data'} and {_PACKAGE.parent})")


def default_gait_library() -> Path:
    return shipped_dir("gaits") / "stoch.yaml"


def emulated_calibration() -> Path:
    """The emulated robot's own calibration (a real robot needs its own: ``stoch-pi calibrate``)."""
    return shipped_dir("calibration") / "emulated.yaml"
