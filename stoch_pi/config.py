"""The run configuration: defaults, then a YAML file (``--config``), then command-line flags.

    backend: hardware          # sim, emulated, hardware, null
    gait: trot
    mode: stand                # after the soft start: walk, stand, rest, or limp (default: stand on hardware,
                               # walk on the simulated backends)
    rate_hz: 100
    library: /etc/stoch-pi/gaits.yaml        # default: the shipped gaits/stoch.yaml
    calibration: /etc/stoch-pi/calibration.yaml
    output_enable_gpio: 17     # BCM GPIO wired to the PCA9685's /OE: the cut that works when I2C is dead
    telemetry: /var/lib/stoch-pi/telemetry.npz   # streamed as it runs (.partial), .npz at the end
    telemetry_max_mb: 64       # the stream keeps the run's last 64 MB (about 30 min at 100 Hz)
    listen: 127.0.0.1:7600     # the TCP console; another address needs token_file
    token_file: /etc/stoch-pi/token
    deadman_s: 2.0             # in walk, stop if no console command for this long (the default with listen;
                               # 0 turns it off)
    gamepad: auto              # a controller (evdev): auto, the first known one, or a device path
    gamepad_map: /etc/stoch-pi/gamepad.yaml  # its layout, overridden (stoch_pi/console/gamepad.py)
    web: 0.0.0.0:8080          # the phone page; another address than loopback needs token_file
    safety: {tilt_limit_deg: 40, tracking_limit_deg: 30, tracking_window_s: 0.5, stale_ticks: 5, overrun_limit: 10}
    controller: {blend_cycles: 1, soft_start_speed_deg_s: 60, heading_gain: 3.0, yaw_feedback_max_deg_s: 25}
                               # and hold_heading: true (walk straight on the IMU; false: open loop until a turn)
    speed: 1.0                 # initial frequency scale; turn: initial yaw rate, deg/s (+ = left)

Unknown keys and values of the wrong type are refused with the key and the expected form: a typo never
silently falls back to a default. The effective configuration is logged once at start.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from stoch_pi.control.controller import ControllerConfig
from stoch_pi.control.safety import SafetyConfig
from stoch_pi.errors import InputError, field_error
from stoch_pi.fileio import load_yaml
from stoch_pi.validate import known_keys, number, one_of, text


@dataclass
class RunOptions:
    backend: str = "sim"
    gait: str = "trot"
    mode: str | None = None  # None: start_mode() chooses by backend
    seconds: float | None = None
    realtime: bool = False
    gui: bool = False
    rate_hz: float = 100.0
    library: Path | None = None
    calibration: Path | None = None
    seed: int = 0
    record: Path | None = None
    telemetry: Path | None = None
    listen: str | None = None
    token_file: Path | None = None
    deadman_s: float | None = None
    telemetry_max_mb: int = 64
    output_enable_gpio: int | None = None
    keyboard: bool = False
    gamepad: str | None = None  # "auto" (the first known controller) or an evdev device path
    gamepad_map: Path | None = None  # a YAML mapping that overrides the controller's layout
    web: str | None = None  # HOST:PORT of the phone page
    speed: float | None = None  # initial frequency scale
    turn: float | None = None  # initial yaw-rate command, deg/s
    course: str | None = None  # e.g. square:2 (stoch_pi.course)
    robot: Path | None = None  # a robot profile the simulated robot is made to be (sim, emulated)
    on_stand: bool = False  # the simulated robot held up, legs free (sim, emulated): the identification routine's
    telemetry_notes: dict | None = None  # what the run is for, in the telemetry's header
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)

    def start_mode(self) -> str:
        """A real robot does not walk the moment it starts: it stands until told; a simulated one walks."""
        return self.mode or ("stand" if self.backend == "hardware" else "walk")

    def console_deadman_s(self) -> float | None:
        """A listening console has a deadman unless it is turned off explicitly (``deadman_s: 0``): a console
        that quit (Ctrl-C, a dropped link) must not leave the robot walking."""
        if self.deadman_s is None:
            return DEFAULT_DEADMAN_S
        return self.deadman_s or None

    def summary(self) -> dict[str, Any]:
        return {k: (str(v) if isinstance(v, Path) else v) for k, v in dataclasses.asdict(self).items()}


MODES = ("walk", "stand", "rest", "limp")
DEFAULT_DEADMAN_S = 2.0

# Every number a run takes, from the file or a flag: (lo, hi, integer). One table, so both are checked alike.
# The rate: what the gaits (sampled at 100 Hz), the limiter (a step of max_speed / rate) and the servos' 100 Hz
# pulses are made for; at 2 Hz each tick stepped 33 deg and the robot fell with no fault.
RANGES: dict[str, tuple[float, float, bool]] = {
    "rate_hz": (50.0, 250.0, False), "seconds": (1e-3, 1e7, False), "deadman_s": (0.0, 3600.0, False),
    "telemetry_max_mb": (1, 4096, True), "output_enable_gpio": (0, 27, True),
    "seed": (0, 2**32 - 1, True), "calibrate.pace": (0.1, 20.0, False),
    "safety.tilt_limit_deg": (5.0, 80.0, False), "safety.tracking_limit_deg": (2.0, 90.0, False),
    "safety.tracking_window_s": (0.02, 5.0, False), "safety.stale_ticks": (1, 100, True),
    "safety.overrun_limit": (1, 100, True), "safety.frozen_travel_deg": (2.0, 45.0, False),
    "safety.start_tracking_deg": (2.0, 45.0, False), "safety.offset_limit_deg": (2.0, 45.0, False),
    "controller.blend_cycles": (0.1, 10.0, False), "controller.soft_start_speed_deg_s": (5.0, 200.0, False),
    "controller.speed_rate": (0.01, 5.0, False), "controller.heading_gain": (0.0, 10.0, False),
    "controller.yaw_feedback_max_deg_s": (0.0, 60.0, False), "controller.heading_error_max_deg": (1.0, 90.0, False),
    "speed": (0.3, 1.5, False), "turn": (-360.0, 360.0, False),
}  # fmt: skip
_FILE_KEYS = {
    "backend": str, "gait": str, "mode": str, "rate_hz": float, "library": Path, "calibration": Path,
    "telemetry": Path, "listen": str, "token_file": Path, "deadman_s": float, "seed": int, "realtime": bool,
    "telemetry_max_mb": int, "output_enable_gpio": int, "speed": float, "turn": float, "seconds": float,
    "robot": Path, "gamepad": str, "gamepad_map": Path, "web": str,
}  # fmt: skip
_CONTROLLER_KEYS = {"blend_cycles": "blend_cycles", "soft_start_speed_deg_s": "soft_start_speed",
                    "speed_rate": "speed_rate"}  # fmt: skip
_STEERING_KEYS = {"heading_gain": "heading_gain", "yaw_feedback_max_deg_s": "feedback_max_deg_s",
                  "heading_error_max_deg": "error_max_deg", "hold_heading": "hold_heading"}  # fmt: skip
_BOOL_KEYS = {"controller.hold_heading"}


def checked(src: str, key: str, value: Any, kind: type = float) -> Any:
    """One value of the run configuration, checked against its type and, for numbers, RANGES."""
    if key in RANGES:
        lo, hi, integer = RANGES[key]
        return number(src, key, value, lo, hi, integer=integer)
    if kind is bool or key in _BOOL_KEYS:
        return one_of(src, key, value, (True, False))
    if key == "mode":
        return one_of(src, key, value, MODES)
    value = text(src, key, value)
    return Path(value) if kind is Path else value


def flag(key: str) -> Callable[[str], float]:
    """An argparse ``type=`` for a numeric flag: the same range as the file's key (NaN and inf refused)."""

    def parse(raw: str) -> float:
        try:
            value = int(raw) if RANGES[key][2] else float(raw)
        except ValueError:
            value = raw
        try:
            return checked("flag", key, value)
        except InputError as exc:
            raise argparse.ArgumentTypeError(str(exc).removeprefix(f"flag: {key}: ")) from None

    return parse


def _section(src: str, data: dict, name: str, known: list[str]) -> dict:
    raw = data.get(name) or {}
    if not isinstance(raw, dict):
        raise field_error(src, name, "expected a mapping")
    known_keys(src, name, raw, known)
    return {k: checked(src, f"{name}.{k}", v) for k, v in raw.items()}


def load_config(path: str | os.PathLike, base: RunOptions | None = None) -> RunOptions:
    src = str(path)
    data = load_yaml(path, "configuration")
    opts = dataclasses.replace(base or RunOptions())
    known_keys(src, "", data, [*_FILE_KEYS, "safety", "controller"])
    if "backend" in data and data["backend"] is None:  # YAML reads a bare null as nothing, not as a name
        raise field_error(src, "backend", "empty (YAML reads null and ~ as no value); for the null backend write "
                          "backend: 'null'")  # fmt: skip
    for key, kind in _FILE_KEYS.items():
        if key in data and data[key] is not None:
            setattr(opts, key, checked(src, key, data[key], kind))
    known = [f.name for f in dataclasses.fields(SafetyConfig) if f.name != "max_speed"]
    opts.safety = dataclasses.replace(opts.safety, **_section(src, data, "safety", known))
    ctrl = _section(src, data, "controller", [*_CONTROLLER_KEYS, *_STEERING_KEYS])
    values = {_CONTROLLER_KEYS[k]: math.radians(v) if k.endswith("_deg_s") else v
              for k, v in ctrl.items() if k in _CONTROLLER_KEYS}  # fmt: skip
    steering = {_STEERING_KEYS[k]: v for k, v in ctrl.items() if k in _STEERING_KEYS}
    opts.controller = dataclasses.replace(
        opts.controller, **values, steering=dataclasses.replace(opts.controller.steering, **steering)
    )
    return opts
