"""The run configuration: defaults, then a YAML file (``--config``), then command-line flags.

    backend: hardware          # sim, emulated, hardware, null
    gait: trot
    mode: walk                 # what to do after the soft start: walk, stand, rest
    rate_hz: 100
    library: /etc/stoch-pi/gaits.yaml        # default: the shipped gaits/stoch.yaml
    calibration: /etc/stoch-pi/calibration.yaml
    telemetry: /var/lib/stoch-pi/telemetry.npz
    listen: 127.0.0.1:7600     # the TCP console; another address needs token_file
    token_file: /etc/stoch-pi/token
    deadman_s: 2.0             # in walk, stop if no console command for this long
    safety: {tilt_limit_deg: 40, tracking_limit_deg: 30, tracking_window_s: 0.5, stale_ticks: 5, overrun_limit: 10}
    controller: {blend_cycles: 1, soft_start_speed_deg_s: 60, turn_gain: 1.0, turn_slowdown: 0.5}

Unknown keys and values of the wrong type are refused with the key and the expected form: a typo never
silently falls back to a default. The effective configuration is logged once at start.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from stoch_pi.control.controller import ControllerConfig
from stoch_pi.control.safety import SafetyConfig
from stoch_pi.errors import field_error
from stoch_pi.fileio import load_yaml


@dataclass
class RunOptions:
    backend: str = "sim"
    gait: str = "trot"
    mode: str = "walk"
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
    keyboard: bool = False
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)

    def summary(self) -> dict[str, Any]:
        return {k: (str(v) if isinstance(v, Path) else v) for k, v in dataclasses.asdict(self).items()}


_FILE_KEYS = {
    "backend": str, "gait": str, "mode": str, "rate_hz": float, "library": Path, "calibration": Path,
    "telemetry": Path, "listen": str, "token_file": Path, "deadman_s": float, "seed": int, "realtime": bool,
}  # fmt: skip
_CONTROLLER_KEYS = {"blend_cycles": "blend_cycles", "soft_start_speed_deg_s": "soft_start_speed",
                    "turn_gain": "turn_gain", "turn_slowdown": "turn_slowdown", "speed_rate": "speed_rate"}  # fmt: skip


def _typed(src: str, where: str, value: Any, kind: type) -> Any:
    if kind is bool:
        if not isinstance(value, bool):
            raise field_error(src, where, f"expected true or false, got {value!r}")
        return value
    if kind in (int, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise field_error(src, where, f"expected a number, got {value!r}")
        if kind is int and not isinstance(value, int):
            raise field_error(src, where, f"expected an integer, got {value!r}")
        return kind(value)
    if not isinstance(value, str):
        raise field_error(src, where, f"expected a string, got {value!r}")
    return Path(value) if kind is Path else value


def _unknown(src: str, where: str, keys, known) -> None:
    extra = sorted(set(keys) - set(known))
    if extra:
        raise field_error(src, where or extra[0], f"unknown key(s) {', '.join(extra)}; known: {', '.join(known)}")


def load_config(path: str | os.PathLike, base: RunOptions | None = None) -> RunOptions:
    src = str(path)
    data = load_yaml(path, "configuration")
    opts = dataclasses.replace(base or RunOptions())
    _unknown(src, "", data, [*_FILE_KEYS, "safety", "controller"])
    for key, kind in _FILE_KEYS.items():
        if key in data and data[key] is not None:
            setattr(opts, key, _typed(src, key, data[key], kind))
    safety = data.get("safety") or {}
    if not isinstance(safety, dict):
        raise field_error(src, "safety", "expected a mapping")
    known = [f.name for f in dataclasses.fields(SafetyConfig) if f.name != "max_speed"]
    _unknown(src, "safety", safety, known)
    opts.safety = dataclasses.replace(
        opts.safety, **{k: _typed(src, f"safety.{k}", v, type(getattr(opts.safety, k))) for k, v in safety.items()}
    )
    ctrl = data.get("controller") or {}
    if not isinstance(ctrl, dict):
        raise field_error(src, "controller", "expected a mapping")
    _unknown(src, "controller", ctrl, list(_CONTROLLER_KEYS))
    values = {}
    for key, value in ctrl.items():
        number = _typed(src, f"controller.{key}", value, float)
        if number < 0 or (key.startswith("turn_") and number > 1):
            raise field_error(src, f"controller.{key}", f"must be >= 0 (turn_*: 0..1), got {value!r}")
        values[_CONTROLLER_KEYS[key]] = math.radians(number) if key.endswith("_deg_s") else number
    opts.controller = dataclasses.replace(opts.controller, **values)
    return opts
