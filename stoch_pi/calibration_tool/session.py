"""The interactive calibration session: one joint at a time, keys to jog, a drawing of the pose to set.

While calibrating nothing else runs: no gait, no tilt safety, every other servo limp. The jogged servo moves
toward the pulse the keys ask for at ``SLEW_US_PER_S`` at most; ``l`` cuts all outputs at once.

Per joint: (1) jog it to the ZERO pose and press Enter; (2a) jog it to the REFERENCE angle and press Enter, or
(2b, ``--auto``, with encoders) press Enter to let the tool sweep it +-SWEEP_US and fit the encoder, then say
which way it moved. The state machine is separate from curses (``handle_key``/``tick``/``lines``), so the
same code runs on a terminal and in tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from stoch_pi import robot
from stoch_pi.calibration import Calibration, JointCalibration
from stoch_pi.calibration_tool.fit import fit_sweep, from_sweep, from_two_poses
from stoch_pi.errors import InputError

SLEW_US_PER_S = 400.0
FINE_US, COARSE_US = 5.0, 50.0
SWEEP_US = 120.0
SWEEP_POINTS = 9
SETTLE_S = 0.4
REFERENCE_DEG = {"hip": 30.0, "knee": 40.0}

DRAWING_ZERO = [
    "   hip (o)        ZERO pose: the foot straight below the hip,",
    "        \\         the hip-foot line vertical, 19.5 cm long",
    "         (o) knee (the knee bent forward ~71 deg between thigh and shank)",
    "        /",
    "       *  foot",
]
DRAWING_REF = {
    "hip": ["   hip (o)        REFERENCE: from the zero pose, swing the whole leg",
            "        \\         30 deg FORWARD (foot ahead of the hip), knee as at zero",
            "          \\", "           (o)", "              *  foot (30 deg forward)"],
    "knee": ["   hip (o)        REFERENCE: hip as at zero, bend the knee",
             "        \\         40 deg MORE than at zero (the foot comes up)",
             "         (o)", "          \\", "            * foot (higher)"],
}  # fmt: skip


@dataclass
class JointResult:
    calibration: JointCalibration
    residual_counts: float | None = None


@dataclass
class Session:
    backend: object  # HardwareBackend or EmulatedBackend (write_pulses, read_encoder_counts)
    auto: bool = False
    min_us: float = 700.0
    max_us: float = 2300.0
    start_us: np.ndarray = field(default_factory=lambda: np.full(robot.N_JOINTS, 1500.0))
    channels: np.ndarray = field(default_factory=lambda: np.arange(robot.N_JOINTS))
    joint: int = 0
    step: str = "zero"  # zero, reference, sweeping, direction, done
    target: np.ndarray | None = None
    pulse: np.ndarray | None = None
    limp: bool = True
    message: str = ""
    results: dict[str, JointResult] = field(default_factory=dict)
    quit: bool = False
    clock_s: float = 0.0  # the rig's time the session has run (an emulated robot's own, not the wall's)

    def __post_init__(self) -> None:
        self.pulse = np.clip(np.array(self.start_us, dtype=float), self.min_us, self.max_us)
        self.target = self.pulse.copy()
        self._zero: tuple[float, int] | None = None
        self._sweep: list[tuple[float, int]] = []
        self._sweep_plan: list[float] = []
        self._settle = 0.0
        self._fit = None
        self.counts, self.valid = self.backend.read_encoder_counts()

    @property
    def name(self) -> str:
        return robot.JOINTS[self.joint]

    @property
    def kind(self) -> str:
        return self.name.split("_")[1]

    # ------------------------------------------------------------------------------------------ keys

    def handle_key(self, key: str) -> None:
        if key == "q":
            self.quit = True
        elif key == "l":
            self.limp = True
            self.message = "outputs off (limp). Jog to power this joint again."
        elif self.step in ("zero", "reference") and key in ("a", "d", "A", "D"):
            delta = {"a": -FINE_US, "d": FINE_US, "A": -COARSE_US, "D": COARSE_US}[key]
            self.target[self.joint] = float(np.clip(self.target[self.joint] + delta, self.min_us, self.max_us))
            self.limp = False
        elif key == "\n" and self.step == "zero":
            self._record_zero()
        elif key == "\n" and self.step == "reference":
            self._record_reference()
        elif self.step == "direction" and key in ("y", "n"):
            self._finish_sweep(servo_positive=key == "y")

    def _record_zero(self) -> None:
        if self.limp:
            self.message = "jog the joint first: it is limp"
            return
        self._zero = (float(self.pulse[self.joint]), int(self.counts[self.joint]))
        if self.auto:
            p0 = self._zero[0]
            self._sweep_plan = list(
                np.clip(np.linspace(p0 - SWEEP_US, p0 + SWEEP_US, SWEEP_POINTS), self.min_us, self.max_us)
            )
            self._sweep_plan.append(p0)
            self._sweep = []
            self.step = "sweeping"
            self.message = "sweeping..."
        else:
            self.step = "reference"
            self.message = f"zero recorded at {self._zero[0]:.0f} us"

    def _record_reference(self) -> None:
        p0, c0 = self._zero
        angle = math.radians(REFERENCE_DEG[self.kind])
        try:
            j = self.joint
            ch, p1, c1 = int(self.channels[j]), float(self.pulse[j]), int(self.counts[j])
            cal = from_two_poses(ch, p0, c0, p1, c1, angle, self.min_us, self.max_us, self.name)
        except InputError as exc:
            self.message = f"refused: {exc}. Set the reference pose again."
            return
        self._done(JointResult(cal))

    def _finish_sweep(self, servo_positive: bool) -> None:
        p0, c0 = self._zero
        cal = from_sweep(int(self.channels[self.joint]), p0, c0, self._fit, servo_positive, self.min_us, self.max_us)
        self._done(JointResult(cal, self._fit.residual_counts))

    def _done(self, result: JointResult) -> None:
        self.results[self.name] = result
        c = result.calibration
        self.message = (
            f"{self.name}: zero {c.zero_us:.1f} us, {c.us_per_rad:+.1f} us/rad, "
            f"encoder {c.encoder_zero_count} x{c.encoder_direction:+d}"
        )
        self.limp = True
        if self.joint + 1 < robot.N_JOINTS:
            self.joint += 1
            self.step = "zero"
        else:
            self.step = "done"

    # ------------------------------------------------------------------------------------------ time

    def tick(self, dt: float) -> None:
        """Slew the jogged servo toward its target, run the sweep, write the pulses, read the encoders."""
        self.clock_s += dt
        if self.step == "sweeping":
            self._sweep_tick(dt)
        step = SLEW_US_PER_S * dt
        j = self.joint
        self.pulse[j] += float(np.clip(self.target[j] - self.pulse[j], -step, step))
        enabled = np.zeros(robot.N_JOINTS, dtype=bool)
        enabled[j] = not self.limp and self.step != "done"
        self.backend.write_pulses(self.pulse, enabled)
        self.counts, self.valid = self.backend.read_encoder_counts()

    def _sweep_tick(self, dt: float) -> None:
        j = self.joint
        if self.target[j] != self.pulse[j]:
            return  # still slewing to the next point
        self._settle += dt
        if self._settle < SETTLE_S:
            return
        self._settle = 0.0
        if self._sweep_plan and abs(self.target[j] - self._sweep_plan[0]) < 1e-9:
            self._sweep.append((float(self.pulse[j]), int(self.counts[j])))
            self._sweep_plan.pop(0)
        if self._sweep_plan:
            self.target[j] = self._sweep_plan[0]
            return
        pulses, counts = zip(*self._sweep[:-1], strict=True)  # the last point is the return to zero
        self._fit = fit_sweep(np.array(pulses), np.array(counts))
        try:
            self._fit.check(self.name)
        except InputError as exc:
            self.message = f"refused: {exc}. Press Enter to sweep again."
            self.step = "zero"
            return
        what = "swing FORWARD (foot ahead)" if self.kind == "hip" else "BEND more (foot up)"
        self.step = "direction"
        self.message = (
            f"fit residual {self._fit.residual_counts:.2f} counts. A longer pulse: did the {self.kind} {what}? y/n"
        )

    # ---------------------------------------------------------------------------------------- screen

    def lines(self) -> list[str]:
        out = [f"stoch-pi calibrate  joint {self.joint + 1}/{robot.N_JOINTS}: {self.name}  (l: limp, q: quit)", ""]
        if self.step == "done":
            out.append("all joints done: press q to write the file")
        elif self.step in ("zero", "sweeping"):
            out += DRAWING_ZERO
        elif self.step == "reference":
            out += DRAWING_REF[self.kind]
        out.append("")
        if self.step in ("zero", "reference"):
            out.append("keys: a/d fine -/+5 us   A/D coarse -/+50 us   Enter: record this pose")
        j = self.joint
        enc = f"encoder {self.counts[j]}" + ("" if self.valid[j] else " (INVALID)")
        out.append(
            f"pulse {self.pulse[j]:7.1f} us  target {self.target[j]:7.1f} us  {enc}  {'LIMP' if self.limp else 'on'}"
        )
        eyes = getattr(self.backend, "eyes_deg", None)
        if eyes is not None:
            # stamped with the robot's time: a look at a screen a busy machine has not redrawn is seen as old
            out.append(f"eyes (emulated robot at {self.clock_s:.2f} s, what you would see): {eyes()[j]:+7.2f} deg")
        out.append(self.message)
        return out

    # ---------------------------------------------------------------------------------------- result

    def calibration(self, frequency_hz: float, reference_clock_hz: float) -> Calibration:
        missing = [j for j in robot.JOINTS if j not in self.results]
        if missing:
            raise InputError(f"calibration not finished: {', '.join(missing)} still to do; nothing written")
        return Calibration({j: r.calibration for j, r in self.results.items()}, frequency_hz, reference_clock_hz)

    def residuals(self) -> dict[str, float | None]:
        return {j: r.residual_counts for j, r in self.results.items()}
