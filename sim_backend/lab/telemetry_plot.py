"""``stoch-pi telemetry plot``: what a person looks at after a run (PNG; matplotlib, stoch-pi-sim's analysis extra)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

from stoch_pi import robot
from stoch_pi.cli import Parser, output_dir
from stoch_pi.control.safety import SafetyConfig
from stoch_pi.errors import InputError

TRACKING_LIMIT_DEG = SafetyConfig.tracking_limit_deg
WINDOW_S = 4.0  # joints.png: a few gait cycles, so each joint's commanded and measured traces can be told apart
MODE_COLOURS = {"limp": "0.85", "stand": "#cfe3f5", "walk": "white", "rest": "#f5e6c8", "fault": "#f7c6c6"}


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


def joints_window(t: np.ndarray, mode: np.ndarray, walk: int, seconds: float = WINDOW_S) -> tuple[float, float]:
    """The default window of joints.png: the last ``seconds`` of walking (the run's last ones if it never
    walked), never more than the run."""
    walking = np.flatnonzero(mode == walk)
    end = float(t[walking[-1]]) if walking.size else float(t[-1])
    return max(float(t[0]), end - seconds), end


def _shade_modes(ax, t: np.ndarray, mode: np.ndarray, modes: list[str]) -> None:
    """Each stretch of one mode as a band behind the traces (walking left white)."""
    edges = np.flatnonzero(np.diff(mode)) + 1
    for a, b in zip(np.r_[0, edges], np.r_[edges, t.size], strict=True):
        name = modes[int(mode[a])] if 0 <= int(mode[a]) < len(modes) else ""
        if MODE_COLOURS.get(name, "white") != "white":
            ax.axvspan(t[a], t[min(b, t.size - 1)], color=MODE_COLOURS[name], lw=0, zorder=0)


def plot_telemetry(path: str | os.PathLike, out: str | os.PathLike, window: tuple[float, float] | None = None
                   ) -> list[Path]:  # fmt: skip
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    path, out = Path(path), Path(out)
    d = _load(path)
    out.mkdir(parents=True, exist_ok=True)
    t = d["t"]
    written = []

    modes = [str(m) for m in d.get("modes", [])]
    start, end = window or joints_window(t, d["mode"], modes.index("walk") if "walk" in modes else -1)
    shown = (t >= start) & (t <= end)
    if not shown.any():
        raise InputError(f"--window: {start:g}:{end:g} s holds no time of the run ({t[0]:g}..{t[-1]:g} s)")
    tw = t[shown]
    fig, axes = plt.subplots(4, 2, figsize=(11, 9), sharex=True)
    for j, ax in enumerate(axes.ravel()):
        _shade_modes(ax, tw, d["mode"][shown], modes)
        ax.plot(tw, np.degrees(d["q"][shown, j]), lw=2.2, color="tab:orange", alpha=0.7, label="measured")
        ax.plot(tw, np.degrees(d["q_commanded"][shown, j]), lw=1, color="black", label="commanded")
        ax.set_title(robot.JOINTS[j], fontsize=9)
        ax.grid(alpha=0.3)
    present = {modes[k] for k in np.unique(d["mode"][shown]).astype(int) if 0 <= k < len(modes)}
    bands = [Patch(color=MODE_COLOURS[m], label=m) for m in modes if m in present and MODE_COLOURS.get(m) != "white"]
    axes[0][1].legend(handles=[*axes[0][1].get_legend_handles_labels()[0], *bands], fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.suptitle(f"{path.name}: joint angles (deg), t = {start:.1f}..{end:.1f} s of {t[0]:.1f}..{t[-1]:.1f} "
                 f"(--window START:END for others)")  # fmt: skip
    written.append(_save(plt, fig, out / "joints.png"))

    enabled = d.get("enabled", np.ones_like(t)).astype(bool)
    err = np.degrees(np.abs(d["q"] - d["q_commanded"]))
    err[~enabled] = np.nan
    roll, pitch = _rpy(d["imu_quaternion"])
    gaits = [str(g) for g in d.get("gaits", [])]
    steer = "yaw_rate" in d  # older telemetry has no steering columns
    ratios = [2, 1.5, 1.2, 1.2, 0.8, 0.8] if steer else [2, 1.5, 0.8, 0.8]
    fig, axes = plt.subplots(len(ratios), 1, figsize=(11, 9.5 + 3 * steer), sharex=True, height_ratios=ratios)
    for leg in robot.LEGS:  # a leg's worse joint: four readable traces, not eight on top of each other
        hip, knee = robot.leg_columns(leg)
        axes[0].plot(t, np.fmax(err[:, hip], err[:, knee]), lw=0.8, label=leg)
    axes[0].axhline(TRACKING_LIMIT_DEG, color="red", ls="--", lw=1, label=f"fault limit ({TRACKING_LIMIT_DEG:g} deg)")
    axes[0].set_ylabel("tracking error (deg)\nworse joint of each leg")
    worst = np.nanmax(err) if np.isfinite(err).any() else 0.0  # all NaN: the outputs were off throughout
    axes[0].set_ylim(0.0, max(1.15 * TRACKING_LIMIT_DEG, 1.05 * worst))
    axes[0].legend(fontsize=7, ncol=5, loc="upper left")
    axes[1].plot(t, roll, label="roll")
    axes[1].plot(t, pitch, label="pitch")
    axes[1].set_ylabel("attitude (deg)")
    axes[1].legend(fontsize=7, loc="upper left")
    if steer:
        ax = axes[2]
        ax.plot(t, d["yaw_rate_command"], lw=1.2, color="black", label="commanded")
        ax.plot(t, d["yaw_rate"], lw=0.8, label="measured")
        ax.set_ylabel("yaw rate (deg/s)")
        ax.legend(fontsize=7, ncol=2, loc="upper left")
        axes[3].plot(t, d["heading_error"], lw=0.8, color="tab:green")
        axes[3].set_ylabel("heading error (deg)")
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
    written.append(_save(plt, fig, out / "timeline.png"))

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
    written.append(_save(plt, fig, out / "timing.png"))
    if "body_pose" in d and np.isfinite(d["body_pose"]).all():
        written.append(_path_figure(plt, path.name, t, d["body_pose"], out / "path.png"))
    return written


def _path_figure(plt, name: str, t: np.ndarray, pose: np.ndarray, path: Path) -> Path:
    """The body's path seen from above (where the backend knows it), its heading every second as an arrow."""
    x, y, yaw = pose[:, 0], pose[:, 1], pose[:, 2]
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    ax.plot(x, y, lw=1.2, color="tab:blue")
    every = np.flatnonzero(np.diff(np.floor(t), prepend=-1.0) > 0)  # one arrow a second
    span = max(np.ptp(x), np.ptp(y), 0.5)
    ax.quiver(x[every], y[every], np.cos(yaw[every]), np.sin(yaw[every]), angles="xy", scale_units="xy",
              scale=12.0 / span, width=0.004, color="tab:blue", alpha=0.6)  # fmt: skip
    ax.plot(x[0], y[0], "o", color="tab:green", label=f"start (t = {t[0]:.1f} s)")
    ax.plot(x[-1], y[-1], "s", color="tab:red", label=f"end (t = {t[-1]:.1f} s)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    ax.set_title(f"{name}: the body's path from above, heading every second (simulation's ground truth)", fontsize=9)
    return _save(plt, fig, path)


def _save(plt, fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _window(text: str) -> tuple[float, float]:
    start, sep, end = text.partition(":")
    try:
        window = float(start), float(end)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected START:END in seconds, e.g. 10:14, got {text!r}") from None
    if not sep or not window[1] > window[0] >= 0.0:  # NaN fails it
        raise argparse.ArgumentTypeError(f"expected 0 <= START < END, got {text!r}")
    return window


def parser() -> Parser:
    p = Parser(prog="stoch-pi telemetry", description="look at a run's telemetry")
    sub = p.add_subparsers(dest="telemetry_command", required=True, parser_class=Parser, metavar="{plot}")
    t = sub.add_parser("plot", help="PNG figures: joints, tracking, attitude, modes, timing")
    t.add_argument("file", type=Path, help="a run's telemetry: run.npz, or run.npz.partial after a kill")
    t.add_argument("--out", type=output_dir, required=True)
    t.add_argument("--window", type=_window, metavar="START:END",
                   help=f"joints.png's stretch of the run, s (default: the last {WINDOW_S:g} s walking)")  # fmt: skip
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    for path in plot_telemetry(args.file, args.out, args.window):
        print(path)
    return 0
