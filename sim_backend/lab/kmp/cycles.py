"""From a long joint-angle log to one time-normalised mean gait cycle (the paper's data processing).

1. Drop the first and last ``trim`` fraction of the samples (start and stop transients; the paper: 15 %).
2. Find one peak per cycle on a reference joint with ``scipy.signal.find_peaks``: the minimum peak distance
   is 70 % of the gait period (the shortest lag at which all joints repeat), and the prominence at least a
   quarter of the signal's 5-95 % range, so secondary bumps inside a cycle are not taken for cycle starts. Each
   peak is refined to sub-sample time by a parabola through its three samples.
3. Keep the cycles whose duration is within 25 % of the median (a missed or doubled peak makes one far off).
4. Time-normalise every cycle to N samples by evaluating a cubic spline of the whole log at
   t_k = t_start + (k/N)·(t_end - t_start), k = 0..N-1 (one vectorised evaluation for all cycles), and average.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim_backend.lab.kmp.log import JointLog
from stoch_pi import robot
from stoch_pi.errors import InputError

MIN_CYCLES = 3
DURATION_TOLERANCE = 0.25
MAX_HARMONIC = 4  # the lowest strong line may be up to the fourth harmonic
REPEAT_TOLERANCE = 0.02  # an autocorrelation this close to the best multiple's counts as repeating


@dataclass
class CycleSet:
    cycles: np.ndarray  # (n_cycles, N, 8) time-normalised cycles
    durations: np.ndarray  # (n_cycles,) seconds
    rejected: int  # cycles dropped for an outlying duration

    @property
    def mean(self) -> np.ndarray:
        return self.cycles.mean(axis=0)

    @property
    def frequency_hz(self) -> float:
        return float(1.0 / np.median(self.durations))


def _fundamental_period_samples(q: np.ndarray) -> float:
    """The gait period in samples: the shortest lag at which all joints repeat.

    The lowest strong line of the power spectrum summed over all joints is the fundamental or one of its
    harmonics: a knee bends twice per stride, and a learned gallop's third harmonic carries five times the power
    of its fundamental. So the period is the smallest multiple of that line's period at which the joints'
    summed autocorrelation comes within ``REPEAT_TOLERANCE`` of its best over the multiples. A window of at most
    8192 samples keeps the lines sharp even when the frequency drifts over a long log, and keeps this cheap.
    """
    if q.shape[0] > 8192:
        mid = q.shape[0] // 2
        q = q[mid - 4096 : mid + 4096]
    n = q.shape[0]
    # One spectrum zero-padded to 2n (no wrap-around in the autocorrelation); its even bins are the n-point one's.
    power = (np.abs(np.fft.rfft(q - q.mean(axis=0), 2 * n, axis=0)) ** 2).sum(axis=1)
    lines = power[::2].copy()
    lines[0] = 0.0
    if lines.max() <= 0.0:
        raise InputError("the joints do not move: no cycles to find")
    line = n / int(np.flatnonzero(lines >= 0.2 * lines.max())[0])
    acf = np.fft.irfft(power, 2 * n)[:n]
    acf = acf / acf[0] * n / (n - np.arange(n))  # unbiased: each lag divided by its overlap
    peaks = []
    for m in range(1, MAX_HARMONIC + 1):
        lo, hi = int((m - 0.15) * line), int(np.ceil((m + 0.15) * line)) + 1
        if hi > n // MIN_CYCLES:
            break
        lag = lo + int(np.argmax(acf[lo:hi]))
        peaks.append((acf[lag], lag))
    if not peaks:
        return line
    best = max(r for r, _ in peaks)
    return float(next(lag for r, lag in peaks if r >= best - REPEAT_TOLERANCE))


def _refine(x: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Sub-sample peak positions by a parabola through x[k-1], x[k], x[k+1]."""
    k = k[(k > 0) & (k < x.size - 1)]
    a, b, c = x[k - 1], x[k], x[k + 1]
    den = a - 2.0 * b + c
    off = np.where(np.abs(den) > 1e-15, 0.5 * (a - c) / np.where(den == 0, 1.0, den), 0.0)
    return k + np.clip(off, -0.5, 0.5)


def segment_cycles(
    log: JointLog,
    samples: int = 128,
    reference_joint: str = "LF_hip",
    trim: float = 0.15,
    min_cycles: int = MIN_CYCLES,
) -> CycleSet:
    """Cut a log into gait cycles and time-normalise each to ``samples`` points (see the module text)."""
    from scipy.interpolate import CubicSpline
    from scipy.signal import find_peaks

    if not 0.0 <= trim < 0.5:
        raise InputError(f"trim must be in [0, 0.5), got {trim}")
    if samples < 8:
        raise InputError(f"samples per cycle must be at least 8, got {samples}")
    try:
        ref = robot.joint_index(reference_joint)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    n = log.t.size
    lo, hi = int(n * trim), n - int(n * trim)
    t, q = log.t[lo:hi], log.q[lo:hi]
    if t.size < 4 * min_cycles:
        raise InputError(f"{log.source}: only {t.size} samples after trimming; too short to find cycles")
    # Peaks are found on a uniform grid (logs from a real loop have jitter); times map back exactly.
    dt = float(np.median(np.diff(t)))
    grid = np.arange(t[0], t[-1], dt)
    x = np.interp(grid, t, q[:, ref])
    period = _fundamental_period_samples(q) * (t.size - 1) / (grid.size - 1)
    span = np.percentile(x, 95) - np.percentile(x, 5)
    peaks, _ = find_peaks(x, distance=max(1, int(0.7 * period)), prominence=0.25 * span)
    starts = t[0] + _refine(x, peaks) * dt
    durations = np.diff(starts)
    median = np.median(durations) if durations.size else 0.0
    keep = np.abs(durations - median) <= DURATION_TOLERANCE * median
    if keep.sum() < min_cycles:
        raise InputError(
            f"{log.source}: found {int(keep.sum())} usable gait cycles on {reference_joint}; "
            f"need at least {min_cycles} (log longer, or another --reference-joint?)"
        )
    begin, dur = starts[:-1][keep], durations[keep]
    times = begin[:, None] + dur[:, None] * (np.arange(samples) / samples)[None, :]
    spline = CubicSpline(t, q, axis=0)
    cycles = spline(times.ravel()).reshape(times.shape[0], samples, robot.N_JOINTS)
    return CycleSet(cycles=cycles, durations=dur, rejected=int((~keep).sum()))
