"""The gait library's file: reading it (every field validated) and writing it.

File format ``stoch-gaits/2`` (YAML, angles in rad, frequency in Hz, phase in cycles, rates in deg/s)::

    format: stoch-gaits/2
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
        turning:                  # optional (steering): synergies over the same kMPs, found in simulation
          left:                   # u > 0
            arc:  {S: [[8] x n_c], frequency_scale: 1.0}  # u = +0.5: turning while walking on
            spin: {S: [[8] x n_c], frequency_scale: 1.0}  # u = +1: turning on the spot
          right: {arc: {...}, spin: {...}}                 # u < 0
          response: {u: [-1 .. 1], yaw_rate_deg_s: [..], speed_mps: [..]}  # measured, speed scale 1
          at_cadences: {frequency_scale: [0.7, 0.85], yaw_rate_deg_s: [[..]], speed_mps: [[..]]}  # optional, same u
          max_yaw_rate_deg_s: 20  # turn commands are capped here
          provenance: {...}
        speed_curve: {frequency_scale: [..], speed_mps: [..], provenance: {...}}  # optional, measured
        measured:                 # optional: how it walks in simulation, through the whole runtime
          nominal: {seconds: 60, speed_mps: 0.7, fell: false}
          randomised: {trials: 20, seconds: 20, median_mps: .., worst_mps: .., falls: 0, backwards: 0}
          provenance: {...}
        provenance: {...}
    provenance: {...}

``stoch-gaits/1`` files (no steering) still load; their gaits cannot be steered.

Loading validates everything and names the file, the gait and the field of the first problem.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from stoch_pi import robot
from stoch_pi.errors import field_error
from stoch_pi.fileio import dump_yaml, load_yaml, write_atomic
from stoch_pi.gait import Gait, GaitLibrary, Kmps, Measured, SpeedCurve, Synergy, Turning, TurnSide, check_motion
from stoch_pi.validate import number, one_of, text

FORMAT = "stoch-gaits/2"
FORMATS = ("stoch-gaits/1", FORMAT)  # every format this version reads
MIN_FREQUENCY_HZ = 0.05
MAX_FREQUENCY_HZ = 10.0


def save_library(lib: GaitLibrary, path: str | os.PathLike) -> Path:
    """Write the library atomically as ``stoch-gaits/2`` YAML."""
    return write_atomic(path, dump_yaml(library_to_dict(lib)), header=f"# stoch-pi gait library ({FORMAT})\n")


def library_to_dict(lib: GaitLibrary) -> dict[str, Any]:
    return {
        "format": FORMAT,
        "units": {"angles": "rad", "frequency": "Hz", "phase": "cycles"},
        "joints": list(robot.JOINTS),
        "kmps": {
            "samples": lib.kmps.samples,
            "components": lib.kmps.components,
            "cumulative_variance": [_num(v) for v in lib.kmps.cumulative_variance],
            "P": _rows(lib.kmps.P),
            "provenance": lib.kmps.provenance,
        },
        "gaits": {g.name: _gait_to_dict(g) for g in lib.gaits.values()},
        "provenance": lib.provenance,
    }


def _num(x: float) -> float:
    return float(f"{float(x):.9g}")


def _rows(a: np.ndarray) -> list:
    a = np.atleast_2d(a)
    return [[_num(v) for v in row] for row in a]


def as_stored(a: np.ndarray) -> np.ndarray:
    """``a`` at the precision the file keeps (9 significant digits). Measure what will be stored: the simulated
    gaits are chaotic enough that a synergy rounded to 9 digits turned 12.3 deg/s where the unrounded one 9.7."""
    return np.array(_rows(a)).reshape(np.shape(a))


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
    if g.turning is not None:
        t = g.turning
        d["turning"] = {
            **{side: {knot: {"S": _rows(k.S), "frequency_scale": _num(k.frequency_scale)}
                      for knot, k in (("arc", ts.arc), ("spin", ts.spin))}
               for side, ts in (("left", t.left), ("right", t.right))},
            "response": {"u": [_num(v) for v in t.response_u],
                         "yaw_rate_deg_s": [_num(v) for v in t.response_yaw_rate_deg_s],
                         "speed_mps": [_num(v) for v in t.response_speed_mps]},
            "max_yaw_rate_deg_s": _num(t.max_yaw_rate_deg_s),
            "provenance": t.provenance,
        }  # fmt: skip
        if t.cadence_scales:
            d["turning"]["at_cadences"] = {
                "frequency_scale": [_num(v) for v in t.cadence_scales],
                "yaw_rate_deg_s": [[_num(v) for v in r] for r in t.cadence_yaw_rate_deg_s],
                "speed_mps": [[_num(v) for v in r] for r in t.cadence_speed_mps],
            }
    if g.speed_curve is not None:
        c = g.speed_curve
        d["speed_curve"] = {"frequency_scale": [_num(v) for v in c.frequency_scale],
                            "speed_mps": [_num(v) for v in c.speed_mps], "provenance": c.provenance}  # fmt: skip
    if g.measured is not None:
        d["measured"] = measured_to_dict(g.measured)
    d["provenance"] = g.provenance
    return d


def measured_to_dict(m: Measured) -> dict[str, Any]:
    return {
        "nominal": {"seconds": _num(m.nominal_seconds), "speed_mps": _num(m.nominal_mps),
                    "fell": m.nominal_fell},
        "randomised": {"trials": m.trials, "seconds": _num(m.trial_seconds),
                       "median_mps": _num(m.median_mps), "worst_mps": _num(m.worst_mps),
                       "falls": m.falls, "backwards": m.backwards},
        "provenance": m.provenance,
    }  # fmt: skip


# ---------------------------------------------------------------------------------------------- loading


def load_library(path: str | os.PathLike) -> GaitLibrary:
    """Load and validate a gait library; every problem is one InputError naming file, gait and field."""
    src = str(path)
    data = load_yaml(path, "gait library")
    if data.get("format") not in FORMATS:
        raise field_error(src, "format", f"expected one of {', '.join(FORMATS)}, got {data.get('format')!r}")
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
        check_motion(gait, src)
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
        turning=_parse_turning(src, f"{where}.turning", raw.get("turning"), kmps, order),
        speed_curve=_parse_speed_curve(src, f"{where}.speed_curve", raw.get("speed_curve")),
        measured=_parse_measured(src, f"{where}.measured", raw.get("measured")),
        provenance=_mapping(raw.get("provenance")),
    )


def _increasing(src: str, where: str, raw: Any, lo: float, hi: float, least: int = 2) -> list[float]:
    a = _matrix(src, where, raw, (None,))
    if not (least <= a.size <= 64 and np.all(np.diff(a) > 0) and a[0] >= lo and a[-1] <= hi):
        raise field_error(src, where, f"expected {least}..64 strictly increasing values in {lo:g}..{hi:g}")
    return [float(v) for v in a]


def _parse_turning(src: str, where: str, raw: Any, kmps: Kmps, order: np.ndarray) -> Turning | None:
    if raw is None:
        return None
    if not isinstance(raw, dict):
        raise field_error(src, where, "expected a mapping with left, right, response, max_yaw_rate_deg_s")
    sides = {}
    for side in ("left", "right"):
        ts = raw.get(side)
        if not isinstance(ts, dict):
            raise field_error(src, f"{where}.{side}", "expected a mapping with arc and spin")
        knots = []
        for knot in ("arc", "spin"):
            at = f"{where}.{side}.{knot}"
            k = ts.get(knot)
            if not isinstance(k, dict):
                raise field_error(src, at, "expected a mapping with S and frequency_scale")
            S = _matrix(src, f"{at}.S", k.get("S"), (kmps.components, robot.N_JOINTS))[:, order]
            knots.append(
                Synergy(S, float(number(src, f"{at}.frequency_scale", k.get("frequency_scale", 1.0), 0.3, 1.5)))
            )
        sides[side] = TurnSide(*knots)
    resp = raw.get("response")
    if not isinstance(resp, dict):
        raise field_error(src, f"{where}.response", "expected a mapping with u, yaw_rate_deg_s, speed_mps")
    u = _increasing(src, f"{where}.response.u", resp.get("u"), -1.0, 1.0)
    if u[0] != -1.0 or u[-1] != 1.0 or 0.0 not in u:
        raise field_error(src, f"{where}.response.u", "must run from -1 to 1 through 0")
    yaw = _matrix(src, f"{where}.response.yaw_rate_deg_s", resp.get("yaw_rate_deg_s"), (len(u),))
    speed = _matrix(src, f"{where}.response.speed_mps", resp.get("speed_mps"), (len(u),))
    if not (np.all(np.abs(yaw) <= 360.0) and np.all(np.abs(speed) <= 5.0)):
        raise field_error(src, f"{where}.response", "yaw rates must be within -360..360 deg/s, speeds within -5..5 m/s")
    turning = Turning(sides["left"], sides["right"], u, [float(v) for v in yaw], [float(v) for v in speed], 0.0,
                      _mapping(raw.get("provenance")), *_parse_cadences(src, f"{where}.at_cadences",
                                                                        raw.get("at_cadences"), len(u)))  # fmt: skip
    limit = min(turning.left_peak[1], turning.right_peak[1])  # what the runtime can ask of the gait both ways
    turning.max_yaw_rate_deg_s = float(number(src, f"{where}.max_yaw_rate_deg_s", raw.get("max_yaw_rate_deg_s"), 0.0,
                                              limit))  # fmt: skip
    return turning


def _parse_cadences(src: str, where: str, raw: Any, n_u: int) -> tuple[list, list, list]:
    """The turning response at slower cadences (optional: older libraries predict ``vel`` from the response at
    speed scale 1 alone)."""
    if raw is None:
        return [], [], []
    if not isinstance(raw, dict):
        raise field_error(src, where, "expected a mapping with frequency_scale, yaw_rate_deg_s, speed_mps")
    scales = _increasing(src, f"{where}.frequency_scale", raw.get("frequency_scale"), 0.1, 0.999, least=1)
    yaw = _matrix(src, f"{where}.yaw_rate_deg_s", raw.get("yaw_rate_deg_s"), (len(scales), n_u))
    speed = _matrix(src, f"{where}.speed_mps", raw.get("speed_mps"), (len(scales), n_u))
    if not (np.all(np.abs(yaw) <= 360.0) and np.all(np.abs(speed) <= 5.0)):
        raise field_error(src, where, "yaw rates must be within -360..360 deg/s, speeds within -5..5 m/s")
    return scales, yaw.tolist(), speed.tolist()


def _parse_speed_curve(src: str, where: str, raw: Any) -> SpeedCurve | None:
    if raw is None:
        return None
    if not isinstance(raw, dict):
        raise field_error(src, where, "expected a mapping with frequency_scale and speed_mps")
    scale = _increasing(src, f"{where}.frequency_scale", raw.get("frequency_scale"), 0.1, 3.0)
    speed = _matrix(src, f"{where}.speed_mps", raw.get("speed_mps"), (len(scale),))
    if not np.all(np.abs(speed) <= 5.0):
        raise field_error(src, f"{where}.speed_mps", "speeds must be within -5..5 m/s")
    return SpeedCurve(scale, [float(v) for v in speed], _mapping(raw.get("provenance")))


def _parse_measured(src: str, where: str, raw: Any) -> Measured | None:
    if raw is None:
        return None
    nominal, rand = (raw.get(k) if isinstance(raw, dict) else None for k in ("nominal", "randomised"))
    if not isinstance(nominal, dict) or not isinstance(rand, dict):
        raise field_error(src, where, "expected a mapping with nominal and randomised")
    n, r = f"{where}.nominal", f"{where}.randomised"
    trials = int(number(src, f"{r}.trials", rand.get("trials"), 1, 10_000, integer=True))
    counts = [int(number(src, f"{r}.{k}", rand.get(k), 0, trials, integer=True)) for k in ("falls", "backwards")]
    return Measured(
        nominal_seconds=number(src, f"{n}.seconds", nominal.get("seconds"), 0.1, 86_400.0),
        nominal_mps=number(src, f"{n}.speed_mps", nominal.get("speed_mps"), -5.0, 5.0),
        nominal_fell=one_of(src, f"{n}.fell", nominal.get("fell"), (True, False)),
        trials=trials,
        trial_seconds=number(src, f"{r}.seconds", rand.get("seconds"), 0.1, 86_400.0),
        median_mps=number(src, f"{r}.median_mps", rand.get("median_mps"), -5.0, 5.0),
        worst_mps=number(src, f"{r}.worst_mps", rand.get("worst_mps"), -5.0, 5.0),
        falls=counts[0],
        backwards=counts[1],
        provenance=_mapping(raw.get("provenance")),
    )
