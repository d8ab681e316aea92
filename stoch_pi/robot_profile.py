"""A robot profile: the physical robot as the simulator models it, so that ``--robot PROFILE`` makes the simulated
robot *be* that robot (``sim_backend.backend.profile_options``). Robot data beside the calibration: the runtime
reads it too. File format ``stoch-robot/1`` (YAML)::

    format: stoch-robot/1
    servo:                        # every joint's, unless the joint gives its own
      kp: 30.0                    # N·m/rad: stiffness
      kd: 0.12                    # N·m·s/rad: damping
      no_load_speed_deg_s: 461    # the motor's torque-speed line reaches zero here
      latency_ms: 0               # a new pulse is answered this much later
    joints:                       # optional, per joint: any of the above, and
      LF_hip: {offset_deg: 1.5}   # where the servo goes minus where the calibration thinks it goes
    payload_kg: 0.0               # on the body
    foot_friction: 0.8            # lateral friction coefficient (the model's: 0.8)
    uncertainty: {kp: 3.0, ...}   # optional: one standard deviation of any servo field, payload_kg, foot_friction
    provenance: {...}

Loading validates every field against its range and names the file and the field of the first problem.
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from stoch_pi import robot
from stoch_pi.errors import field_error
from stoch_pi.fileio import dump_yaml, load_yaml, write_atomic
from stoch_pi.validate import known_keys, number

FORMAT = "stoch-robot/1"
# field -> (lo, hi): what a hobby servo on a Stoch-class leg can be; beyond these a file is a typo
SERVO_RANGES = {"kp": (1.0, 300.0), "kd": (0.0, 5.0), "no_load_speed_deg_s": (30.0, 2000.0),
                "latency_ms": (0.0, 100.0)}  # fmt: skip
JOINT_RANGES = {**SERVO_RANGES, "offset_deg": (-20.0, 20.0)}
BODY_RANGES = {"payload_kg": (0.0, 3.0), "foot_friction": (0.05, 3.0)}
# a standard deviation wider than its field's whole range says nothing more: the most a profile states
UNCERTAINTY_LIMITS = {k: hi - lo for k, (lo, hi) in {**JOINT_RANGES, **BODY_RANGES}.items()}
NOMINAL_KP, NOMINAL_KD = 30.0, 0.12  # the model's servo (sim_backend.servo.ServoModel's defaults)
NOMINAL_FOOT_FRICTION = 0.8  # the model's feet (sim_backend.model.StochSpec)
# The robots every shipped gait is measured on (stoch-pi bench-randomised draws them, within these): servo
# stiffness and damping as factors of the model's, foot friction as a factor, payload (kg) and offsets (rad).
# A robot outside them is one no gait was verified on.
MEASURED_FACTORS = {"kp": (0.6, 1.4), "kd": (0.6, 1.4), "foot_friction": (0.5, 1.0)}
MEASURED_PAYLOAD_KG = (0.0, 0.45)
MEASURED_OFFSET_RAD = math.radians(3.0)


@dataclass(frozen=True)
class RobotProfile:
    """Per joint (robot.JOINTS order) the servo and its offset; the payload and the feet."""

    kp: tuple[float, ...] = (NOMINAL_KP,) * robot.N_JOINTS
    kd: tuple[float, ...] = (NOMINAL_KD,) * robot.N_JOINTS
    no_load_speed: tuple[float, ...] = (robot.MAX_JOINT_SPEED_RAD_S,) * robot.N_JOINTS  # rad/s
    latency_s: tuple[float, ...] = (0.0,) * robot.N_JOINTS
    offset_rad: tuple[float, ...] = (0.0,) * robot.N_JOINTS
    payload_kg: float = 0.0
    foot_friction: float = NOMINAL_FOOT_FRICTION
    uncertainty: dict[str, float] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)
    source: str = "<nominal>"


def _servo_fields(src: str, where: str, raw: Any, allowed: dict) -> dict[str, float]:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise field_error(src, where, f"expected a mapping of {', '.join(allowed)}")
    known_keys(src, where, raw, allowed)
    return {k: number(src, f"{where}.{k}", v, *allowed[k]) for k, v in raw.items()}


def load_profile(path: str | os.PathLike) -> RobotProfile:
    src = str(path)
    data = load_yaml(path, "robot profile")
    known_keys(src, "", data, ("format", "servo", "joints", *BODY_RANGES, "uncertainty", "provenance"))
    if data.get("format") != FORMAT:
        raise field_error(src, "format", f"expected {FORMAT!r}, got {data.get('format')!r}")
    every = _servo_fields(src, "servo", data.get("servo"), SERVO_RANGES)
    joints_raw = data.get("joints") or {}
    if not isinstance(joints_raw, dict):
        raise field_error(src, "joints", "expected a mapping of joint name to its fields")
    known_keys(src, "joints", joints_raw, robot.JOINTS)
    per_joint = [{**every, **_servo_fields(src, f"joints.{j}", joints_raw.get(j), JOINT_RANGES)}
                 for j in robot.JOINTS]  # fmt: skip

    def column(key: str, default: float, scale: float = 1.0) -> tuple[float, ...]:
        return tuple(j[key] * scale if key in j else default for j in per_joint)

    body = {k: number(src, k, data[k], *BODY_RANGES[k]) for k in BODY_RANGES if k in data}
    uncertainty_raw = data.get("uncertainty") or {}
    if not isinstance(uncertainty_raw, dict):
        raise field_error(src, "uncertainty", "expected a mapping of field to its standard deviation")
    known_keys(src, "uncertainty", uncertainty_raw, tuple(UNCERTAINTY_LIMITS))
    uncertainty = {
        k: number(src, f"uncertainty.{k}", v, 0.0, UNCERTAINTY_LIMITS[k]) for k, v in uncertainty_raw.items()
    }
    provenance = data.get("provenance") if isinstance(data.get("provenance"), dict) else {}
    return RobotProfile(
        kp=column("kp", NOMINAL_KP),
        kd=column("kd", NOMINAL_KD),
        no_load_speed=column("no_load_speed_deg_s", robot.MAX_JOINT_SPEED_RAD_S, math.pi / 180.0),
        latency_s=column("latency_ms", 0.0, 1e-3),
        offset_rad=column("offset_deg", 0.0, math.pi / 180.0),
        payload_kg=body.get("payload_kg", 0.0),
        foot_friction=body.get("foot_friction", NOMINAL_FOOT_FRICTION),
        uncertainty=uncertainty,
        provenance=dict(provenance),
        source=src,
    )


def outside_measured(profile: RobotProfile) -> list[str]:
    """How the profile's robot lies outside the robots the shipped gaits were measured on (empty: inside)."""
    found = []
    for name, values, model in (("kp", profile.kp, NOMINAL_KP), ("kd", profile.kd, NOMINAL_KD),
                                ("foot_friction", (profile.foot_friction,), NOMINAL_FOOT_FRICTION)):  # fmt: skip
        lo, hi = MEASURED_FACTORS[name]
        bad = [v / model for v in values if not lo <= v / model <= hi]
        if bad:
            worst = max(bad, key=lambda f: abs(math.log(f)) if f > 0 else math.inf)
            found.append(f"{name} x{worst:.2f} of the model's (measured on x{lo:g}..{hi:g})")
    if any(s != robot.MAX_JOINT_SPEED_RAD_S for s in profile.no_load_speed):
        found.append(f"no-load speed {math.degrees(min(profile.no_load_speed)):.0f} deg/s (measured on the model's "
                     f"{math.degrees(robot.MAX_JOINT_SPEED_RAD_S):.0f})")  # fmt: skip
    if any(profile.latency_s):
        found.append(f"latency {max(profile.latency_s) * 1e3:.0f} ms (measured on none)")
    if not MEASURED_PAYLOAD_KG[0] <= profile.payload_kg <= MEASURED_PAYLOAD_KG[1]:
        found.append(
            f"payload {profile.payload_kg:g} kg (measured on {MEASURED_PAYLOAD_KG[0]:g}..{MEASURED_PAYLOAD_KG[1]:g})"
        )
    if max(map(abs, profile.offset_rad)) > MEASURED_OFFSET_RAD:
        found.append(f"an offset of {math.degrees(max(map(abs, profile.offset_rad))):.1f} deg (measured on "
                     f"+-{math.degrees(MEASURED_OFFSET_RAD):g})")  # fmt: skip
    return found


def save_profile(profile: RobotProfile, path: str | os.PathLike) -> Path:
    """Every joint's fields written out in full (a profile is read by people comparing robots)."""
    joints = {
        j: {"kp": profile.kp[i], "kd": profile.kd[i], "no_load_speed_deg_s": math.degrees(profile.no_load_speed[i]),
            "latency_ms": profile.latency_s[i] * 1e3, "offset_deg": math.degrees(profile.offset_rad[i])}
        for i, j in enumerate(robot.JOINTS)
    }  # fmt: skip
    data = {"format": FORMAT, "joints": joints, "payload_kg": profile.payload_kg,
            "foot_friction": profile.foot_friction, "uncertainty": profile.uncertainty,
            "provenance": profile.provenance}  # fmt: skip
    return write_atomic(path, dump_yaml(data), header=f"# stoch-pi robot profile ({FORMAT})\n")


def profile_digest(path: str | os.PathLike) -> str:
    """The profile file's SHA-256: what an adapted gait records, so that doctor knows the robot it was fitted to."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
