"""``stoch-pi calibrate``: the terminal around the session, and ``--check``."""

from __future__ import annotations

import curses
import math
import sys
import time
from pathlib import Path

from stoch_pi import robot
from stoch_pi.calibration import Calibration, load_calibration, save_calibration
from stoch_pi.calibration_tool.session import Session
from stoch_pi.errors import InputError
from stoch_pi.fileio import invoked_command, provenance
from stoch_pi.robot_lock import lock_if_robot


def check_table(cal: Calibration) -> list[str]:
    lines = [f"{cal.source}: OK  (PWM {cal.frequency_hz:g} Hz, prescale {cal.prescale}, "
             f"tick {cal.tick_us:.3f} us, oscillator {cal.reference_clock_hz / 1e6:.3f} MHz)",
             f"{'joint':<9}{'ch':>3}{'zero us':>9}{'us/rad':>9}{'dir':>5}{'range us':>13}{'deg span':>13}"
             f"{'enc zero':>9}{'enc dir':>8}"]  # fmt: skip
    for name in robot.JOINTS:
        j = cal.joints[name]
        lo = math.degrees((j.min_us - j.zero_us) / j.us_per_rad)
        hi = math.degrees((j.max_us - j.zero_us) / j.us_per_rad)
        lo, hi = sorted((lo, hi))
        lines.append(
            f"{name:<9}{j.channel:>3}{j.zero_us:>9.1f}{j.us_per_rad:>9.1f}{'+' if j.us_per_rad > 0 else '-':>5}"
            f"{f'{j.min_us:.0f}-{j.max_us:.0f}':>13}{f'{lo:+.0f}..{hi:+.0f}':>13}{j.encoder_zero_count:>9}"
            f"{j.encoder_direction:>+8d}"
        )
    if not cal.provenance:  # valid, but no tool measured it: the template's round numbers are no robot's
        lines.append("note: no provenance: not made by stoch-pi calibrate (a template?); calibrate this robot "
                     "before it drives (stoch-pi calibrate --out FILE)")  # fmt: skip
    return lines


def open_rig(backend: str, start: Calibration, mounting: Path | None):
    """The backend by name, through the registry (so a missing extra is one clear line, not a traceback)."""
    from stoch_pi.hal.registry import open_backend

    if backend == "emulated":
        hidden = load_calibration(mounting) if mounting else None  # None: the emulated robot's own
        return open_backend("emulated", calibration=start, mounting=hidden, on_stand=True)
    if backend == "hardware":
        if mounting:
            raise InputError("--emulated-mounting only applies to --backend emulated")
        return open_backend("hardware", calibration=start)
    raise InputError(f"calibrate runs on the hardware or the emulated backend, not {backend!r}")


FRAME_S = 0.02  # the screen's refresh period


def _loop(stdscr, session: Session, pace: float) -> None:
    """The screen, refreshed ~50 times a second. A real rig's session moves in wall-clock time; a simulated one
    in its own control periods, ``pace`` simulated seconds per wall second, so its physics and the session's
    slew and settle times stay in step whatever the pace."""
    curses.curs_set(0)
    rig = session.backend
    last = time.monotonic()
    owed = 0.0
    while not session.quit:
        now = time.monotonic()
        dt = min(now - last, 0.1)
        last = now
        if rig.simulated_clock:  # at most 40 ms of stepping per refresh: a slow machine slows the pace, not the screen
            owed = min(owed + dt * pace, 0.04 * pace)
            while owed >= rig.period:
                session.tick(rig.period)
                owed -= rig.period
        else:
            session.tick(dt)
        stdscr.erase()
        for row, text in enumerate(session.lines()[: curses.LINES - 1]):
            stdscr.addstr(row, 0, text[: curses.COLS - 1])
        stdscr.refresh()
        # wait for a key only for what is left of the frame: the stepping's own time counts (a fixed wait
        # after it halved the pace of a simulated rig)
        stdscr.timeout(max(0, round((FRAME_S - (time.monotonic() - now)) * 1e3)))
        key = stdscr.getch()
        if key == -1:
            continue
        session.handle_key("\n" if key in (10, 13, curses.KEY_ENTER) else chr(key) if 0 <= key < 256 else "")


def calibrate(
    backend: str, out: Path, start_file: Path | None, auto: bool, mounting: Path | None, pace: float = 1.0
) -> list[str]:
    from stoch_pi.data import shipped_dir

    start = load_calibration(start_file or shipped_dir("calibration") / "template.yaml")
    if pace != 1.0 and backend != "emulated":
        raise InputError("--pace applies to --backend emulated only: a real robot moves in real time")
    with lock_if_robot(backend):  # a running service is not calibrated under: refused before a chip is touched
        if not (sys.stdin.isatty() and sys.stdout.isatty()):  # curses needs one; checked before a servo moves
            raise InputError("calibrate is interactive and needs a terminal (ssh -t, or run it in one); "
                             "to validate a file without one: stoch-pi calibrate --check FILE")  # fmt: skip
        rig = open_rig(backend, start, mounting)
        try:
            session = Session(
                rig,
                auto=auto,
                start_us=[start.joints[j].zero_us for j in robot.JOINTS],
                channels=start.channels,
            )
            curses.wrapper(_loop, session, pace)
        finally:
            rig.close()
    cal = session.calibration(start.frequency_hz, start.reference_clock_hz)  # raises if unfinished
    residuals = {j: round(r, 3) for j, r in session.residuals().items() if r is not None}
    mode = "encoder-assisted" if auto else "two poses"
    prov = provenance(invoked_command(), None, tool="stoch-pi calibrate", mode=mode, backend=backend,
                      fit_residual_counts=residuals or None)  # fmt: skip
    save_calibration(cal, out, prov)
    lines = check_table(load_calibration(out))
    if residuals:
        lines.append("encoder fit residual (counts RMS): " + ", ".join(f"{j} {r}" for j, r in residuals.items()))
    return lines
