"""How well identification recovers a robot: robots made to differ from the model, each identified by the
routine on the emulated backend (the real drivers) and the fit, compared with the truth.

    stoch-pi bench-identify --out docs/results       # the results page, identification.md, and its figure

The robots (seeded: robot k is the same robot in every run): the model; one for each way a robot can lie outside
the robots the gaits are measured on (servos half as stiff, servos at 0.7 of the no-load speed, 20 ms of latency,
offsets up to 5 deg, a 0.6 kg payload); then robots drawn with all of these at once (stiffness x0.5..1.4 with a
per-joint spread of 10 %, damping x0.6..1.4, no-load speed x0.7..1, latency 0..20 ms, offsets within 5 deg,
payload 0..0.6 kg). The truth of an offset is the servo's offset as the encoders read it. Pass marks: stiffness
and damping within 15 %, latency within 5 ms, offsets within 0.5 deg; and how many true values lie within one and
two of the stated standard deviations.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import multiprocessing as mp
import os
import tempfile
from pathlib import Path

import numpy as np
import yaml

from stoch_pi import robot
from stoch_pi.cli import Parser, output_dir
from stoch_pi.fileio import invoked_command, provenance
from stoch_pi.robot_profile import NOMINAL_KD, NOMINAL_KP, load_profile, save_profile

TOLERANCE = {"kp": ("rel", 0.15), "kd": ("rel", 0.15), "latency": ("abs", 0.005), "offset": ("abs", math.radians(0.5)),
             "payload": ("abs", 0.1)}  # fmt: skip
FIELDS = {"kp": "kp", "kd": "kd", "latency": "latency_s", "offset": "offset_rad", "no_load_speed": "no_load_speed",
          "payload": "payload_kg"}  # fmt: skip
SIGMA = {
    "kp": "kp",
    "kd": "kd",
    "latency": "latency_ms",
    "offset": "offset_deg",
    "no_load_speed": "no_load_speed_deg_s",
    "payload": "payload_kg",
}  # the profile's uncertainty keys
SIGMA_UNIT = {"kp": 1.0, "kd": 1.0, "latency": 1e-3, "offset": math.pi / 180.0, "no_load_speed": math.pi / 180.0,
              "payload": 1.0}  # fmt: skip
NOMINAL_SPEED_DEG_S = math.degrees(robot.MAX_JOINT_SPEED_RAD_S)


def robots(n: int, seed: int) -> list[tuple[str, dict]]:
    """``n`` robots as (name, stoch-robot/1 profile data): the model, the five outside ones, then drawn ones."""
    alternating = {j: {"offset_deg": (5.0 if i % 2 else -5.0) * (1.0 if i < 4 else 0.6)}
                   for i, j in enumerate(robot.JOINTS)}  # fmt: skip
    fixed = [("model", {}), ("stiffness x0.5", {"servo": {"kp": 0.5 * NOMINAL_KP}}),
             ("no-load speed x0.7", {"servo": {"no_load_speed_deg_s": 0.7 * NOMINAL_SPEED_DEG_S}}),
             ("latency 20 ms", {"servo": {"latency_ms": 20.0}}), ("offsets to 5 deg", {"joints": alternating}),
             ("payload 0.6 kg", {"payload_kg": 0.6})]  # fmt: skip
    out = fixed[:n]
    rng = np.random.default_rng(seed)
    for k in range(len(out), n):
        kp, kd = NOMINAL_KP * float(rng.uniform(0.5, 1.4)), NOMINAL_KD * float(rng.uniform(0.6, 1.4))
        speed, latency = NOMINAL_SPEED_DEG_S * float(rng.uniform(0.7, 1.0)), float(rng.uniform(0.0, 20.0))
        spread, offsets = rng.uniform(0.9, 1.1, 8).tolist(), rng.uniform(-5.0, 5.0, 8).tolist()
        joints = {j: {"kp": round(kp * spread[i], 3), "offset_deg": round(offsets[i], 3)}
                  for i, j in enumerate(robot.JOINTS)}  # fmt: skip
        data = {"servo": {"kd": round(kd, 4), "no_load_speed_deg_s": round(speed, 1), "latency_ms": round(latency, 1)},
                "joints": joints, "payload_kg": round(float(rng.uniform(0.0, 0.6)), 3)}  # fmt: skip
        out.append((f"drawn {k}", data))
    return out


def identify_one(job: tuple[int, str, dict, Path, int]) -> dict:
    """Robot k's routine (emulated, ``--robot`` its profile) and fit; its truth and fitted profiles."""
    from sim_backend.lab.identify_fit import fit_profile
    from stoch_pi.identify import record_routine

    k, name, data, work, seed = job
    lock = work / f"lock-{k}"  # each emulated robot is a robot of its own: the workers' runtimes do not share one
    lock.mkdir()
    os.environ["STOCH_PI_LOCK_DIR"] = str(lock)
    truth_path = work / f"robot-{k}.yaml"
    truth_path.write_text(yaml.safe_dump({"format": "stoch-robot/1", **data}))
    summaries, tels = [], []
    for ground in (False, True):
        tel = work / f"robot-{k}-{'ground' if ground else 'stand'}.npz"
        args = argparse.Namespace(joints=None, backend="emulated", gait="trot", record=tel, calibration=None,
                                  robot=truth_path, library=None, seed=seed, realtime=False, ground=ground)  # fmt: skip
        summaries.append(record_routine(args))
        tels.append(tel)
    fitted, _ = fit_profile(tels)
    return {"k": k, "name": name, "truth": load_profile(truth_path), "fitted": fitted,
            "faults": [f for s in summaries for f in s["faults"]],
            "stopped": [s["routine_stopped"] for s in summaries if "routine_stopped" in s]}  # fmt: skip


def judge(truth, fitted) -> dict[str, list[tuple[float, float, float]]]:
    """Per field, per joint (the payload: one): (true, fitted, one sigma)."""
    out = {}
    for key, attr in FIELDS.items():
        sigma = fitted.uncertainty.get(SIGMA[key], math.nan) * SIGMA_UNIT[key]
        true, fit = getattr(truth, attr), getattr(fitted, attr)
        pairs = zip(true, fit, strict=True) if isinstance(true, tuple) else [(true, fit)]
        out[key] = [(float(t), float(f), sigma) for t, f in pairs]
    return out


def passes(key: str, true: float, fitted: float) -> bool:
    kind, limit = TOLERANCE[key]
    return abs(fitted - true) <= (limit * abs(true) if kind == "rel" else limit)


UNITS = {"kp": (1.0, "N·m/rad"), "kd": (1.0, "N·m·s/rad"), "latency": (1e3, "ms"), "offset": (180 / math.pi, "deg"),
         "no_load_speed": (180 / math.pi, "deg/s"), "payload": (1.0, "kg")}  # fmt: skip


def table(results: list[dict]) -> list[str]:
    head = ("robot", "stiffness kp: true / fitted (worst joint)", "damping kd", "latency", "offset", "no-load speed",
            "payload", "within tolerance", "true within 1 / 2 sigma")  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in results:
        judged = judge(r["truth"], r["fitted"])
        cells, ok, n, one, two = [], 0, 0, 0, 0
        for key in ("kp", "kd", "latency", "offset", "no_load_speed", "payload"):
            scale, unit = UNITS[key]
            rows = judged[key]
            worst = max(rows, key=lambda v: abs(v[1] - v[0]) / (abs(v[0]) if key in ("kp", "kd") else 1.0))
            cells.append(f"{worst[0] * scale:.3g} / {worst[1] * scale:.3g} {unit}")
            if key in TOLERANCE:
                for true, fit, sigma in rows:
                    n += 1
                    ok += passes(key, true, fit)
                    one += abs(fit - true) <= sigma
                    two += abs(fit - true) <= 2.0 * sigma
        lines.append(f"| {r['k']} {r['name']} | " + " | ".join(cells) + f" | {ok}/{n} | {one}/{n} / {two}/{n} |")
    return lines


def totals(results: list[dict]) -> dict[str, tuple[int, int]]:
    """Per field, over every robot and joint: (within tolerance, count); and within two sigma."""
    out = {}
    for key in TOLERANCE:
        rows = [v for r in results for v in judge(r["truth"], r["fitted"])[key]]
        out[key] = (sum(passes(key, t, f) for t, f, _ in rows), len(rows))
        out[f"{key} 2 sigma"] = (sum(abs(f - t) <= 2.0 * s for t, f, s in rows), len(rows))
    return out


def figure(results: list[dict], path: Path) -> Path:
    """Every joint's fitted value against its truth, one panel per field, with its stated two sigma."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = ("kp", "kd", "latency", "offset", "payload")
    fig, axes = plt.subplots(1, len(keys), figsize=(17, 3.8))
    for ax, key in zip(axes, keys, strict=True):
        scale, unit = UNITS[key]
        rows = np.array([v for r in results for v in judge(r["truth"], r["fitted"])[key]]) * scale
        ax.errorbar(rows[:, 0], rows[:, 1], yerr=2.0 * rows[:, 2], fmt="o", ms=3, alpha=0.7, elinewidth=0.8)
        lo, hi = float(min(rows[:, 0].min(), rows[:, 1].min())), float(max(rows[:, 0].max(), rows[:, 1].max()))
        ax.plot([lo, hi], [lo, hi], color="0.5", lw=0.8)
        ax.set_xlabel(f"true {key} ({unit})")
        ax.set_ylabel(f"fitted {key} ({unit}), 2 sigma")
    fig.suptitle("identification on the emulated robot: every joint of every robot, fitted against true")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def parser() -> Parser:
    p = Parser(prog="stoch-pi bench-identify", description=__doc__.split("\n\n")[0])
    p.add_argument("--robots", type=int, default=12, help="robots identified (at least the 6 fixed ones; default 12)")
    p.add_argument("--seed", type=int, default=0, help="the drawn robots' seed (default 0)")
    p.add_argument("--workers", type=int, default=max(1, mp.cpu_count()), help="robots identified at once")
    p.add_argument("--out", type=output_dir, help="write identification.md, .png and each robot's profiles here")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        jobs = [(k, name, data, Path(d), k) for k, (name, data) in enumerate(robots(args.robots, args.seed))]
        results = []
        with mp.get_context("fork").Pool(args.workers) as pool:
            for r in pool.imap_unordered(identify_one, jobs):
                results.append(r)
                print(f"robot {r['k']} ({r['name']}) identified: {table([r])[-1]}", flush=True)
        results.sort(key=lambda r: r["k"])
    lines = table(results)
    for line in lines:
        print(line)
    summary = [f"{key}: {ok}/{n}" for key, (ok, n) in totals(results).items()]
    print("; ".join(summary))
    if args.out is not None:
        kept = args.out / "identification"
        kept.mkdir(parents=True, exist_ok=True)
        made = provenance(invoked_command(), args.seed)
        for r in results:
            for which in ("truth", "fitted"):
                name = f"robot-{r['k']}-{'true' if which == 'truth' else 'fitted'}.yaml"
                save_profile(dataclasses.replace(r[which], provenance={**made, "robot": r["name"]}), kept / name)
        png = figure(results, args.out / "identification.png")
        page = [f"# Identification, written by `{invoked_command()}`", "", __doc__.split("\n\n", 2)[2].strip(), "",
                f"Made from commit {provenance(invoked_command())['commit']}. Over every robot and joint: "
                f"{'; '.join(summary)}. Each robot's true and fitted profiles are in "
                "`identification/` (`robot-K-true.yaml`, `robot-K-fitted.yaml`).",
                "", *lines, "", f"![fitted against true]({png.name})", ""]  # fmt: skip
        (args.out / "identification.md").write_text("\n".join(page))
        print(args.out / "identification.md")
    return 0
