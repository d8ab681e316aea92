"""Does each joint follow its own command? A check for swapped servo channels, crossed wiring, and encoders
mounted off or the wrong way round.

A hip and knee whose channels are swapped each follow the *other* joint's command: the tracking error stays
moderate (10 deg RMS in simulation, under the tracking limit), the robot walks badly and nothing else notices.
Here, while the robot moves, running (exponentially weighted, ``tau_s``) correlations between every joint's
measurement and every joint's command are kept; a joint whose measurement follows another joint's command better
than its own by more than ``margin``, and follows it closely (``r >= min_other_r``: a swapped joint tracks the
other command through an affine map, r ~0.95), for ``persist_s`` in a row, is reported. In simulation over every
shipped gait, nominal and with 15 % payload, the margin never exceeded 0.12; a swapped LF hip/knee pair gave 0.41
and 0.73 (measured before the bound and the gallop from learned gaits' cycles, which raised no fault over 60 s
nominal and 20 randomised robots each). On randomised robots (servo gains down 33 %) a struggling bound's hind
hip briefly reached a margin of 0.32 with r = 0.59 to another command: hence the last two conditions.

The same weighted means tell two encoder faults apart from a servo's lag: a joint whose mean reading stays more
than ``offset_limit_deg`` from its mean command for ``persist_s`` (an encoder glued on 25 deg off: the joint goes
where it is sent, the encoder reads it 25 deg away, below the tracking limit; the shipped gaits' worst 1 s mean in
simulation is 6.5 deg, the bound's), and a joint whose reading is anti-correlated with its own moving command
(``r <= reversed_r``: a mirrored encoder, or a servo direction with the wrong sign), for ``persist_s``.

Joints with identical commands (a trot's diagonal pairs) tie, and a tie is not a fault. Commands that hardly
move (standing) say nothing, so joints whose command moves less than ``min_std_rad`` are not judged. It samples
every ``sample_s`` (a 3 Hz gait needs no more than 25 Hz for a correlation) and judges every ``judge_s``: the
8x8 update and the judgement are the costly parts, and a tick cannot afford them every time. A sample is only
copied into a preallocated row; the weighted averages take the rows since the last judgement in one batch (the
same exponential weights a sample at a time would give: sampling in the tick had cost ~10 us every 4th tick).
"""

from __future__ import annotations

import math

import numpy as np

from stoch_pi import robot


class WiringCheck:
    def __init__(
        self,
        tau_s: float = 1.0,
        margin: float = 0.3,
        min_other_r: float = 0.8,
        persist_s: float = 1.0,
        min_std_rad: float = math.radians(3.0),
        settle_s: float = 1.5,
        sample_s: float = 0.04,
        judge_s: float = 0.5,
        offset_limit_deg: float = 15.0,
        reversed_r: float = -0.5,
    ):
        self.tau_s, self.margin, self.min_std, self.settle_s = tau_s, margin, min_std_rad, settle_s
        self.offset_limit, self.reversed_r = math.radians(offset_limit_deg), reversed_r
        self.min_other_r, self.persist_s = min_other_r, persist_s
        self.sample_s, self.judge_s = sample_s, judge_s
        self.reset()

    def reset(self) -> None:
        n = robot.N_JOINTS
        self._m = np.zeros(4 * n)  # weighted means of [x, y, x², y²]: x the commands, y the measurements
        self._xy = np.zeros((n, n))  # weighted mean of y·xᵀ: [measured joint, commanded joint]
        self._moving_s = 0.0
        self._since_sample = 0.0
        self._since_judge = 0.0
        self._suspect_s = np.zeros(n)  # per joint: how long it has looked swapped, without a break
        self._offset_s = [0.0] * n  # ... its mean reading far from its mean command
        self._reversed_s = [0.0] * n  # ... its reading against its own command
        rows = int(self.judge_s / self.sample_s) + 2  # samples between two judgements, and a spare
        self._rows_xy = np.empty((rows, 4 * n))  # a sample's [x, y] now, its squares when folded in
        self._a = np.empty(rows)
        self._rows = 0

    def update(self, command: np.ndarray, measured: np.ndarray, dt: float) -> tuple[str, str] | None:
        """Feed one tick (the command that was sent last tick, this tick's measurement); a problem, as (fault
        kind, detail), or None."""
        self._since_sample += dt
        if self._since_sample < self.sample_s:
            return None
        step, self._since_sample = self._since_sample, 0.0
        k, n = self._rows, robot.N_JOINTS
        row = self._rows_xy[k]
        row[:n], row[n : 2 * n], self._a[k] = command, measured, min(1.0, step / self.tau_s)
        self._rows = k + 1
        self._moving_s += step
        self._since_judge += step
        due = self._moving_s >= self.settle_s and self._since_judge >= self.judge_s
        if not due and self._rows < self._a.size:
            return None
        self._average()  # a judgement is due, or the rows are full (while settling)
        if not due:
            return None
        self._since_judge = 0.0
        return self._judge()

    def _average(self) -> None:
        """Fold the rows since the last call into the weighted means: m <- m + a_k·(z_k - m) for each row k in
        turn is m·Π(1 - a_k) + Σ a_k·Π_{j>k}(1 - a_j)·z_k."""
        k, n = self._rows, robot.N_JOINTS
        if k == 0:
            return
        z, a = self._rows_xy[:k], self._a[:k]
        np.square(z[:, : 2 * n], out=z[:, 2 * n :])
        keep = np.cumprod((1.0 - a)[::-1])[::-1]  # keep[i] = Π_{j>=i}(1 - a_j)
        w = a * np.append(keep[1:], 1.0)
        self._m = keep[0] * self._m + w @ z
        self._xy = keep[0] * self._xy + (z[:, n : 2 * n].T * w) @ z[:, :n]
        self._rows = 0

    def _encoder_persistence(self, own: list, judged: list, offsets: list) -> tuple[int | None, int | None, list]:
        """One judgement more of how long each joint has read against its command (``own`` r) and how long its mean
        reading has been off its mean command; the joint that has done either for ``persist_s``, worst first (or
        None). Plain floats: a judgement runs inside a tick, and each numpy call on 8 values costs ~1 us."""
        step, persist, rr, lim = self.judge_s, self.persist_s, self.reversed_r, self.offset_limit
        rev, off = self._reversed_s, self._offset_s
        reversed_j = off_j = None
        for j in range(robot.N_JOINTS):
            rev[j] = rev[j] + step if judged[j] and own[j] <= rr else 0.0
            off[j] = off[j] + step if abs(offsets[j]) > lim else 0.0
            if rev[j] >= persist and (reversed_j is None or own[j] < own[reversed_j]):
                reversed_j = j
            if off[j] >= persist and (off_j is None or abs(offsets[j]) > abs(offsets[off_j])):
                off_j = j
        return reversed_j, off_j, offsets

    def _judge(self) -> tuple[str, str] | None:
        n = robot.N_JOINTS
        mx, my, xx, yy = self._m[:n], self._m[n : 2 * n], self._m[2 * n : 3 * n], self._m[3 * n :]
        vx = xx - mx * mx
        vy = yy - my * my
        judged = vx > self.min_std * self.min_std  # joints whose command moves enough to correlate
        r = (self._xy - np.multiply.outer(my, mx)) / np.sqrt(np.maximum(np.multiply.outer(vy, vx), 1e-18))
        own = np.diagonal(r).copy()
        reversed_j, off_j, offsets = self._encoder_persistence(own.tolist(), judged.tolist(), (my - mx).tolist())
        if reversed_j is not None:  # before the offset: a mirrored joint's mean reading is far from its command too
            return "calibration", (
                f"{robot.JOINTS[reversed_j]} moves against its command (r={own[reversed_j]:.2f}): its encoder (or "
                "servo) direction is reversed (recalibrate: stoch-pi calibrate)"
            )
        r[:, ~judged] = -np.inf
        np.fill_diagonal(r, -np.inf)
        best = r.argmax(axis=1)
        other = r[np.arange(robot.N_JOINTS), best]
        gap = other - own
        suspect = judged & (gap > self.margin) & (other >= self.min_other_r)
        self._suspect_s = np.where(suspect, self._suspect_s + self.judge_s, 0.0)
        bad = np.flatnonzero(self._suspect_s >= self.persist_s)
        if bad.size:  # before the offset: a swapped joint's mean reading is another joint's mean command
            j = int(bad[np.argmax(gap[bad])])
            k = int(best[j])
            return "wiring", (
                f"{robot.JOINTS[j]} follows {robot.JOINTS[k]}'s command (r={r[j, k]:.2f}) better than its own "
                f"(r={own[j]:.2f}): swapped servo channels or a wrong calibration"
            )
        if off_j is not None:
            return "calibration", (
                f"{robot.JOINTS[off_j]} reads {math.degrees(offsets[off_j]):+.0f} deg from its command on average: "
                "its encoder zero is off, or its servo is on another joint's channel (recalibrate: stoch-pi calibrate)"
            )
        return None
