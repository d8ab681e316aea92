"""Derived gaits: the paper's "modify Q_s, then S = pinv(P)·(Q_s - Z)" (Results, "Synergy Matrices").

A leg's footfall phase offset phi_leg means its joints follow the reference leg delayed by phi_leg cycles:
q_leg(phase) = q_ref(phase - phi_leg). Moving a gait from one set of offsets to another shifts each leg's
columns circularly by (target - source); the shift is done in the Fourier domain, so fractional shifts are
exact for the band-limited mean cycle. Reshaping (amplitude per joint kind, posture bias, frequency) is the
paper's "reshaped the end point trajectories in small amounts". The result is always re-projected onto the
same kMPs: a derived gait is a synergy over one shared kMP set.

A spec may bring a source cycle of its own (``OwnSource``: a separately learned gait's mean cycle): the gait is
then derived from that cycle, not from the library's source gait, and still projected onto the library's kMPs,
as the paper reproduces separately learned gaits from one set of kMPs. The learned trot's cycle phase-shifted
into a bound or a gallop made 0.08 and 0.00 m/s over 60 s in simulation, separately learned ones' cycles over
the same kMPs 0.35 and 0.30 (all reshaped by search). A cycle's start is arbitrary, so it is first rolled to
the start those kMPs reproduce best (``aligned_to``).

A spec may also carry a ``synergy_step`` (ΔS over the kMPs, ΔZ), added to the reshaped cycle as P·ΔS + ΔZ
before the projection, so the gait's synergy is the projected one plus ΔS exactly: the few shape parameters
above scale and shift a cycle whose form was learned for another body or gait, and a search over the synergy
itself (``stoch-pi reshape --synergy-iterations``) changes its form.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim_backend.lab.kmp.compare import resample_cycle
from stoch_pi import robot
from stoch_pi.errors import InputError, field_error
from stoch_pi.validate import number, text

# Footfall phases in cycles, LF = 0 (KMP.md §1; transverse gallop re-based from LH = 0 to LF = 0).
CANONICAL_PHASE_OFFSETS: dict[str, dict[str, float]] = {
    "trot": {"LF": 0.0, "RF": 0.5, "LH": 0.5, "RH": 0.0},
    "pace": {"LF": 0.0, "RF": 0.5, "LH": 0.0, "RH": 0.5},
    "bound": {"LF": 0.0, "RF": 0.0, "LH": 0.5, "RH": 0.5},
    "pronk": {"LF": 0.0, "RF": 0.0, "LH": 0.0, "RH": 0.0},
    "walk": {"LF": 0.0, "RF": 0.5, "LH": 0.75, "RH": 0.25},
    "gallop": {"LF": 0.0, "RF": 0.1, "LH": 0.5, "RH": 0.6},
}


def footfall_phases(cycle: np.ndarray) -> dict[str, float]:
    """Each leg's footfall phase in a logged mean cycle (N, 8), LF = 0: the delay of the leg's hip behind LF's
    at the cycle's fundamental, where a gait's stroke lives (q_leg(phase) = q_LF(phase - phi) delays the
    first harmonic's angle by 2π·phi). Rounded to 0.01 cycle: a log says no more than that."""
    first = np.fft.rfft(np.asarray(cycle, dtype=float), axis=0)[1]
    angle = {leg: float(np.angle(first[robot.leg_columns(leg)[0]])) for leg in robot.LEGS}
    return {leg: round(((angle["LF"] - angle[leg]) / (2 * np.pi)) % 1.0, 2) % 1.0 for leg in robot.LEGS}


@dataclass
class OwnSource:
    """A spec's own source cycle: (N, 8) rad over one cycle, its footfall phases and its frequency."""

    name: str
    cycle: np.ndarray
    phase_offsets: dict[str, float]
    frequency_hz: float

    def as_dict(self) -> dict:
        return {
            "name": self.name,
            "frequency_hz": float(self.frequency_hz),
            "phase_offsets": {leg: float(self.phase_offsets[leg]) for leg in robot.LEGS},
            "cycle": [[float(f"{v:.9g}") for v in row] for row in np.asarray(self.cycle, float)],
        }


def aligned_to(P: np.ndarray, cycle: np.ndarray) -> np.ndarray:
    """``cycle`` (resampled to P's grid) circularly shifted to the start that the kMPs P reproduce best: a
    cycle's start is arbitrary (a log's cycles begin at its own LF hip peak), and P's span is not
    shift-invariant."""
    c = resample_cycle(np.asarray(cycle, float), P.shape[0])
    centred = c - c.mean(axis=0)
    keep = P @ np.linalg.pinv(P)  # the projection onto the kMPs' span
    lost = [np.sum((x - keep @ x) ** 2) for x in (np.roll(centred, -k, axis=0) for k in range(len(c)))]
    return np.roll(c, -int(np.argmin(lost)), axis=0)


@dataclass
class SynergyStep:
    """A change of a derived gait's synergy: ΔS (n_c, 8) over the kMPs and ΔZ (8), rad."""

    S: np.ndarray
    Z: np.ndarray

    def cycle(self, P: np.ndarray) -> np.ndarray:
        """The step as a change of the joint cycle on P's grid (P·ΔS + ΔZ); a spec's rows must match P's kMPs."""
        if self.S.shape[0] != P.shape[1]:
            raise InputError(f"a synergy step over {self.S.shape[0]} kMPs cannot apply to a library of {P.shape[1]}")
        return P @ self.S + self.Z

    def as_dict(self) -> dict:
        return {"S": [[float(f"{v:.9g}") for v in row] for row in self.S], "Z": [float(f"{v:.9g}") for v in self.Z]}


@dataclass
class DeriveSpec:
    """How to derive one gait from the source cycle (the library's, or ``source``: the spec's own)."""

    name: str
    phase_offsets: dict[str, float]
    frequency_scale: float = 1.0
    hip_amplitude: float = 1.0
    knee_amplitude: float = 1.0
    hip_bias_rad: float = 0.0
    knee_bias_rad: float = 0.0
    description: str = ""
    source: OwnSource | None = None
    synergy_step: SynergyStep | None = None
    extra: dict = field(default_factory=dict)

    @classmethod
    def canonical(cls, name: str) -> DeriveSpec:
        if name not in CANONICAL_PHASE_OFFSETS:
            known = ", ".join(CANONICAL_PHASE_OFFSETS)
            raise InputError(f"no canonical phase offsets for gait {name!r}; known: {known}")
        return cls(name=name, phase_offsets=dict(CANONICAL_PHASE_OFFSETS[name]))

    def as_record(self) -> dict:
        """The parameters, for the derived gait's provenance (an own source by its name: the cycle is the
        gait's reference cycle; a synergy step by its largest entry: it is in the gait's S)."""
        skip = ("name", "description", "source", "synergy_step")
        record = {k: v for k, v in spec_to_dict(self).items() if k not in skip}
        if self.synergy_step is not None:
            record["synergy_step_max_rad"] = round(float(np.abs(self.synergy_step.S).max()), 4)
        return record if self.source is None else {"source_cycle": self.source.name, **record}


_SPEC_NUMBERS = ("frequency_scale", "hip_amplitude", "knee_amplitude", "hip_bias_rad", "knee_bias_rad")
_SPEC_RANGES = {"frequency_scale": (0.1, 3.0)}  # the others: any finite number within +-10
DERIVE_FORMAT = "stoch-derive/1"


def spec_to_dict(spec: DeriveSpec) -> dict:
    return {
        "name": spec.name,
        "description": spec.description,
        "phase_offsets": {leg: float(spec.phase_offsets[leg]) for leg in robot.LEGS},
        **{k: float(getattr(spec, k)) for k in _SPEC_NUMBERS},
        **spec.extra,
        **({} if spec.source is None else {"source": spec.source.as_dict()}),
        **({} if spec.synergy_step is None else {"synergy_step": spec.synergy_step.as_dict()}),
    }


def _offsets(src: str, where: str, value) -> dict[str, float]:
    if not isinstance(value, dict) or set(value) != set(robot.LEGS):
        raise field_error(src, where, f"expected one value per leg {', '.join(robot.LEGS)}")
    return {leg: number(src, f"{where}.{leg}", value[leg], -1.0, 2.0) % 1.0 for leg in robot.LEGS}


def _own_source(src: str, where: str, raw) -> OwnSource:
    if not isinstance(raw, dict):
        raise field_error(src, where, "expected a mapping with name, frequency_hz, phase_offsets and cycle")
    try:
        cycle = np.array(raw.get("cycle"), dtype=float)
    except (TypeError, ValueError, OverflowError):
        cycle = np.empty(0)
    if cycle.ndim != 2 or cycle.shape[1] != robot.N_JOINTS or cycle.shape[0] < 16:
        raise field_error(src, f"{where}.cycle", f"expected at least 16 rows of {robot.N_JOINTS} joint angles (rad)")
    if not robot.plausible(cycle).all():  # NaN is not plausible either
        raise field_error(src, f"{where}.cycle", "every angle must be finite and inside the joints' range")
    return OwnSource(
        text(src, f"{where}.name", raw.get("name"), 200),
        cycle,
        _offsets(src, f"{where}.phase_offsets", raw.get("phase_offsets")),
        number(src, f"{where}.frequency_hz", raw.get("frequency_hz"), 0.1, 10.0),
    )


STEP_MAX_RAD = 1.0  # a synergy step's every entry, at most: a search's steps are tenths of a radian


def _synergy_step(src: str, where: str, raw) -> SynergyStep:
    if not isinstance(raw, dict):
        raise field_error(src, where, "expected a mapping with S (rows of 8) and Z (8 values), rad")
    parts = []
    for key, rows in (("S", True), ("Z", False)):
        try:
            a = np.array(raw.get(key), dtype=float)
        except (TypeError, ValueError, OverflowError):
            a = np.empty(0)
        if a.ndim != (2 if rows else 1) or a.shape[-1] != robot.N_JOINTS or a.size == 0:
            shape = f"rows of {robot.N_JOINTS} values" if rows else f"{robot.N_JOINTS} values"
            raise field_error(src, f"{where}.{key}", f"expected {shape} (rad)")
        if not (np.abs(a) <= STEP_MAX_RAD).all():  # NaN fails too
            raise field_error(src, f"{where}.{key}", f"every value must be finite, within +-{STEP_MAX_RAD:g} rad")
        parts.append(a)
    return SynergyStep(*parts)


def load_derive_specs(path) -> list[DeriveSpec]:
    """Derive specs from a ``stoch-derive/1`` YAML file (written by stoch-pi reshape, or by hand)."""
    from stoch_pi.fileio import load_yaml

    src = str(path)
    data = load_yaml(path, "derive spec")
    if data.get("format") != DERIVE_FORMAT:
        raise InputError(f"{src}: format: expected {DERIVE_FORMAT!r}, got {data.get('format')!r}")
    items = data.get("derive")
    if not isinstance(items, list) or not items:
        raise InputError(f"{src}: derive: expected a list of derived gaits")
    specs = []
    for i, item in enumerate(items):
        at = f"derive[{i}]"
        if not isinstance(item, dict) or not isinstance(item.get("name"), str):
            raise field_error(src, at, "expected a mapping with at least a name")
        offsets = _offsets(
            src, f"{at}.phase_offsets", item.get("phase_offsets", CANONICAL_PHASE_OFFSETS.get(item["name"]))
        )
        numbers = {
            key: number(src, f"{at}.{key}", item.get(key, getattr(DeriveSpec, key)), *_SPEC_RANGES.get(key, (-10, 10)))
            for key in _SPEC_NUMBERS
        }
        source = None if item.get("source") is None else _own_source(src, f"{at}.source", item["source"])
        step = item.get("synergy_step")
        step = None if step is None else _synergy_step(src, f"{at}.synergy_step", step)
        specs.append(
            DeriveSpec(
                name=item["name"],
                phase_offsets=offsets,
                description=str(item.get("description", "")),
                source=source,
                synergy_step=step,
                **numbers,
            )
        )
    return specs


def shift_columns(cycle: np.ndarray, columns: list[int], shift: float) -> np.ndarray:
    """Delay the given columns of a periodic (N, m) cycle by ``shift`` cycles (fractional allowed)."""
    out = np.array(cycle, dtype=float, copy=True)
    n = cycle.shape[0]
    k = np.arange(n // 2 + 1)
    spectrum = np.fft.rfft(out[:, columns], axis=0) * np.exp(-2j * np.pi * k * shift)[:, None]
    if n % 2 == 0:  # the Nyquist term of a real signal cannot carry a fractional shift: keep its real part
        spectrum[-1] = spectrum[-1].real
    out[:, columns] = np.fft.irfft(spectrum, n=n, axis=0)
    return out


def rephase(cycle: np.ndarray, source: dict[str, float], target: dict[str, float]) -> np.ndarray:
    """The cycle with each leg moved from its source footfall phase to its target phase."""
    out = np.array(cycle, dtype=float, copy=True)
    for leg in robot.LEGS:
        d = (target[leg] - source[leg]) % 1.0
        if d:
            cols = list(robot.leg_columns(leg))
            out[:, cols] = shift_columns(cycle, cols, d)[:, cols]
    return out


def derive_cycle(cycle: np.ndarray, source_offsets: dict[str, float], spec: DeriveSpec) -> np.ndarray:
    """The target cycle Q_s of a derived gait, before it is projected onto the kMPs."""
    shifted = rephase(cycle, source_offsets, spec.phase_offsets)
    mean = shifted.mean(axis=0)
    amp = np.where(robot.IS_HIP, spec.hip_amplitude, spec.knee_amplitude)
    bias = np.where(robot.IS_HIP, spec.hip_bias_rad, spec.knee_bias_rad)
    return mean + bias + amp * (shifted - mean)
