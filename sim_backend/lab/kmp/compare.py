"""Comparing kMPs by "cross-covariance and delay" (the paper's Table, after Moro et al.).

For two signals x, y sampled over one cycle on the same grid, the normalised *circular* cross-covariance is
c(m) = sum_n (x[(n+m) mod N] - mean x)(y[n] - mean y) / sqrt(sum (x - mean x)^2 · sum (y - mean y)^2),
in [-1, 1]. We use the circular lag, not MATLAB xcov's zero-padded linear lag, because a kMP is one period
of a periodic signal: a shifted copy of itself must score 1. The similarity is max_m |c(m)| (PCA fixes a
component only up to its sign, so an inverted copy also counts as the same primitive; the sign is reported
separately) and the delay is the arg-max lag as a fraction of the cycle in (-0.5, 0.5], refined between
samples by a parabola. A positive delay means x lags y.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stoch_pi.periodic import PeriodicTable


@dataclass
class Similarity:
    covariance: float  # max |c| in [0, 1]
    delay: float  # cycles, in (-0.5, 0.5]
    sign: int  # sign of c at the maximum: -1 means one is the other inverted


def circular_cross_covariance(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """c(m) for m = 0..N-1 (see the module text)."""
    x0, y0 = x - x.mean(), y - y.mean()
    norm = np.sqrt(np.dot(x0, x0) * np.dot(y0, y0))
    if norm == 0.0:
        return np.zeros_like(x0)
    return np.fft.irfft(np.conj(np.fft.rfft(y0)) * np.fft.rfft(x0), n=x0.size) / norm


def similarity(x: np.ndarray, y: np.ndarray) -> Similarity:
    c = circular_cross_covariance(np.asarray(x, float), np.asarray(y, float))
    n = c.size
    m = int(np.argmax(np.abs(c)))
    a, b, d = np.abs(c[(m - 1) % n]), np.abs(c[m]), np.abs(c[(m + 1) % n])
    den = a - 2.0 * b + d
    frac = 0.5 * (a - d) / den if den < 0 else 0.0
    lag = (m + frac) / n
    lag = lag - 1.0 if lag > 0.5 else lag
    return Similarity(covariance=float(b), delay=float(lag), sign=1 if c[m] >= 0 else -1)


def resample_cycle(cycle: np.ndarray, samples: int) -> np.ndarray:
    """A periodic (N, m) cycle on another uniform grid, through its Fourier series."""
    if cycle.shape[0] == samples:
        return cycle
    return PeriodicTable(cycle).many(np.arange(samples) / samples)


def compare_kmps(P_a: np.ndarray, P_b: np.ndarray) -> list[Similarity]:
    """Similarity of each pair of kMPs (component i of a against component i of b)."""
    n = max(P_a.shape[0], P_b.shape[0])
    A, B = resample_cycle(P_a, n), resample_cycle(P_b, n)
    return [similarity(A[:, i], B[:, i]) for i in range(min(A.shape[1], B.shape[1]))]
