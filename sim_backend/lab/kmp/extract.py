"""The whole offline pipeline: a joint-angle log in, a gait library with derived gaits out."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sim_backend.lab.kmp.compare import resample_cycle
from sim_backend.lab.kmp.cycles import CycleSet, segment_cycles
from sim_backend.lab.kmp.derive import CANONICAL_PHASE_OFFSETS, DeriveSpec, derive_cycle, footfall_phases
from sim_backend.lab.kmp.log import JointLog
from sim_backend.lab.kmp.pca import KmpFit, principal_kmps, synergy
from stoch_pi import robot
from stoch_pi.gait import Gait, GaitLibrary, Kmps, build_table

SPEED_BUDGET = 0.98
"""A derived gait may use 98 % of the servo speed at its nominal frequency (the loader allows 100 %)."""


@dataclass
class Extraction:
    library: GaitLibrary
    fit: KmpFit
    cycles: CycleSet
    estimated_offsets: dict[str, float]  # the footfall phases read from the log (footfall_phases)
    offsets_from: str  # where the logged gait's phase offsets came from: given, canonical, or the log
    notes: list[str] = field(default_factory=list)  # what was changed to make the log a gait, said to the user


def extract_library(
    log: JointLog,
    components: int = 4,
    gait_name: str = "trot",
    source_offsets: dict[str, float] | None = None,
    derive: list[DeriveSpec] | None = None,
    samples: int = 128,
    reference_joint: str = "LF_hip",
    trim: float = 0.15,
    provenance: dict | None = None,
) -> Extraction:
    """kMPs from a log, the logged gait as a synergy over them, and the derived gaits. The logged gait's phase
    offsets: ``source_offsets`` if given, else the canonical ones of ``gait_name``, else read from the log."""
    cycles = segment_cycles(log, samples=samples, reference_joint=reference_joint, trim=trim)
    mean = cycles.mean
    estimated = footfall_phases(mean)
    if source_offsets is not None:
        offsets_from = "given"
    elif gait_name in CANONICAL_PHASE_OFFSETS:
        source_offsets, offsets_from = dict(CANONICAL_PHASE_OFFSETS[gait_name]), "canonical"
    else:
        source_offsets, offsets_from = dict(estimated), "the log"
    fit = principal_kmps(mean, components)
    prov = dict(provenance or {})
    kmps = Kmps(
        P=fit.P,
        cumulative_variance=[float(v) for v in fit.cumulative_variance[:components]],
        provenance={
            **prov,
            "log": log.source,
            "cycles_used": int(cycles.cycles.shape[0]),
            "cycles_rejected": cycles.rejected,
            "reference_joint": reference_joint,
            "trim": trim,
            "cumulative_variance_all": [float(v) for v in fit.cumulative_variance],
        },
    )
    lib = GaitLibrary(kmps=kmps, gaits={}, provenance=prov, source="<extraction>")
    logged = Gait(
        name=gait_name,
        S=fit.S,
        Z=fit.Z,
        frequency_hz=cycles.frequency_hz,
        phase_offsets=dict(source_offsets),
        description=f"{gait_name} extracted from {log.source}",
        reference_cycle=mean,
        provenance={"source": "extracted", "log": log.source},
    )
    build_table(logged, fit.P)  # (what add does first: its speed is known from here)
    notes = [] if logged.peak_speed() <= robot.MAX_JOINT_SPEED_RAD_S else [_slowed_to_fit(logged)]
    lib.add(logged)
    for spec in derive or []:
        lib.add(derived_gait(fit.P, mean, source_offsets, cycles.frequency_hz, spec, gait_name))
    return Extraction(library=lib, fit=fit, cycles=cycles, estimated_offsets=estimated, offsets_from=offsets_from,
                      notes=notes)  # fmt: skip


def _slowed_to_fit(gait: Gait) -> str:
    """A logged cycle faster than the servos allow (measured angles overshoot their commands: the shipped trot's
    telemetry needs 466 deg/s of 461) is kept at the frequency where it fits, ``SPEED_BUDGET`` of the limit, and
    said so: a user's own log must extract."""
    logged_hz, needed = gait.frequency_hz, gait.peak_speed()
    gait.frequency_hz = logged_hz * SPEED_BUDGET * robot.MAX_JOINT_SPEED_RAD_S / needed
    lowered = {"logged_hz": round(logged_hz, 6), "needed_deg_s": round(math.degrees(needed), 1)}
    gait.provenance["frequency_lowered_to_fit_servo_speed"] = lowered
    return (f"the logged {gait.name} at {logged_hz:.3f} Hz needs {math.degrees(needed):.0f} deg/s, over the servos' "
            f"{math.degrees(robot.MAX_JOINT_SPEED_RAD_S):.0f}: kept at {gait.frequency_hz:.3f} Hz, where it needs "
            f"{SPEED_BUDGET * 100:.0f} % of it")  # fmt: skip


def derived_gait(
    P: np.ndarray,
    source_cycle: np.ndarray,
    source_offsets: dict[str, float],
    source_frequency_hz: float,
    spec: DeriveSpec,
    source_name: str,
) -> Gait:
    """One derived gait: the modified cycle projected onto the shared kMPs (the spec's own source cycle, where
    it brings one, in place of the library's source gait)."""
    if spec.source is not None:
        own = spec.source
        source_cycle, source_offsets = resample_cycle(own.cycle, P.shape[0]), own.phase_offsets
        source_frequency_hz, source_name = own.frequency_hz, own.name
    target = derive_cycle(source_cycle, source_offsets, spec)
    if spec.synergy_step is not None:
        target = target + spec.synergy_step.cycle(P)
    S, Z = synergy(P, target)
    gait = Gait(
        name=spec.name,
        S=S,
        Z=Z,
        frequency_hz=source_frequency_hz * spec.frequency_scale,
        phase_offsets=dict(spec.phase_offsets),
        description=spec.description or f"{spec.name} derived from {source_name} by phase shifts",
        reference_cycle=target,
        provenance={"source": f"derived from {source_name}", **spec.as_record()},
    )
    # Re-projection changes the joint rates; a derived gait slows down rather than outrun the servos.
    build_table(gait, P)
    budget = SPEED_BUDGET * robot.MAX_JOINT_SPEED_RAD_S
    if gait.peak_speed() > budget:
        gait.frequency_hz *= budget / gait.peak_speed()
        gait.provenance["frequency_lowered_to_fit_servo_speed"] = True
    return gait
