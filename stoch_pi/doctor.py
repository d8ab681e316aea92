"""``stoch-pi doctor``: the checks a robot owner runs before the first walk, each with a verdict and what to do.

Nothing moves: the PCA9685 is reset (every output off) and read, the IMU and the encoders are only read. The
same probes run on the ``hardware`` backend (the Pi's buses) and on the ``emulated`` one (the chip emulators),
so a fault injected into an emulated chip shows here as it would on the robot.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import math
import os
import platform
import shutil
import subprocess
import sys
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from stoch_pi import robot
from stoch_pi.errors import StochError

OK, WARN, FAIL = "ok", "warn", "FAIL"
UNIT = Path("/etc/systemd/system/stoch-pi.service")


@dataclass
class Check:
    name: str
    verdict: str
    detail: str
    advice: str = ""

    def line(self) -> str:
        advice = f"  -> {self.advice}" if self.advice and self.verdict != OK else ""
        return f"[{self.verdict:>4}] {self.name:<22} {self.detail}{advice}"


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def software(backend: str) -> list[Check]:
    py = platform.python_version()
    out = [Check("python", OK if sys.version_info >= (3, 11) else FAIL, py, "stoch-pi needs Python 3.11 or newer")]
    versions = ", ".join(f"{d} {_version(d)}" for d in ("stoch-pi", "numpy", "pyyaml"))
    out.append(Check("packages", OK, versions))
    missing = []
    for module in ("smbus2", "spidev", "adafruit_pca9685", "board", "busio"):
        try:
            importlib.import_module(module)
        except Exception:  # Blinka raises more than ImportError off a Pi: any failure means "absent"
            missing.append(module)
    verdict = OK if not missing else (FAIL if backend == "hardware" else WARN)
    out.append(
        Check(
            "pi extra",
            verdict,
            "present" if not missing else f"missing: {', '.join(missing)}",
            "pip install 'stoch-pi[pi]' (see the README's Raspberry Pi OS section)",
        )
    )
    return out


def devices() -> list[Check]:
    out = []
    for pattern, what, group in (("i2c-*", "I2C", "i2c"), ("spidev*", "SPI", "spi")):
        found = sorted(Path("/dev").glob(pattern))
        if not found:
            out.append(
                Check(
                    f"/dev/{pattern}",
                    FAIL,
                    f"no {what} device",
                    f"enable {what}: sudo raspi-config nonint do_{group} 0, then reboot",
                )
            )
            continue
        denied = [str(p) for p in found if not os.access(p, os.R_OK | os.W_OK)]
        out.append(
            Check(
                f"/dev/{pattern}",
                FAIL if denied else OK,
                ", ".join(map(str, found)),
                f"no access to {', '.join(denied)}: sudo usermod -aG {group} $USER, then log in again",
            )
        )
    return out


def chips(i2c, smbus, spi, calibration, ranges: bool = True, sleep=None) -> list[Check]:
    """The PCA9685, the IMU and the encoder chain on the given buses (the Pi's, or the emulators'). Without the
    robot's own calibration (``ranges`` False) the encoders' frames are checked, not their angles. ``sleep``: how
    to wait between two gyro samples (real time on the Pi; emulated chips need none)."""
    from stoch_pi.calibration import prescale_for
    from stoch_pi.hal.ems22a import EncoderChain

    out = []
    try:
        from adafruit_pca9685 import PCA9685

        pca = PCA9685(i2c, address=0x40, reference_clock_speed=int(calibration.reference_clock_hz))
        pca.frequency = calibration.frequency_hz
        got = int(pca.prescale_reg)
        want = prescale_for(calibration.frequency_hz, calibration.reference_clock_hz)
        out.append(
            Check(
                "PCA9685 at 0x40",
                OK if got == want else WARN,
                f"answers; PRE_SCALE {got} for {calibration.frequency_hz:g} Hz at "
                f"{calibration.reference_clock_hz / 1e6:.2f} MHz (expected {want})",
                "another driver rounds PRE_SCALE otherwise: the runtime follows the chip",
            )
        )
        pca.deinit()
    except (OSError, ValueError, ImportError) as exc:
        out.append(Check("PCA9685 at 0x40", FAIL, f"no answer: {exc}", "check its power, SDA/SCL and address"))
    try:
        who = smbus.read_byte_data(0x68, 0x75)
        out.append(
            Check(
                "MPU-9150 at 0x68",
                OK if who == 0x68 else FAIL,
                f"WHO_AM_I 0x{who:02x}",
                "an MPU-9150 says 0x68: another chip, or AD0 pulled high (0x69)",
            )
        )
        if who == 0x68:
            out.append(gyro_at_rest(smbus, sleep))
    except OSError as exc:
        out.append(Check("MPU-9150 at 0x68", FAIL, f"no answer: {exc}", "check its power, SDA/SCL and AD0"))
    try:
        counts, valid = EncoderChain(spi, devices=robot.N_JOINTS).read()
        angles = calibration.encoder_angles(counts)
        plausible = robot.plausible(angles) | (not ranges)
        bad = [
            f"{j} {'invalid frame' if not v else f'{math.degrees(a):+.0f} deg'}"
            for j, v, p, a in zip(robot.JOINTS, valid, plausible, angles, strict=True)
            if not (v and p)
        ]
        out.append(
            Check(
                "encoders (8 on SPI)",
                FAIL if bad else OK,
                "all frames valid, every angle inside its joint's range" if not bad else "; ".join(bad),
                "a frame error: the chain's wiring or a magnet; an impossible angle: the calibration's "
                "encoder_zero_count/direction (stoch-pi calibrate --auto)",
            )
        )
    except StochError as exc:
        out.append(Check("encoders (8 on SPI)", FAIL, str(exc), "check the SPI wiring and the chain's order"))
    return out


def gyro_at_rest(smbus, sleep=None) -> Check:
    """The gyro's zero-rate offset, measured as every start measures it (the robot still): a start that cannot
    measure it does not steer by the heading."""
    import time

    from stoch_pi.hal.hardware import measure_gyro_offset
    from stoch_pi.hal.mpu9150 import Mpu9150

    sleep = sleep or time.sleep
    offset, why = measure_gyro_offset(Mpu9150(smbus, sample_rate_hz=100.0, sleep=sleep), sleep, 100.0)
    if why:
        return Check("gyro at rest", WARN, f"offset not measured: {why}",
                     "keep the robot still (limp) for the first half second of a run: with the offset unmeasured, "
                     "walking does not hold its heading (open loop)")  # fmt: skip
    x, y, z = (math.degrees(v) for v in offset)
    return Check("gyro at rest", OK, f"still; offset {x:+.2f} {y:+.2f} {z:+.2f} deg/s (taken out at every start)")


def calibration_check(path: Path | None) -> tuple[list[Check], object | None]:
    from stoch_pi.calibration import load_calibration

    if path is None or not path.exists():
        where = "no file given" if path is None else f"{path} does not exist"
        return [
            Check("calibration", FAIL, where, "stoch-pi doctor --calibration FILE (make one: stoch-pi calibrate)")
        ], None
    try:
        cal = load_calibration(path)
    except StochError as exc:
        return [Check("calibration", FAIL, str(exc), "fix it, or make one: stoch-pi calibrate --out FILE")], None
    return [Check("calibration", OK, f"{path} passes --check (channels {cal.channels.tolist()})")], cal


def library_check(path: Path) -> Check:
    """A gait library given is a library checked (it is what the robot would walk)."""
    from stoch_pi.gait_file import load_library

    try:
        library = load_library(path)
    except StochError as exc:
        return Check("gait library", FAIL, str(exc), "fix or regenerate it (docs/building-the-library.md)")
    return Check("gait library", OK, f"{path}: {len(library.names())} gaits over {library.kmps.components} kMPs")


def robot_check(path: Path, library_path: Path | None = None) -> Check:
    """Whether the gaits were verified on a robot like the profile's: inside the robots they were measured on, or
    adapted to this very profile (``stoch-pi adapt``, which records the profile's digest)."""
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library
    from stoch_pi.robot_profile import load_profile, outside_measured, profile_digest

    try:
        outside = outside_measured(load_profile(path))
        library = load_library(library_path or default_gait_library())
    except StochError as exc:
        return Check("robot profile", FAIL, str(exc), "fix the file named")
    if not outside:
        return Check("robot profile", OK, f"{path}: inside the robots every shipped gait was measured on")
    digest = profile_digest(path)
    adapted = [g.name for g in library if g.provenance.get("adapted", {}).get("robot_sha256") == digest]
    rest = [n for n in library.names() if n not in adapted]
    far = f"{path}: {'; '.join(outside)}"
    if not rest:
        return Check("robot profile", OK, f"{far}; every gait of the library is adapted to it")
    which = "no gait" if not adapted else f"only {', '.join(adapted)} (adapted to it)"
    return Check("robot profile", WARN, f"{far}: {which} verified on this robot; unverified: {', '.join(rest)}",
                 f"adapt them to it: stoch-pi adapt --robot {path} --out my-gaits.yaml")  # fmt: skip


def _addresses() -> list[str]:
    """This machine's IPv4 addresses, as a phone on its network would reach it."""
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        out = subprocess.run(["hostname", "-I"], capture_output=True, text=True, timeout=5).stdout.split()
        return [a for a in out if "." in a] or ["127.0.0.1"]
    return ["127.0.0.1"]


def consoles(config_path: Path | None) -> list[Check]:
    """The gamepad connected now, and the phone page's address, as the service's configuration sets them."""
    from stoch_pi.config import RunOptions, load_config
    from stoch_pi.console.tcp import parse_listen

    options = RunOptions()
    if config_path is not None:
        try:
            options = load_config(config_path)
        except StochError as exc:
            return [Check("configuration", FAIL, str(exc), "fix it: every key is in stoch_pi/config.py")]
    return [gamepad_check(options), web_check(options, parse_listen)]


def gamepad_check(options) -> Check:
    wanted = WARN if options.gamepad else OK  # not asked for: only said
    try:
        from stoch_pi.console.gamepad import find_gamepads
    except ImportError:
        return Check("gamepad", wanted, "evdev not installed",
                     "pip install 'stoch-pi[gamepad]' (or apt install python3-evdev)")  # fmt: skip
    found = find_gamepads()
    if found:
        pads = "; ".join(f"{name} at {path} (layout {layout.name})" for path, name, layout in found)
        return Check("gamepad", OK, pads)
    unreadable = [str(p) for p in sorted(Path("/dev/input").glob("event*")) if not os.access(p, os.R_OK)]
    if unreadable:
        return Check("gamepad", wanted, f"cannot read {len(unreadable)} input devices ({unreadable[0]}...)",
                     "sudo usermod -aG input $USER, then log in again")  # fmt: skip
    return Check("gamepad", wanted, "no known controller connected",
                 "pair one with bluetoothctl (README: a gamepad), or plug it in")  # fmt: skip


def web_check(options, parse_listen) -> Check:
    if not options.web:
        return Check("phone page", OK, "off (web: HOST:PORT in the configuration, or run --web)")
    if importlib.util.find_spec("websockets") is None:
        return Check("phone page", FAIL, f"web: {options.web} but websockets is not installed",
                     "pip install 'stoch-pi[web]'")  # fmt: skip
    host, port = parse_listen(options.web, "web")
    hosts = _addresses() if host in ("0.0.0.0", "::") else [host]
    return Check("phone page", OK, " or ".join(f"http://{h}:{port}/" for h in hosts))


def service() -> list[Check]:
    if not UNIT.exists():
        return [Check("service unit", WARN, f"{UNIT} not installed", "stoch-pi install-service (see --dry-run)")]
    state = "unknown (no systemctl)"
    if shutil.which("systemctl"):
        proc = subprocess.run(["systemctl", "is-active", "stoch-pi"], capture_output=True, text=True, timeout=10)
        state = proc.stdout.strip() or proc.stderr.strip()
    return [Check("service unit", OK, f"{UNIT} installed; stoch-pi is {state}")]


def run_doctor(backend: str, calibration_path: Path | None, rig=None, robot_path: Path | None = None,
               config_path: Path | None = None, library_path: Path | None = None) -> list[Check]:  # fmt: skip
    """Every check, in order. ``rig``: an open emulated backend to probe instead of making one (tests)."""
    from stoch_pi.calibration import load_calibration
    from stoch_pi.data import shipped_dir

    checks = software(backend)
    cal_checks, cal = calibration_check(calibration_path)
    if backend == "hardware":
        checks += devices()
    checks += cal_checks
    probe = cal or load_calibration(shipped_dir("calibration") / "template.yaml")  # chips answer without one
    if rig is None and backend == "emulated":
        from stoch_pi.hal.registry import open_backend

        with open_backend("emulated", calibration=probe) as opened:
            checks += chips(opened.i2c, opened.smbus, opened.spi, probe, ranges=cal is not None, sleep=_no_wait)
    elif rig is not None:
        checks += chips(rig.i2c, rig.smbus, rig.spi, probe, ranges=cal is not None, sleep=_no_wait)
    elif not any(c.verdict == FAIL and c.name != "calibration" for c in checks):
        from stoch_pi.hal.hardware import pi_buses

        i2c, spi, smbus = pi_buses()
        try:
            checks += chips(i2c, smbus, spi, probe, ranges=cal is not None)
        finally:
            spi.close()
            smbus.close()
    if library_path is not None:
        checks.append(library_check(library_path))
    if robot_path is not None:
        checks.append(robot_check(robot_path, library_path))
    checks += consoles(config_path)
    checks += service()
    return checks


def _no_wait(seconds: float) -> None:
    """Emulated chips answer at once: nothing to wait for."""


def all_passed(checks: list[Check]) -> bool:
    return not any(c.verdict == FAIL for c in checks)
