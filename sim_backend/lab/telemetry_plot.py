"""``stoch-pi telemetry plot``: what a person looks at after a run (PNG; matplotlib, the analysis extra)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from stoch_pi import robot
from stoch_pi.cli import Parser, output_dir
from stoch_pi.control.safety import SafetyConfig
from stoch_pi.errors import InputError

TRACKING_LIMIT_DEG = SafetyConfig.tracking_limit_deg


def _load(path: Path) -> dict[str, np.ndarray]:
    from stoch_pi.control.telemetry import read_telemetry

    data = read_telemetry(path)
    missing = {"t", "q", "q_commanded", "mode", "imu_quaternion", "compute_us"} - set(data)
    if missing:
        raise InputError(f"{path}: not stoch-pi telemetry (missing {', '.join(sorted(missing))})")
    if data["t"].size < 2:
        raise InputError(f"{path}: fewer than 2 ticks recorded")
    return data


def _rpy(quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    w, x, y, z = quat.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))
    return np.degrees(roll), np.degrees(pitch)


def plot_telemetry(path: str | os.PathLike, out: str | os.PathLike) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path, out = Path(path), Path(out)
    d = _load(path)
    out.mkdir(parents=True, exist_ok=True)
    t = d["t"]
    written = []

    fig, axes = plt.subplots(4, 2, figsize=(11, 9), sharex=True)
    for j, ax in enumerate(axes.ravel()):
        ax.plot(t, np.degrees(d["q_commanded"][:, j]), lw=1, label="commanded")
        ax.plot(t, np.degrees(d["q"][:, j]), lw=1, alpha=0.8, label="measured")
        ax.set_title(robot.JOINTS[j], fontsize=9)
        ax.grid(alpha=0.3)
    axes[0][1].legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.suptitle(f"{path.name}: joint angles (deg)")
    fig.tight_layout()
    written.append(out / "joints.png")
    fig.savefig(written[-1], dpi=90)
    plt.close(fig)

    enabled = d.get("enabled", np.ones_like(t)).astype(bool)
    err = np.degrees(np.abs(d["q"] - d["q_commanded"]))
    err[~enabled] = np.nan
    roll, pitch = _rpy(d["imu_quaternion"])
    modes = [str(m) for m in d.get("modes", [])]
    gaits = [str(g) for g in d.get("gaits", [])]
    steer = "yaw_rate" in d  # older telemetry has no steering columns
    ratios = [2, 1.5, 1.5, 0.8, 0.8] if steer else [2, 1.5, 0.8, 0.8]
    fig, axes = plt.subplots(len(ratios), 1, figsize=(11, 9.5 + 2 * steer), sharex=True, height_ratios=ratios)
    for leg in robot.LEGS:  # a leg's worse joint: four readable traces, not eight on top of each other
        hip, knee = robot.leg_columns(leg)
        axes[0].plot(t, np.fmax(err[:, hip], err[:, knee]), lw=0.8, label=leg)
    axes[0].axhline(TRACKING_LIMIT_DEG, color="red", ls="--", lw=1, label=f"fault limit ({TRACKING_LIMIT_DEG:g} deg)")
    axes[0].set_ylabel("tracking error (deg)\nworse joint of each leg")
    axes[0].legend(fontsize=7, ncol=5, loc="upper left")
    axes[1].plot(t, roll, label="roll")
    axes[1].plot(t, pitch, label="pitch")
    axes[1].set_ylabel("attitude (deg)")
    axes[1].legend(fontsize=7, loc="upper left")
    if steer:
        ax = axes[2]
        ax.plot(t, d["yaw_rate_command"], lw=1.2, color="black", label="yaw rate commanded (deg/s)")
        ax.plot(t, d["yaw_rate"], lw=0.8, label="yaw rate measured (deg/s)")
        ax.plot(t, d["heading_error"], lw=0.8, label="heading error (deg)")
        ax.set_ylabel("steering")
        ax.legend(fontsize=7, ncol=3, loc="upper left")
    mode_ax, gait_ax = axes[-2], axes[-1]
    mode_ax.step(t, d["mode"], where="post", color="tab:purple")
    mode_ax.set_yticks(range(len(modes)), modes, fontsize=7)
    mode_ax.set_ylabel("mode")
    if "gait" in d and gaits:
        gait_ax.step(t, d["gait"], where="post", color="tab:green")
        gait_ax.set_yticks(range(len(gaits)), gaits, fontsize=7)
    gait_ax.set_ylabel("gait")
    if "fault" in d:
        kinds = [str(k) for k in d.get("fault_kinds", [])]
        for tf, code in zip(t[d["fault"] > 0], d["fault"][d["fault"] > 0], strict=True):
            for ax in axes:
                ax.axvline(tf, color="red", lw=1.5, alpha=0.7)
            kind = kinds[code - 1] if 0 < code <= len(kinds) else "fault"
            axes[0].annotate(kind, (tf, 0.55), xycoords=("data", "axes fraction"), rotation=90, va="center",
                             ha="right", color="red", fontsize=8)  # fmt: skip
    gait_ax.set_xlabel("t (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"{path.name}: tracking, attitude, {'steering, ' if steer else ''}mode/gait timeline (red: faults)")
    fig.tight_layout()
    written.append(out / "timeline.png")
    fig.savefig(written[-1], dpi=90)
    plt.close(fig)

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.5))
    a.hist(d["compute_us"], bins=60)
    a.set_xlabel("tick compute time (us)")
    periods = np.diff(t) * 1e3
    p50, p99 = np.percentile(d["compute_us"], [50, 99])
    if np.ptp(periods) < 1e-6:  # a simulated clock: every period is exactly 1/rate, there is nothing to plot
        b.text(0.5, 0.5, f"lockstep run (simulated clock):\nevery period is {periods[0]:.3f} ms exactly",
               ha="center", va="center", transform=b.transAxes)  # fmt: skip
        b.set_xticks([])
        b.set_yticks([])
        period_text = "lockstep"
    else:
        b.hist(periods, bins=60)
        b.set_xlabel("loop period (ms)")
        b.set_ylabel("ticks (log scale)")
        b.set_yscale("log")
        period_text = f"period p99 {np.percentile(periods, 99):.2f} ms"
    a.set_ylabel("ticks (log scale)")
    a.set_yscale("log")
    for ax in (a, b):
        ax.grid(alpha=0.3)
    fig.suptitle(f"compute p50 {p50:.0f} us, p99 {p99:.0f} us; {period_text}")
    fig.tight_layout()
    written.append(out / "timing.png")
    fig.savefig(written[-1], dpi=90)
    plt.close(fig)
    return written


def parser() -> Parser:
    p = Parser(prog="stoch-pi telemetry", description="look at a run's telemetry")
    sub = p.add_subparsers(dest="telemetry_command", required=True, parser_class=Parser, metavar="{plot}")
    t = sub.add_parser("plot", help="PNG figures: joints, tracking, attitude, modes, timing")
    t.add_argument("file", type=Path, help="a run's telemetry: run.npz, or run.npz.partial after a kill")
    t.add_argument("--out", type=output_dir, required=True)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    for path in plot_telemetry(args.file, args.out):
        print(path)
    return 0
