"""PCA of a mean gait cycle into kinematic motion primitives, and synergy matrices over them.

Following the paper: X (N x 8) is the mean cycle, X^ = X - mean, cov = X^T X^ / N, the principal components
e_i are the eigenvectors of cov in decreasing eigenvalue order, and the i-th kMP is
M_P,i = X^ e_i / ||X^ e_i||_inf. A component's sign is arbitrary in PCA; we fix it so that the kMP's sample of
largest magnitude is +1, which makes kMPs from different logs comparable without flipping by hand.
The synergy of any cycle Q_s over the kMPs P is S = pinv(P)·(Q_s - Z), with Z the cycle's mean posture.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stoch_pi import robot
from stoch_pi.errors import InputError


@dataclass
class KmpFit:
    P: np.ndarray  # (N, n_c) kMPs
    S: np.ndarray  # (n_c, 8) synergy of the analysed cycle
    Z: np.ndarray  # (8,) its mean posture
    eigenvalues: np.ndarray  # (8,) decreasing
    cumulative_variance: np.ndarray  # (8,) fraction explained by the first 1..8 components

    @property
    def components(self) -> int:
        return self.P.shape[1]


def principal_kmps(cycle: np.ndarray, components: int) -> KmpFit:
    """kMPs of one (N, 8) cycle, keeping ``components`` of them."""
    cycle = np.asarray(cycle, dtype=float)
    if cycle.ndim != 2 or cycle.shape[1] != robot.N_JOINTS:
        raise InputError(f"a cycle must have shape (N, {robot.N_JOINTS}), got {cycle.shape}")
    if not 1 <= components <= robot.N_JOINTS:
        raise InputError(f"components must be in 1..{robot.N_JOINTS}, got {components}")
    Z = cycle.mean(axis=0)
    Xh = cycle - Z
    cov = Xh.T @ Xh / cycle.shape[0]
    evals, evecs = np.linalg.eigh(cov)
    evals, evecs = np.clip(evals[::-1], 0.0, None), evecs[:, ::-1]
    total = evals.sum()
    if total <= 0.0:
        raise InputError("the cycle does not move: PCA needs joint motion")
    proj = Xh @ evecs[:, :components]
    peak = proj[np.argmax(np.abs(proj), axis=0), np.arange(components)]
    if np.any(np.abs(peak) < 1e-12 * np.sqrt(total)):
        raise InputError(f"only {int(np.sum(evals > 1e-12 * total))} independent motions; asked for {components}")
    P = proj / peak
    return KmpFit(
        P=P,
        S=synergy(P, cycle)[0],
        Z=Z,
        eigenvalues=evals,
        cumulative_variance=np.cumsum(evals) / total,
    )


def synergy(P: np.ndarray, cycle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """S = pinv(P)·(Q_s - Z) and Z for a cycle sampled on the same grid as P."""
    Z = cycle.mean(axis=0)
    return np.linalg.pinv(P) @ (cycle - Z), Z
