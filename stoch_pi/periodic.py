"""Smooth periodic interpolation of one gait cycle, cheap enough to evaluate every control tick.

A cycle is stored as N samples on the uniform phase grid phase_i = i/N (no duplicate end point). Between the
samples it is the cycle's truncated Fourier series (exact through the samples with every harmonic up to
Nyquist, the default; fewer harmonics low-pass it). Summing a Fourier series every tick costs a dozen numpy calls,
so at construction the series and its derivative are tabulated at ``segments`` knots and each segment becomes
a cubic Hermite polynomial: evaluating is then one index and one 4-vector product, C¹ continuous, and within
~1e-9 of the series for gait-like signals (tested).
"""

from __future__ import annotations

import numpy as np

DEFAULT_SEGMENTS = 512


def _series_at(coeffs: np.ndarray, n_points: int, n_samples: int) -> np.ndarray:
    """Values of a real Fourier series (rfft coefficients of ``n_samples`` samples) at ``n_points`` phases."""
    padded = np.zeros((n_points // 2 + 1, coeffs.shape[1]), dtype=complex)
    k = min(coeffs.shape[0], padded.shape[0])
    padded[:k] = coeffs[:k]
    return np.fft.irfft(padded, n=n_points, axis=0) * (n_points / n_samples)


class PeriodicTable:
    """A periodic vector function y(phase), phase in cycles (period 1), from uniform samples (N, m)."""

    def __init__(self, samples: np.ndarray, harmonics: int | None = None, segments: int = DEFAULT_SEGMENTS):
        samples = np.asarray(samples, dtype=float)
        if samples.ndim == 1:
            samples = samples[:, None]
        n = samples.shape[0]
        if n < 4:
            raise ValueError(f"a periodic table needs at least 4 samples per cycle, got {n}")
        max_harmonics = n // 2
        self.harmonics = max_harmonics if harmonics is None else int(harmonics)
        if not 1 <= self.harmonics <= max_harmonics:
            raise ValueError(f"harmonics must be in 1..{max_harmonics} for {n} samples, got {harmonics}")
        coeffs = np.fft.rfft(samples, axis=0)[: self.harmonics + 1]
        if 2 * self.harmonics == n:  # the Nyquist line counts once in an n-point series, twice on a finer grid
            coeffs[-1] *= 0.5
        dcoeffs = coeffs * (2j * np.pi * np.arange(self.harmonics + 1))[:, None]
        knots = _series_at(coeffs, segments, n)
        slopes = _series_at(dcoeffs, segments, n) / segments  # d/dt with t the position inside a segment
        y0, y1 = knots, np.roll(knots, -1, axis=0)
        d0, d1 = slopes, np.roll(slopes, -1, axis=0)
        # y(t) = c0 + c1 t + c2 t^2 + c3 t^3 on each segment, t in [0, 1)
        self._coef = np.stack([y0, d0, 3 * (y1 - y0) - 2 * d0 - d1, 2 * (y0 - y1) + d0 + d1], axis=1)
        self._segments = segments
        self.width = samples.shape[1]

    def __call__(self, phase: float) -> np.ndarray:
        """y(phase) for one scalar phase: the per-tick path."""
        x = (phase % 1.0) * self._segments
        if x >= self._segments:  # phase % 1.0 rounds up to 1.0 for phases just below an integer
            x = 0.0
        i = int(x)
        t = x - i
        return np.dot((1.0, t, t * t, t * t * t), self._coef[i])  # one numpy call

    def derivative(self, phase: float) -> np.ndarray:
        """dy/dphase (per cycle) at one scalar phase."""
        x = (phase % 1.0) * self._segments
        if x >= self._segments:
            x = 0.0
        i = int(x)
        t = x - i
        return np.dot((0.0, 1.0, 2.0 * t, 3.0 * t * t), self._coef[i]) * self._segments

    def _locate(self, phases: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Segment index and position inside it, for an array of phases."""
        x = (np.asarray(phases, dtype=float) % 1.0) * self._segments
        x[x >= self._segments] = 0.0
        i = x.astype(np.int64)
        return i, (x - i)[:, None]

    def many(self, phases: np.ndarray) -> np.ndarray:
        """y at an array of phases, shape (len(phases), m)."""
        i, t = self._locate(phases)
        c = self._coef[i]
        return c[:, 0] + t * (c[:, 1] + t * (c[:, 2] + t * c[:, 3]))

    def derivative_many(self, phases: np.ndarray) -> np.ndarray:
        """dy/dphase at an array of phases, shape (len(phases), m)."""
        i, t = self._locate(phases)
        c = self._coef[i]
        return (c[:, 1] + t * (2.0 * c[:, 2] + 3.0 * t * c[:, 3])) * self._segments

    def knots(self) -> np.ndarray:
        """The tabulated values at the ``segments`` knots (a dense sampling of the cycle)."""
        return self._coef[:, 0].copy()

    def knot_slopes(self) -> np.ndarray:
        """dy/dphase at the knots."""
        return self._coef[:, 1] * self._segments


class PeriodicSum:
    """c·s + Σ_k w_k·y_k(phase): a weighted sum of one or three equal-width column blocks of a table (a gait;
    a gait and its two turning steps) plus a scaled constant, in one dot product per call. The weights times
    the powers of the position inside the segment meet that segment's cubic coefficients, rearranged at
    construction with c as a last row: a lookup, a blend and adding c cost four numpy calls, this one."""

    def __init__(self, table: PeriodicTable, blocks: list[int], constant: np.ndarray):
        if len(blocks) not in (1, 3):
            raise ValueError(f"a periodic sum takes one or three blocks, got {len(blocks)}")
        width = len(constant)
        n = table._segments
        picked = np.concatenate([table._coef[:, :, k * width : (k + 1) * width] for k in blocks], axis=2)
        coef = picked.reshape(n, 4 * len(blocks), width)  # row p·K + k: power p of the k-th picked block
        rows = np.concatenate([coef, np.broadcast_to(np.asarray(constant, float), (n, 1, width))], axis=1)
        self._rows = list(rows)  # a segment's matrix by list index: slicing the array makes a view every call
        self._segments = n

    def __call__(self, phase: float, weights: tuple[float, ...], scale: float) -> np.ndarray:
        """``scale·c + Σ_k weights[k]·y_k(phase)`` at one scalar phase."""
        x = (phase % 1.0) * self._segments
        if x >= self._segments:
            x = 0.0
        i = int(x)
        t = x - i
        t2 = t * t
        t3 = t2 * t
        if len(weights) == 1:
            (a,) = weights
            return np.dot((a, a * t, a * t2, a * t3, scale), self._rows[i])
        a, b, c = weights  # written out: a list built in a loop costs a microsecond more
        return np.dot(
            (a, b, c, a * t, b * t, c * t, a * t2, b * t2, c * t2, a * t3, b * t3, c * t3, scale), self._rows[i]
        )
