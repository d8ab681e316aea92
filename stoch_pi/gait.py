"""The gait library: one set of kMPs and, per gait, a synergy matrix, replayed as q(phase) = P(phase)·S + Z.

File format ``stoch-gaits/1`` (YAML, angles in rad, frequency in Hz, phase in cycles)::

    format: stoch-gaits/1
    joints: [LF_hip, LF_knee, RF_hip, RF_knee, LH_hip, LH_knee, RH_hip, RH_knee]
    kmps:
      samples: N                  # uniform phase grid phase_i = i/N, no duplicate end point
      components: n_c
      cumulative_variance: [..]   # fraction 0..1 explained by the first 1..n_c kMPs
      P: [[n_c values] x N]       # the kMPs, each normalised to infinity-norm 1
      provenance: {...}
    gaits:
      trot:
        description: ...
        frequency_hz: 2.0
        phase_offsets: {LF: 0.0, RF: 0.5, LH: 0.5, RH: 0.0}   # footfall phase of each leg, cycles
        S: [[8 values] x n_c]     # synergy matrix
        Z: [8 values]             # joint offsets (the mean posture)
        reference_cycle: [[8] x N]  # optional: the mean cycle S was fitted to
        provenance: {...}
    provenance: {...}

Loading validates everything and names the file, the gait and the field of the first problem.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from stoch_pi import robot
from stoch_pi.errors import InputError, field_error
from stoch_pi.fileio import dump_yaml, load_yaml, write_atomic
from stoch_pi.periodic import PeriodicTable
from stoch_pi.validate import number, text

FORMAT = "stoch-gaits/1"
MIN_FREQUENCY_HZ = 0.05
MAX_FREQUENCY_HZ = 10.0
LIMIT_TOLERANCE_RAD = 1e-6


@dataclass
class Kmps:
    """The kinematic motion primitives: P (N samples x n_c components) over one cycle."""

    P: np.ndarray
    cumulative_variance: list[float]
    provenance: dict[str, Any] = field(default_factory=dict)

    @property
    def samples(self) -> int:
        return self.P.shape[0]

    @property
    def components(self) -> int:
        return self.P.shape[1]


@dataclass
class Gait:
    """One gait: a synergy over the library's kMPs, and how fast to cycle it."""

    name: str
    S: np.ndarray
    Z: np.ndarray
    frequency_hz: float
    phase_offsets: dict[str, float]
    description: str = ""
    reference_cycle: np.ndarray | None = None
    provenance: dict[str, Any] = field(default_factory=dict)
    table: PeriodicTable | None = field(default=None, repr=False, compare=False)
    peak_rate_per_cycle: float = field(default=0.0, repr=False, compare=False)  # max |dq/dphase|, set with table

    def q(self, phase: float) -> np.ndarray:
        """Joint angles (rad, joint order) at one phase (cycles)."""
        return self.table(phase)

    def dq_dphase(self, phase: float) -> np.ndarray:
        """Joint angle rate per cycle at one phase; multiply by the frequency for rad/s."""
        return self.table.derivative(phase)

    def q_many(self, phases: np.ndarray) -> np.ndarray:
        """Joint angles at many phases, shape (len(phases), 8)."""
        return self.table.many(phases)

    def peak_speed(self) -> float:
        """The largest joint speed (rad/s) this gait commands at its own frequency."""
        return self.peak_rate_per_cycle * self.frequency_hz


def reconstruct(P: np.ndarray, S: np.ndarray, Z: np.ndarray) -> np.ndarray:
    """Q = P·S + Z over the sampled cycle, shape (N, 8)."""
    return P @ S + Z


@dataclass
class GaitLibrary:
    """A set of kMPs and the gaits built on them."""

    kmps: Kmps
    gaits: dict[str, Gait]
    provenance: dict[str, Any] = field(default_factory=dict)
    source: str = "<memory>"

    def __post_init__(self) -> None:
        for gait in self.gaits.values():
            build_table(gait, self.kmps.P)

    def __getitem__(self, name: str) -> Gait:
        try:
            return self.gaits[name]
        except KeyError:
            known = ", ".join(self.gaits) or "(none)"
            raise InputError(f"{self.source}: no gait named {name!r}; known: {known}") from None

    def __iter__(self) -> Iterator[Gait]:
        return iter(self.gaits.values())

    def names(self) -> list[str]:
        return list(self.gaits)

    def add(self, gait: Gait) -> Gait:
        """Add (or replace) a gait; its table is built and it is validated like a loaded one."""
        build_table(gait, self.kmps.P)
        _check_gait_motion(gait, self.source)
        self.gaits[gait.name] = gait
        return gait

    def save(self, path: str | os.PathLike) -> Path:
        """Write the library atomically as ``stoch-gaits/1`` YAML."""
        return write_atomic(path, dump_yaml(self.to_dict()), header=f"# stoch-pi gait library ({FORMAT})\n")

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "units": {"angles": "rad", "frequency": "Hz", "phase": "cycles"},
            "joints": list(robot.JOINTS),
            "kmps": {
                "samples": self.kmps.samples,
                "components": self.kmps.components,
                "cumulative_variance": [_num(v) for v in self.kmps.cumulative_variance],
                "P": _rows(self.kmps.P),
                "provenance": self.kmps.provenance,
            },
            "gaits": {g.name: _gait_to_dict(g) for g in self.gaits.values()},
            "provenance": self.provenance,
        }


def _num(x: float) -> float:
    return float(f"{float(x):.9g}")


def _rows(a: np.ndarray) -> list:
    a = np.atleast_2d(a)
    return [[_num(v) for v in row] for row in a]


def _gait_to_dict(g: Gait) -> dict[str, Any]:
    d: dict[str, Any] = {
        "description": g.description,
        "frequency_hz": _num(g.frequency_hz),
        "phase_offsets": {leg: _num(g.phase_offsets[leg]) for leg in robot.LEGS},
        "S": _rows(g.S),
        "Z": [_num(v) for v in g.Z],
    }
    if g.reference_cycle is not None:
        d["reference_cycle"] = _rows(g.reference_cycle)
    d["provenance"] = g.provenance
    return d


def build_table(gait: Gait, P: np.ndarray) -> None:
    """Precompute the gait's per-tick evaluator from the kMPs (done once, at load). An absurd synergy may
    overflow here; the motion check then refuses it by name, so numpy's own warnings would only be noise."""
    with np.errstate(over="ignore", invalid="ignore"):
        gait.table = PeriodicTable(reconstruct(P, gait.S, gait.Z))
        gait.peak_rate_per_cycle = float(np.abs(gait.table.knot_slopes()).max())


# ---------------------------------------------------------------------------------------------- loading


def load_library(path: str | os.PathLike) -> GaitLibrary:
    """Load and validate a gait library; every problem is one InputError naming file, gait and field."""
    src = str(path)
    data = load_yaml(path, "gait library")
    if data.get("format") != FORMAT:
        raise field_error(src, "format", f"expected {FORMAT!r}, got {data.get('format')!r}")
    order = _joint_order(src, data.get("joints"))
    kmps = _parse_kmps(src, data.get("kmps"))
    gaits_raw = data.get("gaits")
    if not isinstance(gaits_raw, dict) or not gaits_raw:
        raise field_error(src, "gaits", "expected a mapping of gait name to gait, with at least one gait")
    gaits = {}
    for name, raw in gaits_raw.items():
        if not isinstance(name, str) or not name.replace("_", "").replace("-", "").isalnum() or len(name) > 32:
            raise field_error(src, "gaits", f"gait names are letters, digits, - and _ (at most 32), got {name!r}"[:120])
        gaits[name] = _parse_gait(src, name, raw, kmps, order)
    lib = GaitLibrary(kmps=kmps, gaits=gaits, provenance=_mapping(data.get("provenance")), source=src)
    for gait in lib:
        _check_gait_motion(gait, src)
    return lib


def _mapping(x: Any) -> dict[str, Any]:
    return dict(x) if isinstance(x, dict) else {}


def _joint_order(src: str, joints: Any) -> np.ndarray:
    """Column permutation from the file's joint order to ours."""
    if not isinstance(joints, list) or sorted(map(str, joints)) != sorted(robot.JOINTS):
        raise field_error(src, "joints", f"expected the 8 joints {', '.join(robot.JOINTS)} (any order)")
    return np.array([list(map(str, joints)).index(j) for j in robot.JOINTS])


def _matrix(src: str, where: str, raw: Any, shape: tuple[int | None, ...]) -> np.ndarray:
    try:
        a = np.array(raw, dtype=float)
    except (TypeError, ValueError):
        raise field_error(src, where, "expected a numeric matrix (lists of numbers)") from None
    expected = "x".join("N" if s is None else str(s) for s in shape)
    if a.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, a.shape, strict=True)):
        raise field_error(src, where, f"expected shape {expected}, got {'x'.join(map(str, a.shape))}")
    if not np.all(np.isfinite(a)):
        raise field_error(src, where, "contains NaN or infinite values")
    return a


def _parse_kmps(src: str, raw: Any) -> Kmps:
    if not isinstance(raw, dict):
        raise field_error(src, "kmps", "expected a mapping with samples, components, P")
    P = _matrix(src, "kmps.P", raw.get("P"), (None, None))
    n, nc = P.shape
    if raw.get("samples") != n:
        raise field_error(src, "kmps.samples", f"says {raw.get('samples')!r} but P has {n} rows")
    if raw.get("components") != nc:
        raise field_error(src, "kmps.components", f"says {raw.get('components')!r} but P has {nc} columns")
    if not 8 <= n <= 4096:
        raise field_error(src, "kmps.samples", f"must be in 8..4096, got {n}")
    if not 1 <= nc <= robot.N_JOINTS:
        raise field_error(src, "kmps.components", f"must be in 1..{robot.N_JOINTS}, got {nc}")
    cv = raw.get("cumulative_variance", [])
    cv_arr = _matrix(src, "kmps.cumulative_variance", cv, (nc,))
    if np.any(cv_arr < 0) or np.any(cv_arr > 1 + 1e-9) or np.any(np.diff(cv_arr) < -1e-12):
        raise field_error(src, "kmps.cumulative_variance", "must be fractions in 0..1, non-decreasing")
    return Kmps(P=P, cumulative_variance=[float(v) for v in cv_arr], provenance=_mapping(raw.get("provenance")))


def _parse_gait(src: str, name: str, raw: Any, kmps: Kmps, order: np.ndarray) -> Gait:
    where = f"gaits.{name}"
    if not isinstance(raw, dict):
        raise field_error(src, where, "expected a mapping with S, Z, frequency_hz, phase_offsets")
    S = _matrix(src, f"{where}.S", raw.get("S"), (kmps.components, robot.N_JOINTS))[:, order]
    Z = _matrix(src, f"{where}.Z", raw.get("Z"), (robot.N_JOINTS,))[order]
    f = number(src, f"{where}.frequency_hz", raw.get("frequency_hz"), MIN_FREQUENCY_HZ, MAX_FREQUENCY_HZ)
    offsets = raw.get("phase_offsets")
    if not isinstance(offsets, dict) or set(offsets) != set(robot.LEGS):
        raise field_error(src, f"{where}.phase_offsets", f"expected one value per leg {', '.join(robot.LEGS)}")
    for leg, v in offsets.items():
        if number(src, f"{where}.phase_offsets.{leg}", v, 0.0, 1.0) == 1.0:
            raise field_error(src, f"{where}.phase_offsets.{leg}", "must be in [0, 1) cycles, got 1")
    ref = raw.get("reference_cycle")
    if ref is not None:
        ref = _matrix(src, f"{where}.reference_cycle", ref, (kmps.samples, robot.N_JOINTS))[:, order]
    return Gait(
        name=name,
        S=S,
        Z=Z,
        frequency_hz=float(f),
        phase_offsets={leg: float(offsets[leg]) for leg in robot.LEGS},
        description=text(src, f"{where}.description", raw.get("description", "")),
        reference_cycle=ref,
        provenance=_mapping(raw.get("provenance")),
    )


def _check_gait_motion(gait: Gait, src: str) -> None:
    """The whole reconstructed cycle must stay in the joint limits and under the joint speed limit."""
    q = gait.table.knots()
    if not (np.isfinite(q).all() and math.isfinite(gait.peak_rate_per_cycle)):
        raise field_error(src, f"gaits.{gait.name}.S", "the reconstruction P·S + Z overflows (NaN or infinite angles)")
    inside = (q >= robot.LOWER_LIMITS - LIMIT_TOLERANCE_RAD) & (q <= robot.UPPER_LIMITS + LIMIT_TOLERANCE_RAD)
    bad = np.flatnonzero(~inside.all(axis=0))  # written so that NaN fails it
    if bad.size:
        j = int(bad[0])
        lo, hi = math.degrees(robot.LOWER_LIMITS[j]), math.degrees(robot.UPPER_LIMITS[j])
        got = math.degrees(q[:, j].min()), math.degrees(q[:, j].max())
        raise field_error(
            src,
            f"gaits.{gait.name}.S",
            f"joint {robot.JOINTS[j]} reaches {got[0]:.1f}..{got[1]:.1f} deg over the cycle; "
            f"allowed {lo:.0f}..{hi:.0f} deg",
        )
    speed = gait.peak_speed()
    if not speed <= robot.MAX_JOINT_SPEED_RAD_S:
        raise field_error(
            src,
            f"gaits.{gait.name}.frequency_hz",
            f"at {gait.frequency_hz:g} Hz the gait needs {math.degrees(speed):.0f} deg/s; "
            f"the servos allow {math.degrees(robot.MAX_JOINT_SPEED_RAD_S):.0f} deg/s",
        )
