"""``stoch-pi identify TELEMETRY... --out robot.yaml``: fit a robot profile to the identification routine's
telemetry, by replaying its commands on the simulated robot (the project's own servo and leg model, held on the
stand as the robot was) and matching the measured joints.

Per excited joint, over its span of the routine: stiffness ``kp`` and damping ``kd`` (the steps' ringing and the
chirp's gain and phase), no-load speed (the double steps, where the servo runs at its torque-speed line), offset
(where it settles: the reading minus the command, gravity's sag allowed for) and latency (the start's lag; the
simulated servo answers between two substeps' pulses, so it is a smooth parameter too) by least squares
(scipy), from the best of a coarse look over stiffness and latency. Uncertainties are one standard deviation
from the fit's curvature, with the residuals' correlation in time counted (a residual that wanders slowly is
fewer independent samples than rows).
A joint the telemetry did not excite keeps the model's values, with no uncertainty stated.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim_backend.backend import SimBackend
from sim_backend.servo import ServoModel
from stoch_pi import robot
from stoch_pi.errors import InputError
from stoch_pi.fileio import provenance
from stoch_pi.hal.base import Command
from stoch_pi.identify import Excitation
from stoch_pi.robot_profile import NOMINAL_KD, NOMINAL_KP, UNCERTAINTY_LIMITS, RobotProfile, save_profile

SETTLE_ROWS = 30  # rows kept either side of a joint's moves: the start's rest, the last step's settling
MAX_DELAY_SUBSTEPS = 25  # 50 ms at the simulator's 500 Hz
COARSE_KP = (8.0, 13.0, 21.0, 34.0, 55.0, 90.0)  # N·m/rad: the first look's stiffnesses
COARSE_DELAY_SUBSTEPS = 3  # the first look's latencies: every 6 ms
STARTS = 3  # short fits started from the first look's best
SOLVE_EVALUATIONS = 25  # least-squares iterations (each: 1 + 5 replays for the Jacobian)
AT_BOUND_STEP = np.array([0.1, 0.1, 0.1, math.radians(0.5), 1.0])  # log kp, log kd, log speed, offset, substeps
PAYLOAD_MAX_KG, PAYLOAD_STEP_KG, PAYLOAD_WINDOW_KG = 1.5, 0.05, 0.3  # the payloads replayed; the parabola's span
NEIGHBOUR_EVALUATIONS = 8  # a short fit: from the first look, or from the whole's fit (the steps, the chirp apart)


@dataclass
class Span:
    joint: int
    rows: slice
    split: int  # the first of its rows (from the span's start) in the chirp: before it, the steps


def spans(data: dict, source: str) -> list[Span]:
    """Each excited joint's rows: where its command leaves the stand pose while the robot stands and the others'
    hold it."""
    notes = _notes(data, source)
    mode, modes = data["mode"], list(data["modes"])
    standing = mode == modes.index("stand")
    c = data["q_commanded"]
    off = np.abs(c - np.median(c[standing], axis=0)) > 1e-9  # away from the stand pose (a soft start: all)
    out = []
    for name in notes["joints"]:
        j = robot.JOINTS.index(name)
        others = np.delete(off, j, axis=1).any(axis=1)
        moving = np.flatnonzero(standing & off[:, j] & ~others)
        if moving.size < 50:
            raise InputError(f"{source}: {name} hardly moved in the routine (a fault stopped it?)")
        first, last = max(int(moving[0]) - SETTLE_ROWS, 0), min(int(moving[-1]) + SETTLE_ROWS, len(c) - 1)
        if not standing[first : last + 1].all():
            raise InputError(f"{source}: the robot left stand during {name}'s moves (a fault stopped the routine)")
        rate = 1.0 / float(np.median(np.diff(data["t"])))
        split = int(moving[0]) + round(len(Excitation.STEPS) * notes["hold_s"] * rate) - first
        out.append(Span(j, slice(first, last + 1), split))
    return out


def _notes(data: dict, source: str) -> dict:
    notes = json.loads(str(data.get("notes", "{}")))
    if notes.get("routine") != "identify":
        raise InputError(f"{source}: not the identification routine's telemetry (stoch-pi identify --record)")
    return notes


def ground_rows(data: dict, source: str) -> tuple[slice, int]:
    """The ground part's rows, from the first (the robot as it lay, limp: four feet on the floor hold forces
    that depend on how they got there, so the replay goes through the soft start too) to the end of standing;
    and the first row judged: the first standing still at the stand pose (the soft start over)."""
    standing = np.flatnonzero(data["mode"] == list(data["modes"]).index("stand"))
    if standing.size < 200:
        raise InputError(f"{source}: the robot hardly stood in the ground part (a fault stopped the routine?)")
    c = data["q_commanded"]
    still = standing[np.all(np.abs(c[standing] - np.median(c[standing], axis=0)) < 1e-9, axis=1)]
    return slice(0, int(standing[-1]) + 1), int(still[0])


def fit_payload(data: dict, rows: tuple[slice, int], servos: RobotProfile) -> tuple[float, float, float]:
    """The payload (kg) whose robot, with the servos fitted on the stand, sags under the squat as the robot did:
    the least of a parabola fitted to the replay's cost over a grid of payloads; one sigma from its curvature
    (chi²'s) and from the cost's scatter about it. Also the fit's rms (deg)."""
    from sim_backend.backend import profile_options

    span, judged = rows
    c, q = data["q_commanded"][span], data["q"][span]
    enabled = data["enabled"][span].astype(bool)
    rate = 1.0 / float(np.median(np.diff(data["t"][span])))
    first = judged - span.start

    def residual(payload: float) -> np.ndarray:
        opts = profile_options(dataclasses.replace(servos, payload_kg=float(payload)))
        sim = SimBackend(rate_hz=rate, encoder_counts=None, initial_q=q[0], **opts)
        try:
            out = np.empty((len(c) - 1, robot.N_JOINTS))
            for k in range(len(c) - 1):
                sim.write(Command(q=c[k], enabled=bool(enabled[k])))
                out[k] = sim.true_joint_angles()
        finally:
            sim.close()
        return (out - q[1:])[first:].ravel()

    # the cost over payloads is rough (four feet's contacts come and go with it): a grid, and a parabola about
    # its least; the noise about the parabola moves its vertex too
    grid = np.arange(0.0, PAYLOAD_MAX_KG + 1e-9, PAYLOAD_STEP_KG)
    costs = np.array([float(np.sum(residual(p) ** 2)) for p in grid])
    least = float(grid[int(np.argmin(costs))])
    near = np.abs(grid - least) <= PAYLOAD_WINDOW_KG
    parabola = np.polyfit(grid[near], costs[near], 2)
    a, b = parabola[0], parabola[1]
    p = float(np.clip(-b / (2.0 * a), 0.0, PAYLOAD_MAX_KG)) if a > 0 else least
    r = residual(p)
    per_row = float(np.mean(r**2))
    inflate = len(r) / _effective_rows(r)
    if a <= 0:  # no parabola opening up about the best: known no better than the span it was fitted over
        return p, PAYLOAD_WINDOW_KG, math.degrees(math.sqrt(per_row))
    scatter = float(np.std(costs[near] - np.polyval(parabola, grid[near])))
    sd = math.hypot(math.sqrt(per_row * inflate / a), math.sqrt(scatter / a))
    return p, sd, math.degrees(math.sqrt(per_row))


class Replay:
    """One span's commands replayed on the simulated robot on its stand. The other joints hold with ``others``'
    servos (per joint: kp, kd, no_load, latency), or, when that is None, with the excited joint's own (a first
    look: the servos all alike; a soft servo that answers late shakes its neighbours)."""

    def __init__(self, data: dict, span: Span, others: dict | None = None):
        self.j, rows = span.joint, span.rows
        self.c = data["q_commanded"][rows]
        self.q = data["q"][rows]
        t = data["t"][rows]
        rate = 1.0 / float(np.median(np.diff(t)))
        self.sim = SimBackend(rate_hz=rate, on_stand=True, encoder_counts=None, initial_q=self.q[0])
        self.others_offset = np.mean(self.q[:SETTLE_ROWS] - self.c[:SETTLE_ROWS], axis=0)  # where the rest hold
        self.substep_s = self.sim.dt
        self.others = others
        steps = np.arange(len(self.c) - 1) < span.split - 1  # residual rows (one fewer than the span's)
        self.parts = (steps, ~steps)

    def run(self, kp: float, kd: float, no_load: float, offset: float, delay: float) -> np.ndarray:
        """The excited joint's simulated angle at each row after the first."""
        j, sim, o = self.j, self.sim, self.others
        alike = o is None
        kps, kds = [kp] * 8 if alike else list(o["kp"]), [kd] * 8 if alike else list(o["kd"])
        speeds = [no_load] * 8 if alike else list(o["no_load_speed"])
        latency = [delay * self.substep_s] * 8 if alike else list(o["latency"])
        kps[j], kds[j], speeds[j], latency[j] = kp, kd, no_load, delay * self.substep_s
        offsets = self.others_offset.copy()
        offsets[j] = offset
        sim.set_servos(ServoModel(kp=tuple(kps), kd=tuple(kds), no_load_speed=tuple(speeds)), latency, offsets)
        sim.reset_joints(self.q[0])
        out = np.empty(len(self.c) - 1)
        for k in range(len(self.c) - 1):
            sim.write(Command(q=self.c[k], enabled=True))
            out[k] = sim.true_joint_angles()[j]
        return out

    def residual(self, x: np.ndarray) -> np.ndarray:
        """x: log kp, log kd, log no-load speed, offset, latency in physics substeps."""
        kp, kd, no_load = np.exp(x[:3])
        return self.run(kp, kd, no_load, x[3], x[4]) - self.q[1:, self.j]

    def close(self) -> None:
        self.sim.close()


def _effective_rows(r: np.ndarray) -> float:
    """Independent samples in a residual correlated in time: n (1 - rho) / (1 + rho), rho its lag-1 autocorrelation."""
    r = r - r.mean()
    rho = float(np.dot(r[:-1], r[1:]) / max(np.dot(r, r), 1e-30))
    rho = min(max(rho, 0.0), 0.99)
    return len(r) * (1.0 - rho) / (1.0 + rho)


def fit_joint(replay: Replay, starts: tuple[dict, ...] = ()) -> dict:
    """The excited joint's servo: values and one-sigma uncertainties (kp, kd: N·m/rad, N·m·s/rad; no_load: rad/s;
    offset: rad; latency: s), and the replays before (the model's servo) and after the fit. ``starts``: servos
    to go on from (an earlier fit of the joint, the robot's typical servo); none: a coarse look first."""
    from scipy.optimize import least_squares

    x0 = np.array([math.log(NOMINAL_KP), math.log(NOMINAL_KD), math.log(robot.MAX_JOINT_SPEED_RAD_S),
                   float(np.median(replay.q[:, replay.j] - replay.c[:, replay.j])), 0.0])  # fmt: skip
    lo = np.array([math.log(1.0), math.log(1e-3), math.log(math.radians(30.0)), -math.radians(20.0), 0.0])
    hi = np.array([math.log(300.0), math.log(5.0), math.log(math.radians(2000.0)), math.radians(20.0),
                   MAX_DELAY_SUBSTEPS])  # fmt: skip

    def solve(x, rows=None, evaluations: int = SOLVE_EVALUATIONS):
        fun = replay.residual if rows is None else (lambda x: replay.residual(x)[rows])
        return least_squares(fun, np.clip(x, lo, hi), bounds=(lo, hi), max_nfev=evaluations, diff_step=1e-3,
                             x_scale=np.array([0.1, 0.1, 0.1, 0.002, 1.0]))  # fmt: skip

    if starts:  # a softer servo that answers later looks alike a stiffer one: the valley's other end, maybe
        xs = [np.array([math.log(f["kp"][0]), math.log(f["kd"][0]), math.log(f["no_load_speed"][0]),
                        f["offset"][0] if "offset" in f else x0[3], f["latency"][0] / replay.substep_s])
              for f in starts]  # fmt: skip
    else:
        # a coarse look over latency and stiffness (damping kept in proportion to the model's damping ratio),
        # the best few latencies kept (the look is coarse, and its valleys long)
        grid = [np.array([math.log(kp), x0[1] + 0.5 * (math.log(kp) - x0[0]), x0[2], x0[3], d])
                for d in range(0, MAX_DELAY_SUBSTEPS + 1, COARSE_DELAY_SUBSTEPS) for kp in COARSE_KP]  # fmt: skip
        ranked = sorted(grid, key=lambda x: float(np.sum(replay.residual(x) ** 2)))
        xs = [x for i, x in enumerate(ranked) if x[4] not in [y[4] for y in ranked[:i]]][:STARTS]
    # short fits from each start, the best of them in full
    best = solve(min((solve(x, evaluations=NEIGHBOUR_EVALUATIONS) for x in xs), key=lambda f: f.cost).x)
    r = best.fun
    per_row = 2.0 * best.cost / max(len(r) - best.x.size, 1)  # the residual's variance
    inflate = len(r) / _effective_rows(r)  # correlated rows count as fewer
    cov = np.linalg.pinv(best.jac.T @ best.jac) * per_row * inflate
    # what the curvature cannot see: a servo the model does not quite describe. The steps alone and the chirp
    # alone, each fitted from the whole's fit: their disagreement, as a second, systematic, part of the sigma
    steps, chirp = (solve(best.x, rows, evaluations=NEIGHBOUR_EVALUATIONS).x for rows in replay.parts)
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0) + (steps - chirp) ** 2 / 2.0)
    for i in np.flatnonzero(best.active_mask):  # at a bound (no latency): how far in chi² rises by one
        x = best.x.copy()
        x[i] -= best.active_mask[i] * AT_BOUND_STEP[i]
        rise = (float(np.sum(replay.residual(x) ** 2)) - 2.0 * best.cost) / (per_row * inflate)
        sd[i] = max(sd[i], AT_BOUND_STEP[i] / math.sqrt(max(rise, 1e-6)))
    kp, kd, no_load = np.exp(best.x[:3])
    offset, delay = float(best.x[3]), float(best.x[4])
    return {
        "kp": (kp, kp * sd[0]), "kd": (kd, kd * sd[1]), "no_load_speed": (no_load, no_load * sd[2]),
        "offset": (offset, float(sd[3])), "latency": (delay * replay.substep_s, float(sd[4]) * replay.substep_s),
        "before": replay.run(NOMINAL_KP, NOMINAL_KD, robot.MAX_JOINT_SPEED_RAD_S, x0[3], 0.0),
        "after": replay.run(kp, kd, no_load, offset, delay),
        "rms_deg": math.degrees(math.sqrt(2.0 * best.cost / len(r))),
    }  # fmt: skip


def fit_profile(paths: list[Path]) -> tuple[RobotProfile, list[dict]]:
    """The profile from the routine's telemetry. The stand part's (each joint from the last file that excited
    it): every joint fitted with the others' servos like its own, then again with the others' as first fitted,
    from its first fit and from the robot's typical servo (the joints' median). Then the ground part's, if
    given: the payload, with those servos."""
    from stoch_pi.control.telemetry import read_telemetry

    found, ground = {}, []  # joint -> (telemetry, span, source); (telemetry, rows, source)
    for path in paths:
        data = read_telemetry(path)
        if _notes(data, str(path)).get("part") == "ground":
            ground.append((data, ground_rows(data, str(path)), str(path)))
            continue
        for span in spans(data, str(path)):
            found[span.joint] = (data, span, str(path))
    if ground and not found:
        raise InputError("identify: the ground part's payload needs the stand part's servos: give both telemetries")
    fitted: dict[int, dict] = {}
    for others in (None, "first"):
        held = None if others is None else _servos(fitted)
        typical = None if others is None else {k: (float(np.median(v)),) for k, v in held.items()}
        for j, (data, span, source) in sorted(found.items()):
            if others is not None and _alike(fitted, j):
                continue  # the first fit's assumption held: its leg's other joint has a servo like its own
            replay = Replay(data, span, held)
            try:
                fitted[j] = {**fit_joint(replay, (fitted[j], typical) if typical else ()),
                             "t": data["t"][span.rows][1:], "measured": replay.q[1:, j], "source": source}  # fmt: skip
            finally:
                replay.close()
    servos = _servos(fitted)
    columns = {**servos, "offset": [float(fitted[j]["offset"][0]) if j in fitted else 0.0 for j in range(8)]}
    profile = RobotProfile(kp=tuple(columns["kp"]), kd=tuple(columns["kd"]),
                           no_load_speed=tuple(columns["no_load_speed"]), latency_s=tuple(columns["latency"]),
                           offset_rad=tuple(columns["offset"]), uncertainty=_uncertainty(fitted))  # fmt: skip
    if ground:
        data, rows, _ = ground[-1]
        payload, sd, rms = fit_payload(data, rows, profile)
        # the sag is weight over stiffness: the stiffness's own uncertainty carries into the payload's
        rel = float(np.median([f["kp"][1] / f["kp"][0] for f in fitted.values()]))
        stiffer = dataclasses.replace(profile, kp=tuple(k * (1.0 + rel) for k in profile.kp))
        sd = math.hypot(sd, fit_payload(data, rows, stiffer)[0] - payload)
        sd = min(sd, UNCERTAINTY_LIMITS["payload_kg"])
        profile = dataclasses.replace(profile, payload_kg=round(payload, 4),
                                      uncertainty={**profile.uncertainty, "payload_kg": round(sd, 4)})  # fmt: skip
        print(f"payload {payload:.3f} ±{sd:.2f} kg (the squat's replay: {rms:.3f} deg rms)")
    return profile, [dict(f, joint=robot.JOINTS[j]) for j, f in sorted(fitted.items())]


def _alike(fitted: dict[int, dict], j: int) -> bool:
    """Joint j's servo and its leg's other joint's (on the stand, with the body held, the only one that moves
    with it) alike, as fitted: within 5 % in stiffness, damping and no-load speed, and the same latency."""
    other = j ^ 1  # hip <-> knee of the same leg (robot.JOINTS order)
    if other not in fitted:
        return False
    a, b = fitted[j], fitted[other]
    same = all(abs(a[k][0] / b[k][0] - 1.0) <= 0.05 for k in ("kp", "kd", "no_load_speed"))
    return same and abs(a["latency"][0] - b["latency"][0]) < 1e-9


def _servos(fitted: dict[int, dict]) -> dict[str, list[float]]:
    """Each joint's servo as fitted; a joint not excited takes the fitted joints' median (or the model's)."""
    nominal = {"kp": NOMINAL_KP, "kd": NOMINAL_KD, "no_load_speed": robot.MAX_JOINT_SPEED_RAD_S, "latency": 0.0}
    out = {}
    for key, model in nominal.items():
        typical = float(np.median([f[key][0] for f in fitted.values()])) if fitted else model
        out[key] = [float(fitted[j][key][0]) if j in fitted else typical for j in range(robot.N_JOINTS)]
    return out


UNITS = {"kp": 1.0, "kd": 1.0, "no_load_speed": 180.0 / math.pi, "latency": 1e3, "offset": 180.0 / math.pi}
PROFILE_FIELD = {"kp": "kp", "kd": "kd", "no_load_speed": "no_load_speed_deg_s", "latency": "latency_ms",
                 "offset": "offset_deg"}  # fmt: skip


def _uncertainty(fitted: dict[int, dict]) -> dict[str, float]:
    """The profile's uncertainty of each field: the largest joint's one sigma (a profile states one per field)."""
    if not fitted:
        return {}
    widest = {PROFILE_FIELD[k]: float(max(f[k][1] for f in fitted.values())) * UNITS[k] for k in UNITS}
    return {k: round(min(v, UNCERTAINTY_LIMITS[k]), 6) for k, v in widest.items()}


def joint_table(fits: list[dict]) -> list[str]:
    head = f"{'joint':8} {'kp N·m/rad':>16} {'kd N·m·s/rad':>18} {'no-load deg/s':>16} {'latency ms':>13} " \
           f"{'offset deg':>14} {'rms deg':>8}"  # fmt: skip
    lines = [head]
    for f in fits:
        cells = [f"{f[k][0] * UNITS[k]:.4g} ±{f[k][1] * UNITS[k]:.2g}" for k in UNITS]
        lines.append(f"{f['joint']:8} {cells[0]:>16} {cells[1]:>18} {cells[2]:>16} {cells[3]:>13} {cells[4]:>14} "
                     f"{f['rms_deg']:8.3f}")  # fmt: skip
    return lines


def report(fits: list[dict], out: Path) -> Path:
    """Measured vs re-simulated traces of each joint, with the model's servo and with the fitted one."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(len(fits), 1, figsize=(11, 2.2 * len(fits)), squeeze=False)
    for ax, f in zip(axes[:, 0], fits, strict=True):
        t = f["t"] - f["t"][0]
        ax.plot(t, np.degrees(f["measured"]), color="k", lw=1.4, label="measured")
        ax.plot(t, np.degrees(f["before"]), color="tab:red", lw=0.9, label="re-simulated, the model's servo")
        ax.plot(t, np.degrees(f["after"]), color="tab:blue", lw=0.9, ls="--", label="re-simulated, fitted")
        ax.set_ylabel(f"{f['joint']} (deg)")
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time in the joint's span of the routine (s)")
    fig.suptitle("identification: each joint measured and re-simulated, before and after the fit")
    fig.tight_layout()
    path = out / "identify.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def fit_main(telemetry: list[Path], out: Path, report_dir: Path | None) -> int:
    """``stoch-pi identify TELEMETRY... --out PROFILE [--report DIR]`` (the runtime's command calls this)."""
    profile, fits = fit_profile(telemetry)
    if not fits:
        raise InputError("identify: no joint was excited in the telemetry given")
    args = [str(p) for p in telemetry] + ["--out", str(out)] + (["--report", str(report_dir)] if report_dir else [])
    profile = dataclasses.replace(profile, provenance=provenance(["stoch-pi", "identify", *args]))
    save_profile(profile, out)
    for line in joint_table(fits):
        print(line)
    if report_dir is not None:
        print(f"report: {report(fits, report_dir)}")
    print(f"wrote {out}")
    return 0
