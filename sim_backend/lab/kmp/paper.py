"""The paper's analysis on our data, ours beside theirs: Markdown tables and PNG figures.

* Cumulative variance explained by 1..4 kMPs (the paper's table beside Fig. 4).
* Cross-covariance and delay between the kMPs of separately learned trot, pace and bound (its Table III B).
  PCA orders components by variance, and two gaits need not order the same motions alike, so components are
  paired by best match (the pairing with the largest total cross-covariance), not by index; the pairing is shown.
* Speeds (its Table IV, on hardware) beside each gait's ``measured`` figures in simulation.
"""

from __future__ import annotations

import itertools
import os
from pathlib import Path

import numpy as np

from sim_backend.lab.kmp.compare import Similarity, resample_cycle, similarity
from stoch_pi.gait import GaitLibrary

PAPER_VARIANCE = (0.889, 0.958, 0.984, 0.999)
PAPER_CROSS = {  # Table III B: (cross-covariance, delay) of the 1st..4th kMPs
    ("trot", "pace"): ((0.87, 0.94, 0.91, 0.70), (-0.03, -0.07, -0.08, 0.16)),
    ("trot", "bound"): ((0.81, 0.84, 0.72, 0.88), (0.0, -0.02, -0.05, -0.04)),
    ("pace", "bound"): ((0.96, 0.92, 0.85, 0.72), (-0.01, 0.0, -0.08, 0.18)),
}
PAPER_SPEEDS = {"trot": 0.60, "walk": 0.51, "gallop": 0.51, "bound": 0.55, "trot-long": 0.62, "trot-high": 0.59}
PAPER_NAMES = {"trot-long": "modified trot 1", "trot-high": "modified trot 2"}  # ours: sim_backend.lab.build_library
SHORT = {"trot": "RT", "pace": "RP", "bound": "RB"}


def best_match(P_a: np.ndarray, P_b: np.ndarray) -> list[tuple[int, int, Similarity]]:
    """Pairs (i of a, j of b, similarity) for a's components in order, j chosen by the permutation with the
    largest total cross-covariance."""
    n = max(P_a.shape[0], P_b.shape[0])
    A, B = resample_cycle(P_a, n), resample_cycle(P_b, n)
    k = min(A.shape[1], B.shape[1])
    sims = [[similarity(A[:, i], B[:, j]) for j in range(k)] for i in range(k)]
    perm = max(itertools.permutations(range(k)), key=lambda p: sum(sims[i][p[i]].covariance for i in range(k)))
    return [(i, perm[i], sims[i][perm[i]]) for i in range(k)]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _variance_table(libraries: dict[str, GaitLibrary]) -> list[str]:
    head = "| kMPs | paper (learned trot) | " + " | ".join(libraries) + " |"
    lines = [head, "|" + "---|" * (2 + len(libraries))]
    for i, paper in enumerate(PAPER_VARIANCE):
        ours = [f"{100 * lib.kmps.cumulative_variance[i]:.1f} %" for lib in libraries.values()]
        lines.append(f"| {i + 1} | {100 * paper:.1f} % | " + " | ".join(ours) + " |")
    return lines


def _cross_table(matches: dict[tuple[str, str], list]) -> list[str]:
    lines = ["| pair | kMP | cross-cov (ours) | paper | delay (ours, cycles) | paper | our pairing |", "|" + "---|" * 7]
    for (a, b), pairs in matches.items():
        cov, delay = PAPER_CROSS[(a, b)]
        for i, j, s in pairs:
            lines.append(f"| {SHORT[a]}-{SHORT[b]} | {i + 1} | {s.covariance:.2f} | {cov[i]:.2f} | {s.delay:+.2f} | "
                         f"{delay[i]:+.2f} | {a} {i + 1} ~ {b} {j + 1}{' (inverted)' * (s.sign < 0)} |")  # fmt: skip
    return lines


def _speed_table(lib: GaitLibrary) -> list[str]:
    lines = ["| gait | paper (hardware) | nominal sim | randomised median | worst | falls | trials | heading |",
             "|" + "---|" * 8]  # fmt: skip
    for name in [*dict.fromkeys([*PAPER_SPEEDS, *lib.names()])]:
        paper = f"{PAPER_SPEEDS[name]:.2f}" if name in PAPER_SPEEDS else "-"
        m = lib.gaits[name].measured if name in lib.gaits else None
        label = f"{name} ({PAPER_NAMES[name]})" if name in PAPER_NAMES else name
        if m is None:
            lines.append(f"| {label} | {paper} | {'not in the library' if name not in lib.gaits else 'not measured'} |"
                         " | | | | |")  # fmt: skip
            continue
        lines.append(f"| {label} | {paper} | {m.nominal_mps:.2f} ({m.nominal_seconds:g} s) | {m.median_mps:.2f} | "
                     f"{m.worst_mps:.2f} | {m.falls} | {m.trials} x {m.trial_seconds:g} s | "
                     f"{m.provenance.get('heading', 'open loop')} |")  # fmt: skip
    return lines


def _variance_figure(plt, libraries: dict[str, GaitLibrary], path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(8.0, 3.6))
    k = np.arange(1, 5)
    width = 0.8 / (1 + len(libraries))
    ax.bar(k - 0.4 + width / 2, 100 * np.array(PAPER_VARIANCE), width, label="paper", color="0.6")
    for n, (name, lib) in enumerate(libraries.items(), start=1):
        v = 100 * np.array(lib.kmps.cumulative_variance[:4])
        ax.bar(k - 0.4 + width * (n + 0.5), v, width, label=name)
    ax.set_ylim(0, 105)
    ax.set_xticks(k)
    ax.set_xlabel("number of kMPs")
    ax.set_ylabel("cumulative variance explained (%)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)  # beside, covering nothing
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")  # the legends outside the axes included, no margin
    plt.close(fig)
    return path


def _speed_figure(plt, lib: GaitLibrary, path: Path) -> Path:
    """Per gait: the paper's hardware speed, ours on the nominal robot, and the randomised median with a bar down to
    the worst robot."""
    names = [n for n in lib.names() if lib.gaits[n].measured is not None]
    y = np.arange(len(names))[::-1]
    fig, ax = plt.subplots(figsize=(8.0, 0.45 * len(names) + 1.2))
    for k, name in zip(y, names, strict=True):
        m = lib.gaits[name].measured
        ax.plot([m.worst_mps, m.median_mps], [k, k], color="C0", lw=2.5, solid_capstyle="butt")
        ax.plot(
            m.median_mps, k, "o", color="C0", label="randomised robots: median, bar to the worst" if k == y[0] else None
        )
        ax.plot(m.nominal_mps, k, "D", color="C1", label="nominal robot" if k == y[0] else None)
        if name in PAPER_SPEEDS:
            ax.plot(
                PAPER_SPEEDS[name],
                k,
                "s",
                mfc="none",
                color="0.3",
                label="paper, on hardware" if name == "trot" else None,
            )
    ax.set_yticks(y, [f"{n} ({PAPER_NAMES[n]})" if n in PAPER_NAMES else n for n in names])
    ax.set_xlabel("forward speed (m/s), heading held")
    ax.set_xlim(left=0)
    ax.grid(axis="x", alpha=0.3)
    if names:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")  # the legends outside the axes included, no margin
    plt.close(fig)
    return path


def _match_figure(plt, learned: dict[str, GaitLibrary], matches: dict, path: Path) -> Path:
    """Each trot kMP with its best-matching pace and bound kMPs, shifted by the delay and sign-aligned."""
    trot = learned["trot"].kmps.P
    n = trot.shape[0]
    phase = np.arange(n) / n
    fig, axes = plt.subplots(1, trot.shape[1], figsize=(13, 3.4), sharey=True)
    for i, ax in enumerate(axes):
        ax.plot(phase, trot[:, i], "k", lw=2.2, label="trot")
        for colour, other in (("C0", "pace"), ("C1", "bound")):
            _, j, s = matches[("trot", other)][i]
            y = np.roll(resample_cycle(learned[other].kmps.P, n)[:, j], round(s.delay * n))
            ax.plot(phase, s.sign * y, colour, lw=1.3, label=f"{other} (its kMP {j + 1}, {s.delay:+.2f} cyc)")
        ax.set_title(f"trot kMP {i + 1}")
        ax.set_xlabel("phase (cycles)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.28), frameon=False)
    axes[0].set_ylabel("kMP (each scaled to a peak of 1)")
    fig.suptitle("Best-matching kMPs of the separately learned gaits, shifted by their delay and sign-aligned")
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")  # the legends outside the axes included, no margin
    plt.close(fig)
    return path


def write_paper_tables(library: GaitLibrary, learned: dict[str, GaitLibrary], out: str | os.PathLike) -> list[Path]:
    """``learned``: the separately learned trot, pace and bound libraries (each its own kMPs)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plt = _pyplot()
    matches = {pair: best_match(learned[pair[0]].kmps.P, learned[pair[1]].kmps.P) for pair in PAPER_CROSS}
    variance = {"shipped library": library, **{f"learned {g}": lib for g, lib in learned.items()}}
    figures = [_variance_figure(plt, variance, out / "variance.png"),
               _match_figure(plt, learned, matches, out / "kmp_matches.png"),
               _speed_figure(plt, library, out / "speeds.png")]  # fmt: skip
    text = [
        "# The paper's tables on our data",
        "",
        "## Cumulative variance explained by the kMPs",
        "",
        *_variance_table(variance),
        "",
        f"![cumulative variance]({figures[0].name})",
        "",
        "## Cross-covariance and delay between the kMPs of separately learned gaits (RT trot, RP pace, RB bound)",
        "",
        "Components are paired by best match (the permutation with the largest total cross-covariance); a "
        "positive delay means the first gait's kMP lags.",
        "",
        *_cross_table(matches),
        "",
        f"![matched kMPs]({figures[1].name})",
        "",
        "## Speeds (m/s)",
        "",
        *_speed_table(library),
        "",
        f"![speeds]({figures[2].name})",
        "",
    ]
    md = out / "paper.md"
    md.write_text("\n".join(text))
    return [md, *figures]
