"""Synthetic joint-angle logs with a known answer: for the pipeline's tests and benchmarks.

The log is q(t) = P(phase(t))·S + Z + noise, where the phase runs at a frequency that drifts slowly, and the
motion fades in and out over ``ramp_s`` at both ends (start and stop transients, which the 15 % trim removes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stoch_pi import robot


def true_kmps(phase: np.ndarray) -> np.ndarray:
    """Four smooth periodic primitives (phase in cycles), orthogonal over a cycle, like a trot's VNMW."""
    w = 2.0 * np.pi * np.asarray(phase)
    return np.stack([np.sin(w), np.cos(w), np.sin(2.0 * w), np.cos(2.0 * w)], axis=-1)


@dataclass
class SyntheticLog:
    t: np.ndarray
    q: np.ndarray
    phase: np.ndarray
    S: np.ndarray
    Z: np.ndarray
    noise_rad: float


def synthetic_log(
    steps: int = 4800,
    rate_hz: float = 100.0,
    frequency_hz: float = 2.0,
    drift: float = 0.03,
    noise_rad: float = 0.002,
    ramp_s: float = 2.0,
    seed: int = 0,
) -> SyntheticLog:
    """A log of ``steps`` samples at ``rate_hz`` from a random but fixed (seeded) S and Z."""
    rng = np.random.default_rng(seed)
    t = np.arange(steps) / rate_hz
    duration = t[-1] if t[-1] > 0 else 1.0
    f = frequency_hz * (1.0 + drift * np.sin(2.0 * np.pi * t / duration))
    phase = np.cumsum(f) / rate_hz
    # S = diag(scales)·E^T with orthonormal E: then PCA must find exactly these rows (up to sign), in this
    # order (decreasing scales), and the kMPs are the true ones up to a shift of the phase origin.
    E = np.linalg.qr(rng.normal(size=(robot.N_JOINTS, 4)))[0]
    S = np.array([0.30, 0.15, 0.06, 0.03])[:, None] * E.T
    Z = rng.normal(0.0, 0.05, robot.N_JOINTS)
    envelope = np.clip(np.minimum(t, duration - t) / ramp_s, 0.0, 1.0)[:, None] if ramp_s > 0 else 1.0
    q = Z + envelope * (true_kmps(phase) @ S) + rng.normal(0.0, noise_rad, (steps, robot.N_JOINTS))
    return SyntheticLog(t=t, q=q, phase=phase, S=S, Z=Z, noise_rad=noise_rad)
