"""Figures of a gait library (PNG, matplotlib): what a person checks before trusting a set of kMPs."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from sim_backend.lab.kmp.compare import similarity
from sim_backend.lab.kmp.pca import principal_kmps
from stoch_pi import robot
from stoch_pi.gait import GaitLibrary


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _colors(nc: int) -> list:
    """One clearly different colour per number of kMPs (a sequential map made 3 and 4 look alike)."""
    return [f"C{k}" for k in (3, 1, 2, 0, 4, 5, 6, 7)][:nc]


def _cycle(gait, n: int) -> np.ndarray:
    return gait.reference_cycle if gait.reference_cycle is not None else gait.q_many(np.arange(n) / n)


def write_report(lib: GaitLibrary, out: str | os.PathLike) -> list[Path]:
    """Write every figure into ``out``; returns the paths written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plt = _pyplot()
    paths = [_kmp_figure(plt, lib, out / "kmps.png"), _variance_figure(plt, lib, out / "variance.png")]
    for gait in lib:
        paths.append(_reconstruction_figure(plt, lib, gait, out / f"reconstruction_{gait.name}.png"))
        paths.append(_foot_path_figure(plt, lib, gait, out / f"foot_paths_{gait.name}.png"))
    return paths


def _kmp_figure(plt, lib: GaitLibrary, path: Path) -> Path:
    n, nc = lib.kmps.P.shape
    phase = np.arange(n) / n
    fig, axes = plt.subplots(1, nc, figsize=(3.2 * nc, 3.0), sharey=True, squeeze=False)
    for i, ax in enumerate(axes[0]):  # a wide band behind: the source gait's own kMPs are the library's
        ax.plot(phase, lib.kmps.P[:, i], color="0.75", lw=6, solid_capstyle="round", label="library kMP", zorder=1)
        ax.set_title(f"kMP {i + 1}")
        ax.set_xlabel("phase (cycles)")
        ax.grid(alpha=0.3)
    for gait in lib:
        own = principal_kmps(_cycle(gait, n), nc).P
        for i, ax in enumerate(axes[0]):
            sign = similarity(own[:, i], lib.kmps.P[:, i]).sign
            ax.plot(phase, sign * own[:, i], lw=1.1, label=f"{gait.name}", zorder=2)
    axes[0][0].set_ylabel("kMP (each scaled to a peak of 1)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="lower center", ncol=len(labels), frameon=False)
    fig.suptitle("Library kMPs, and each gait's own kMPs (PCA of its cycle; sign aligned)")
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _variance_figure(plt, lib: GaitLibrary, path: Path) -> Path:
    cv = lib.kmps.provenance.get("cumulative_variance_all", lib.kmps.cumulative_variance)
    cv = 100.0 * np.asarray(cv, dtype=float)
    fig, (ax, tab) = plt.subplots(1, 2, figsize=(8, 3.2), gridspec_kw={"width_ratios": [3, 1.3]})
    k = np.arange(1, cv.size + 1)
    kept = k <= lib.kmps.components
    ax.bar(k[kept], cv[kept], color="tab:blue")
    ax.bar(k[~kept], cv[~kept], color="lightgray")
    for i, v in zip(k, cv, strict=True):
        ax.text(i, v + 1, f"{v:.1f}", ha="center", fontsize=7)
    ax.set_ylim(0, 110)  # from zero: a bar's height is its share
    ax.set_xlabel("number of kMPs (blue: kept, grey: dropped)")
    ax.set_ylabel("cumulative variance (%)")
    ax.grid(alpha=0.3, axis="y")
    tab.axis("off")
    rows = [[f"{i}", f"{v:.1f} %"] for i, v in zip(k, cv, strict=True)][: max(4, lib.kmps.components)]
    table = tab.table(cellText=rows, colLabels=["kMPs", "cum. var."], loc="center")
    table.scale(1, 1.4)
    fig.suptitle("Cumulative variance explained (paper: 88.9 / 95.8 / 98.4 / 99.9 %)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _partial(lib: GaitLibrary, gait, k: int) -> np.ndarray:
    return lib.kmps.P[:, :k] @ gait.S[:k] + gait.Z


def _reconstruction_figure(plt, lib: GaitLibrary, gait, path: Path) -> Path:
    n, nc = lib.kmps.P.shape
    phase = np.arange(n) / n
    ref = _cycle(gait, n)
    fig, axes = plt.subplots(4, 2, figsize=(9, 9.5), sharex=True)
    colors = _colors(nc)
    rms = [np.degrees(np.sqrt(np.mean((_partial(lib, gait, k) - ref) ** 2))) for k in range(1, nc + 1)]
    for j, ax in enumerate(axes.ravel()):
        ax.plot(phase, np.degrees(ref[:, j]), "k", lw=2.2, label="original (mean cycle)")
        for k in range(1, nc + 1):
            label = f"{k} kMP{'s' if k > 1 else ''} (RMS {rms[k - 1]:.2f} deg)"
            ax.plot(phase, np.degrees(_partial(lib, gait, k)[:, j]), color=colors[k - 1], lw=1, label=label)
        ax.set_title(robot.JOINTS[j], fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("phase (cycles)")
    for ax in axes[:, 0]:
        ax.set_ylabel("angle (deg)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="lower center", ncol=3, frameon=False)
    fig.suptitle(
        f"{gait.name}: joint angles, original vs reconstructed from 1..{nc} kMPs\n"
        f"(RMS over all joints with {nc} kMPs: {rms[-1]:.2f} deg)"
    )
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _foot_path_figure(plt, lib: GaitLibrary, gait, path: Path) -> Path:
    n, nc = lib.kmps.P.shape
    ref = _cycle(gait, n)
    fig, axes = plt.subplots(2, 2, figsize=(10, 5.5))
    colors = _colors(nc)
    paths = [robot.joints_to_foot_xz(ref[:, c[0]], ref[:, c[1]]) for c in map(robot.leg_columns, robot.LEGS)]
    xs, zs = 100 * np.concatenate([p[0] for p in paths]), 100 * np.concatenate([p[1] for p in paths])
    pad = 0.12 * max(np.ptp(xs), np.ptp(zs), 1.0)
    for leg, ax in zip(robot.LEGS, axes.ravel(), strict=True):
        h, kn = robot.leg_columns(leg)
        x, z = robot.joints_to_foot_xz(ref[:, h], ref[:, kn])
        ax.plot(100 * np.append(x, x[0]), 100 * np.append(z, z[0]), "k", lw=2.2, label="original")
        i = int(np.argmin(z))  # an arrow in stance (the lowest point), pointing along the cycle
        ax.annotate("", xy=(100 * x[(i + 3) % n], 100 * z[(i + 3) % n]), xytext=(100 * x[i], 100 * z[i]),
                    arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 1.5})  # fmt: skip
        for k in range(1, nc + 1):
            q = _partial(lib, gait, k)
            x, z = robot.joints_to_foot_xz(q[:, h], q[:, kn])
            ax.plot(
                100 * np.append(x, x[0]),
                100 * np.append(z, z[0]),
                color=colors[k - 1],
                lw=1,
                label=f"{k} kMP",
            )
        ax.set_title(leg)
        ax.set_xlim(xs.min() - pad, xs.max() + pad)
        ax.set_ylim(zs.min() - pad, zs.max() + pad)
        ax.set_aspect("equal", adjustable="box")  # true shape, axes no larger than the paths
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("x forward (cm)")
    for ax in axes[:, 0]:
        ax.set_ylabel("z up (cm, hip at 0)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="lower center", ncol=nc + 1, frameon=False)
    fig.suptitle(f"{gait.name}: foot end-point paths in the sagittal plane (arrow: the direction of the cycle)")
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
