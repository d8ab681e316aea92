import re
from dataclasses import replace

import numpy as np
import pytest

from sim_backend.lab.kmp.compare import compare_kmps, similarity
from sim_backend.lab.kmp.derive import CANONICAL_PHASE_OFFSETS, DeriveSpec, rephase, shift_columns
from sim_backend.lab.kmp.extract import extract_library
from sim_backend.lab.kmp.log import check_log
from sim_backend.lab.kmp.synthetic import synthetic_log, true_kmps
from stoch_pi import robot
from stoch_pi.errors import InputError
from tests.conftest import needs_scipy

pytestmark = needs_scipy  # the kMP pipeline: the analysis extra


def _log(s):
    return check_log(s.t, s.q, list(robot.JOINTS), "synthetic")


def test_a_known_synergy_is_recovered_from_a_noisy_drifting_log_with_transients(synth):
    ex = extract_library(_log(synth), components=4)
    fit, lib = ex.fit, ex.library
    assert fit.cumulative_variance[3] >= 0.999
    # reconstruction error of the mean cycle is below the per-sample noise level
    ref = lib["trot"].reference_cycle
    rms = np.sqrt(np.mean((lib.kmps.P @ fit.S + fit.Z - ref) ** 2))
    assert rms < synth.noise_rad
    # S up to the sign of each component (the inf-norm scale of a sampled sine is within 0.1 % of 1)
    assert np.allclose(np.abs(fit.S), np.abs(synth.S), atol=0.01 * np.abs(synth.S).max())
    # and the kMPs are the true primitives (up to sign and the phase origin)
    truth = true_kmps(np.arange(128) / 128)
    for sim in compare_kmps(lib.kmps.P, truth):
        assert sim.covariance > 0.999
    # the gait frequency is the log's mean frequency (2 Hz, drifting +-3 %)
    assert abs(lib["trot"].frequency_hz - 2.0) < 0.06


def test_pca_orders_components_and_normalises_each_kmp_to_infinity_norm_one(synth):
    fit = extract_library(_log(synth)).fit
    assert np.all(np.diff(fit.eigenvalues) <= 1e-15)
    assert np.allclose(np.abs(fit.P).max(axis=0), 1.0)
    assert np.allclose(fit.P.max(axis=0), 1.0)  # the sign convention: the largest sample is +1


def test_fewer_components_explain_less_and_reconstruct_worse(synth):
    fit = extract_library(_log(synth), components=4).fit
    assert 0.5 < fit.cumulative_variance[0] < fit.cumulative_variance[1] < fit.cumulative_variance[2] < 0.999


@pytest.mark.parametrize("gait", ["walk", "pace", "bound", "gallop"])
def test_derived_gaits_have_the_intended_phase_lags(synth, gait):
    """Each leg of the derived gait (after projection onto the kMPs) lags the same leg of the source gait
    by the change of its footfall phase."""
    lib = extract_library(_log(synth), derive=[DeriveSpec.canonical(gait)]).library
    n = lib.kmps.samples
    grid = np.arange(n) / n
    source, derived = lib["trot"].q_many(grid), lib[gait].q_many(grid)
    for leg in robot.LEGS:
        want = (CANONICAL_PHASE_OFFSETS[gait][leg] - CANONICAL_PHASE_OFFSETS["trot"][leg] + 0.5) % 1.0 - 0.5
        for col in robot.leg_columns(leg):
            s = similarity(derived[:, col], source[:, col])
            assert s.covariance > 0.999 and s.sign == 1
            assert abs(((s.delay - want + 0.5) % 1.0) - 0.5) < 0.005, (leg, s.delay, want)


def test_fractional_shift_is_exact_for_a_band_limited_cycle():
    x = np.arange(100) / 100
    y = np.stack([np.sin(2 * np.pi * x), np.cos(4 * np.pi * x)], 1)
    shifted = shift_columns(y, [0, 1], 0.123)
    expect = np.stack([np.sin(2 * np.pi * (x - 0.123)), np.cos(4 * np.pi * (x - 0.123))], 1)
    assert np.allclose(shifted, expect, atol=1e-12)


def test_rephasing_to_the_same_offsets_changes_nothing(synth):
    cyc = extract_library(_log(synth)).library["trot"].reference_cycle
    off = CANONICAL_PHASE_OFFSETS["trot"]
    assert np.array_equal(rephase(cyc, off, off), cyc)


def test_similarity_reports_delay_and_sign():
    x = np.arange(200) / 200
    a = np.sin(2 * np.pi * x) + 0.2 * np.sin(6 * np.pi * x)
    b = -(np.sin(2 * np.pi * (x - 0.1)) + 0.2 * np.sin(6 * np.pi * (x - 0.1)))
    s = similarity(b, a)
    assert s.covariance > 0.999 and s.sign == -1
    # an inverted copy with this shape also matches half a cycle away from the true delay; the larger wins
    s2 = similarity(-b, a)
    assert s2.sign == 1 and abs(s2.delay - 0.1) < 1e-3


@pytest.mark.parametrize("harmonic", [2, 3, 4])
def test_the_cycle_is_the_fundamental_when_a_harmonic_carries_most_of_the_power(harmonic):
    """A learned gallop's third harmonic has five times the power of its 1.70 Hz fundamental, and taking the
    period from the lowest line with a fifth of the strongest's power cut its log's cycles at 2.55 Hz. Here the
    fundamental has 6 % of the power."""
    from sim_backend.lab.kmp.cycles import segment_cycles

    rng = np.random.default_rng(harmonic)
    t = np.arange(4800) / 100.0
    w = 2.0 * np.pi * 1.7 * t[:, None]
    q = 0.06 * np.sin(w + rng.uniform(0, 2 * np.pi, 8)) + 0.24 * np.sin(harmonic * w + rng.uniform(0, 2 * np.pi, 8))
    q += rng.normal(0.0, 0.002, q.shape)
    cycles = segment_cycles(check_log(t, q, list(robot.JOINTS), "harmonic"))
    assert cycles.frequency_hz == pytest.approx(1.7, rel=1e-3)
    assert cycles.rejected == 0


def test_a_log_with_too_few_cycles_is_rejected_clearly():
    s = synthetic_log(steps=300, rate_hz=100.0, frequency_hz=0.5, ramp_s=0)
    with pytest.raises(InputError, match="usable gait cycles"):
        extract_library(_log(s))


def test_a_still_log_is_rejected_clearly():
    t = np.arange(1000) / 100
    with pytest.raises(InputError, match="do not move"):
        extract_library(check_log(t, np.zeros((1000, 8)), list(robot.JOINTS)))


@pytest.mark.parametrize(
    ("t", "q", "joints", "match"),
    [
        (np.arange(10.0), np.zeros((10, 7)), list(robot.JOINTS)[:7], "joints must be the 8 joints"),
        (np.arange(10.0), np.zeros((9, 8)), list(robot.JOINTS), "shape"),
        (np.arange(10.0), np.full((10, 8), np.nan), list(robot.JOINTS), "NaN"),
        (np.zeros(10), np.zeros((10, 8)), list(robot.JOINTS), "strictly increasing"),
        (np.arange(10.0), np.zeros((10, 8)), [*robot.JOINTS[:7], "tail"], "joints must be"),
    ],
)
def test_bad_logs_are_rejected_with_the_reason(t, q, joints, match):
    with pytest.raises(InputError, match=match):
        check_log(t, q, joints, "bad.npz")


def test_columns_are_reordered_to_the_joint_order(synth):
    perm = list(reversed(robot.JOINTS))
    idx = [robot.JOINTS.index(j) for j in perm]
    log = check_log(synth.t, synth.q[:, idx], perm)
    assert np.array_equal(log.q, synth.q)


def test_the_one_hour_log_extracts(benchmark=None):
    s = synthetic_log(steps=720_000, rate_hz=200.0, seed=1)
    ex = extract_library(_log(s))
    assert ex.cycles.cycles.shape[0] > 4000 and ex.fit.cumulative_variance[3] > 0.999


def test_footfall_phases_are_read_from_the_log(synth):
    """Each hip's delay behind LF's at the fundamental, against the synthetic log's own S (sin and cos rows)."""
    from sim_backend.lab.kmp.derive import footfall_phases

    ex = extract_library(_log(synth), gait_name="unknown-gait")
    hips = {leg: robot.leg_columns(leg)[0] for leg in robot.LEGS}
    angle = {leg: np.arctan2(-synth.S[0, j], synth.S[1, j]) for leg, j in hips.items()}  # a·sin + b·cos
    for leg in robot.LEGS:
        want = ((angle["LF"] - angle[leg]) / (2 * np.pi)) % 1.0
        got = ex.estimated_offsets[leg]
        assert abs(((got - want + 0.5) % 1.0) - 0.5) <= 0.006, (leg, got, want)
    assert ex.offsets_from == "the log" and ex.library["unknown-gait"].phase_offsets == ex.estimated_offsets
    # a cycle rephased to a gait's offsets reads back as them, against the same cycle with every leg in phase
    # (the synthetic legs have phases of their own: a random S)
    canonical = CANONICAL_PHASE_OFFSETS
    cycle = extract_library(_log(synth)).library["trot"].reference_cycle
    base = footfall_phases(rephase(cycle, canonical["trot"], canonical["pronk"]))
    for gait, offsets in canonical.items():
        found = footfall_phases(rephase(cycle, canonical["trot"], offsets))
        for leg in robot.LEGS:
            shift = (found[leg] - base[leg]) % 1.0
            assert abs(((shift - offsets[leg] + 0.5) % 1.0) - 0.5) <= 0.011, (gait, leg, found, base)


def test_kmps_are_paired_by_best_match_not_by_index(synthetic_library):
    from sim_backend.lab.kmp.paper import best_match

    P = synthetic_library.kmps.P
    swapped = P[:, [0, 2, 1, 3]] * np.array([1.0, -1.0, 1.0, 1.0])  # 2 and 3 swapped, one inverted
    pairs = best_match(P, swapped)
    assert [(i, j) for i, j, _ in pairs] == [(0, 0), (1, 2), (2, 1), (3, 3)]
    assert all(s.covariance == pytest.approx(1.0) for *_, s in pairs)
    assert [s.sign for *_, s in pairs] == [1, 1, -1, 1]


def test_the_paper_tables_are_written_from_the_libraries(tmp_path):
    from sim_backend.lab.kmp.synthetic import synthetic_log
    from stoch_pi.cli import main

    paths = {}
    for seed, name in ((3, "trot"), (4, "pace"), (5, "bound")):
        s = synthetic_log(steps=2400, rate_hz=100.0, seed=seed)
        log = tmp_path / f"{name}.npz"
        np.savez(log, t=s.t, q=s.q, joints=np.array(robot.JOINTS))
        paths[name] = tmp_path / f"{name}.yaml"
        assert main(["kmp", "extract", str(log), "--components", "4", "--out", str(paths[name])]) == 0
    out = tmp_path / "paper"
    args = ["kmp", "paper", str(paths["trot"]), *(a for g in paths for a in (f"--{g}", str(paths[g])))]
    assert main([*args, "--out", str(out)]) == 0
    md = (out / "paper.md").read_text()
    for needed in (
        "| 1 | 88.9 % |",
        "| RT-RP | 1 |",
        "| RP-RB | 4 |",
        "| bound | 0.55 |",
        "| trot | 0.60 | not measured",
    ):
        assert needed in md, needed
    assert (out / "variance.png").stat().st_size > 0 and (out / "kmp_matches.png").stat().st_size > 0


def _modified_trot_spec(tmp_path, source_offsets):
    from sim_backend.lab.kmp.derive import spec_to_dict
    from stoch_pi.fileio import dump_yaml

    spec = DeriveSpec("trot-long", dict(source_offsets), frequency_scale=0.9, hip_amplitude=1.3, knee_bias_rad=0.05)
    path = tmp_path / "trot-long.yaml"
    path.write_text(dump_yaml({"format": "stoch-derive/1", "derive": [spec_to_dict(spec)]}))
    return path


def test_kmp_derive_adds_a_reshaped_gait_as_extract_would_and_keeps_the_rest(tmp_path, synth_npz):
    """A modified trot added to a saved library by `kmp derive` is the gait `kmp extract --derive-spec` makes
    (to the file's precision); every other gait of the library is saved as it was."""
    from stoch_pi.cli import main
    from stoch_pi.gait_file import load_library

    plain, both, added = tmp_path / "plain.yaml", tmp_path / "both.yaml", tmp_path / "added.yaml"
    assert main(["kmp", "extract", str(synth_npz), "--derive", "walk", "--out", str(plain)]) == 0
    spec = _modified_trot_spec(tmp_path, load_library(plain)["trot"].phase_offsets)
    assert main(["kmp", "extract", str(synth_npz), "--derive", "walk", "--derive-spec", str(spec), "--out",
                 str(both)]) == 0  # fmt: skip
    assert main(["kmp", "derive", str(plain), "--derive-spec", str(spec), "--out", str(added)]) == 0
    a, b, before = load_library(added), load_library(both), load_library(plain)
    assert a.names() == ["trot", "walk", "trot-long"]
    new, ref = a["trot-long"], b["trot-long"]
    assert new.frequency_hz == pytest.approx(ref.frequency_hz, rel=1e-9)
    np.testing.assert_allclose(new.S, ref.S, atol=1e-7)
    np.testing.assert_allclose(new.Z, ref.Z, atol=1e-7)
    assert new.phase_offsets == before["trot"].phase_offsets  # a reshaped trot keeps the trot's footfalls
    assert not np.allclose(new.S, before["trot"].S)  # and is not the trot
    for name in ("trot", "walk"):
        np.testing.assert_array_equal(a[name].S, before[name].S)
        assert a[name].frequency_hz == before[name].frequency_hz


def test_kmp_derive_refuses_to_replace_its_source_and_moves_nothing(tmp_path, synth_npz):
    from stoch_pi.cli import main
    from stoch_pi.fileio import dump_yaml

    lib = tmp_path / "lib.yaml"
    assert main(["kmp", "extract", str(synth_npz), "--out", str(lib)]) == 0
    before = lib.read_bytes()
    spec = tmp_path / "bad.yaml"
    spec.write_text(dump_yaml({"format": "stoch-derive/1", "derive": [{"name": "trot", "hip_amplitude": 1.2}]}))
    assert main(["kmp", "derive", str(lib), "--derive-spec", str(spec), "--out", str(lib)]) == 2
    assert main(["kmp", "derive", str(lib), "--derive-spec", str(spec), "--source", "nope", "--out", str(lib)]) == 2
    assert lib.read_bytes() == before


def test_reshaping_the_source_gait_keeps_its_footfalls_within_the_narrowed_ranges(synthetic_library):
    from sim_backend.lab.reshape import ReshapeProblem

    trot = synthetic_library["trot"]
    args = (synthetic_library.kmps.P, trot.reference_cycle, trot.phase_offsets, trot.frequency_hz, "trot", "trot", 1.0)
    problem = ReshapeProblem(*args, "trot-high", {"knee_amplitude": (1.2, 1.6)})
    assert problem.lower[2] == 1.2 and problem.start()[2] == 1.2  # the start is moved inside the range
    x = np.clip(np.random.default_rng(0).uniform(problem.lower, problem.upper), problem.lower, problem.upper)
    spec = problem.decode(x)
    assert spec.name == "trot-high" and spec.phase_offsets == trot.phase_offsets
    assert spec.knee_amplitude >= 1.2
    for bad in ({"knee_amplitude": (1.2, 1.9)}, {"RF": (0.0, 0.1)}, {"hip_amplitude": (float("nan"), 1.0)}):
        with pytest.raises(InputError):
            ReshapeProblem(*args, "trot-high", bad)


def _own_trot_source(library):
    from sim_backend.lab.kmp.derive import OwnSource

    trot = library["trot"]
    return OwnSource("trot, carried", trot.reference_cycle, dict(trot.phase_offsets), trot.frequency_hz)


def test_a_spec_that_carries_the_source_cycle_derives_what_the_library_source_does(synthetic_library):
    from sim_backend.lab.kmp.extract import derived_gait

    trot, P = synthetic_library["trot"], synthetic_library.kmps.P
    plain = DeriveSpec.canonical("bound")
    carried = DeriveSpec.canonical("bound")
    carried.source = _own_trot_source(synthetic_library)
    a = derived_gait(P, trot.reference_cycle, trot.phase_offsets, trot.frequency_hz, plain, "trot")
    elsewhere = np.roll(trot.reference_cycle, 7, axis=0)  # a library source that the carried one must override
    b = derived_gait(P, elsewhere, CANONICAL_PHASE_OFFSETS["pace"], 9.0, carried, "trot")
    assert np.allclose(a.S, b.S) and np.allclose(a.Z, b.Z) and a.frequency_hz == b.frequency_hz
    assert b.provenance["source"] == "derived from trot, carried" and b.provenance["source_cycle"] == "trot, carried"


def test_a_carried_source_survives_the_spec_file_and_bad_ones_are_one_line(tmp_path, synthetic_library):
    from sim_backend.lab.kmp.derive import load_derive_specs, spec_to_dict
    from stoch_pi.fileio import dump_yaml

    spec = DeriveSpec.canonical("bound")
    spec.source = _own_trot_source(synthetic_library)
    path = tmp_path / "bound.yaml"
    path.write_text(dump_yaml({"format": "stoch-derive/1", "derive": [spec_to_dict(spec)]}))
    (loaded,) = load_derive_specs(path)
    assert np.allclose(loaded.source.cycle, spec.source.cycle, rtol=1e-8, atol=1e-12)
    assert loaded.source.phase_offsets == spec.source.phase_offsets and loaded.source.name == "trot, carried"
    good = spec_to_dict(spec)["source"]
    nan_row = [[float("nan")] * 8, *good["cycle"][1:]]
    nan_leg = {**good["phase_offsets"], "RH": float("nan")}
    narrow, short = [row[:7] for row in good["cycle"]], good["cycle"][:8]
    for field, bad in [("cycle", nan_row), ("cycle", narrow), ("cycle", short), ("frequency_hz", 0.0),
                       ("phase_offsets", {"LF": 0.0}), ("phase_offsets", nan_leg)]:  # fmt: skip
        broken = {**spec_to_dict(spec), "source": {**good, field: bad}}
        path.write_text(dump_yaml({"format": "stoch-derive/1", "derive": [broken]}))
        with pytest.raises(InputError, match=rf"derive\[0\]\.source\.{field}") as err:
            load_derive_specs(path)
        assert "\n" not in str(err.value) and str(path) in str(err.value)


BAD_SPEC_VALUES = [("hip_amplitude", float("nan")), ("frequency_scale", 5.0), ("knee_bias_rad", True),
                   ("phase_offsets", {"LF": 0.0, "RF": "x"})]  # fmt: skip


@pytest.mark.parametrize(("field", "bad"), BAD_SPEC_VALUES)
def test_a_bad_number_in_a_derive_spec_is_one_line(tmp_path, field, bad):
    from sim_backend.lab.kmp.derive import load_derive_specs, spec_to_dict
    from stoch_pi.fileio import dump_yaml

    path = tmp_path / "spec.yaml"
    path.write_text(
        dump_yaml({"format": "stoch-derive/1", "derive": [{**spec_to_dict(DeriveSpec.canonical("walk")), field: bad}]})
    )
    with pytest.raises(InputError, match=rf"^{re.escape(str(path))}: derive\[0\]\.{field}"):
        load_derive_specs(path)


def test_a_cycle_is_aligned_to_the_start_the_kmps_reproduce():
    from sim_backend.lab.kmp.derive import aligned_to
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library

    lib = load_library(default_gait_library())  # learned kMPs: their span is not shift-invariant (a sine's is)
    P = lib.kmps.P
    in_span = lib["bound"].q_many(np.arange(P.shape[0]) / P.shape[0])  # exactly P·S + Z

    def lost(c):
        d = c - c.mean(axis=0)
        return float(np.sum((d - P @ np.linalg.pinv(P) @ d) ** 2))

    rolled = np.roll(in_span, 37, axis=0)
    aligned = aligned_to(P, rolled)
    assert lost(aligned) < 1e-9 * lost(rolled)
    assert any(np.allclose(aligned, np.roll(in_span, k, axis=0)) for k in range(P.shape[0]))


def test_reshaping_from_a_carried_cycle_puts_it_in_every_spec(synthetic_library):
    from sim_backend.lab.reshape import ReshapeProblem

    own = _own_trot_source(synthetic_library)
    problem = ReshapeProblem(synthetic_library.kmps.P, own.cycle, own.phase_offsets, own.frequency_hz, own.name,
                             "bound", 1.0, own_source=own)  # fmt: skip
    spec = problem.decode(problem.start())
    assert spec.source is own and spec.phase_offsets == CANONICAL_PHASE_OFFSETS["bound"]


def test_reshaping_about_a_carried_cycles_own_footfalls_starts_at_them_and_stays_within_a_tenth(synthetic_library):
    from sim_backend.lab.reshape import ReshapeProblem

    own = _own_trot_source(synthetic_library)
    own = replace(own, phase_offsets={"LF": 0.0, "RF": 0.1, "LH": 0.61, "RH": 0.71})  # a learned gallop's
    problem = ReshapeProblem(synthetic_library.kmps.P, own.cycle, own.phase_offsets, own.frequency_hz, own.name,
                             "gallop", 1.0, own_source=own, own_footfalls=True)  # fmt: skip
    assert problem.decode(problem.start()).phase_offsets == own.phase_offsets
    furthest = problem.decode(problem.upper).phase_offsets
    assert furthest == pytest.approx({"LF": 0.0, "RF": 0.2, "LH": 0.71, "RH": 0.81})  # canonical: LH 0.6 at most


def _step(components, seed=0):
    from sim_backend.lab.kmp.derive import SynergyStep

    rng = np.random.default_rng(seed)
    return SynergyStep(rng.uniform(-0.05, 0.05, (components, 8)), rng.uniform(-0.05, 0.05, 8))


def test_a_synergy_step_moves_the_derived_synergy_by_exactly_itself(synthetic_library):
    from sim_backend.lab.kmp.extract import derived_gait

    trot, P = synthetic_library["trot"], synthetic_library.kmps.P
    args = (P, trot.reference_cycle, trot.phase_offsets, trot.frequency_hz)
    plain = derived_gait(*args, DeriveSpec.canonical("bound"), "trot")
    stepped = DeriveSpec.canonical("bound")
    stepped.synergy_step = step = _step(P.shape[1])
    moved = derived_gait(*args, stepped, "trot")
    assert np.allclose(moved.S, plain.S + step.S, atol=1e-12) and np.allclose(moved.Z, plain.Z + step.Z, atol=1e-12)
    assert moved.provenance["synergy_step_max_rad"] == round(float(np.abs(step.S).max()), 4)
    stepped.synergy_step = _step(P.shape[1] + 1)  # made for a library of more kMPs
    with pytest.raises(InputError, match="synergy step over 5 kMPs cannot apply to a library of 4"):
        derived_gait(*args, stepped, "trot")


def test_a_synergy_step_survives_the_spec_file_and_bad_ones_are_one_line(tmp_path):
    from sim_backend.lab.kmp.derive import load_derive_specs, spec_to_dict
    from stoch_pi.fileio import dump_yaml

    spec = DeriveSpec.canonical("bound")
    spec.synergy_step = _step(4)
    path = tmp_path / "bound.yaml"
    path.write_text(dump_yaml({"format": "stoch-derive/1", "derive": [spec_to_dict(spec)]}))
    (loaded,) = load_derive_specs(path)
    assert np.allclose(loaded.synergy_step.S, spec.synergy_step.S, rtol=1e-8, atol=1e-12)
    assert np.allclose(loaded.synergy_step.Z, spec.synergy_step.Z, rtol=1e-8, atol=1e-12)
    good = spec_to_dict(spec)["synergy_step"]
    nan_S = [[float("nan")] * 8, *good["S"][1:]]
    for field, bad in [("S", nan_S), ("S", [row[:7] for row in good["S"]]), ("S", good["Z"]), ("Z", good["S"]),
                       ("Z", [2.0] * 8), ("Z", "x")]:  # fmt: skip
        broken = {**spec_to_dict(spec), "synergy_step": {**good, field: bad}}
        path.write_text(dump_yaml({"format": "stoch-derive/1", "derive": [broken]}))
        with pytest.raises(InputError, match=rf"derive\[0\]\.synergy_step\.{field}") as err:
            load_derive_specs(path)
        assert "\n" not in str(err.value) and str(path) in str(err.value)


@pytest.mark.parametrize(("gait", "groups"), [("bound", [[0, 1], [2, 3]]), ("pace", [[0, 2], [1, 3]]),
                                              ("gallop", [[0], [1], [2], [3]])])  # fmt: skip
def test_the_synergy_search_shares_a_step_between_legs_that_fall_together(synthetic_library, gait, groups):
    from sim_backend.lab.kmp.extract import derived_gait
    from sim_backend.lab.reshape import ReshapeProblem, SynergyProblem

    trot, P = synthetic_library["trot"], synthetic_library.kmps.P
    shape = ReshapeProblem(P, trot.reference_cycle, trot.phase_offsets, trot.frequency_hz, "trot", gait, 1.0)
    base = shape.decode(shape.start())
    problem = SynergyProblem(shape, base)
    assert problem.groups == groups
    start = problem.decode(problem.start())  # no step: the shape's own gait
    args = (P, trot.reference_cycle, trot.phase_offsets, trot.frequency_hz)
    assert np.allclose(derived_gait(*args, start, "trot").S, derived_gait(*args, base, "trot").S, atol=1e-12)
    x = np.random.default_rng(1).uniform(problem.lower, problem.upper)
    step = problem.decode(x).synergy_step
    assert np.abs(step.S).max() <= 0.15 and problem.decode(x).frequency_scale == x[0]
    for legs in groups:
        cols = [c for leg in legs for c in (2 * leg, 2 * leg + 1)]
        for a, b in zip(cols[2::2], cols[3::2], strict=True):  # every leg of a group: the first's hip and knee
            assert np.array_equal(step.S[:, [a, b]], step.S[:, cols[:2]]) and np.array_equal(
                step.Z[[a, b]], step.Z[cols[:2]]
            )
    assert len({tuple(step.S[:, 2 * g[0]]) for g in groups}) == len(groups)  # groups do differ


def test_the_synergy_search_charges_tracking_error_beyond_what_the_servos_follow():
    from sim_backend.lab.reshape import tracking_charge

    assert tracking_charge({"rms_tracking_error_deg": 4.5, "max_tracking_error_deg": 25.0}) == 0.0
    assert tracking_charge({"rms_tracking_error_deg": 5.5, "max_tracking_error_deg": 20.0}) == pytest.approx(0.05)
    assert tracking_charge({"rms_tracking_error_deg": 3.0, "max_tracking_error_deg": 28.0}) == pytest.approx(0.15)


def test_the_synergy_search_keeps_its_step_within_the_span_asked(synthetic_library):
    from sim_backend.lab.reshape import ReshapeProblem, SynergyProblem

    trot, P = synthetic_library["trot"], synthetic_library.kmps.P
    shape = ReshapeProblem(P, trot.reference_cycle, trot.phase_offsets, trot.frequency_hz, "trot", "walk", 1.0)
    problem = SynergyProblem(shape, shape.decode(shape.start()), span=0.04)
    for x in (problem.upper, problem.lower):
        assert np.abs(problem.decode(x).synergy_step.S).max() == pytest.approx(0.04)


def test_reshape_from_a_shapes_spec_searches_only_the_synergy_within_its_span(tmp_path):
    from sim_backend.lab.kmp.derive import load_derive_specs
    from sim_backend.lab.reshape import main

    out = tmp_path / "walk.yaml"
    tiny = ["--population", "2", "--elites", "1", "--workers", "1", "--seconds", "0.5"]
    argv = ["gaits/sources/phase_shifted.yaml", "--gait", "walk", "--from-spec", "gaits/sources/walk-shape.yaml"]
    assert main([*argv, "--synergy-iterations", "1", "--synergy-span", "0.04", *tiny, "--out", str(out)]) == 0
    (shape,), (found,) = load_derive_specs("gaits/sources/walk-shape.yaml"), load_derive_specs(out)
    assert found.synergy_step is not None and np.abs(found.synergy_step.S).max() <= 0.04
    method = "the shape of gaits/sources/walk-shape.yaml; then the synergy, 1 iterations within +-0.04 rad"
    assert method in out.read_text()
    kept = ("phase_offsets", "hip_amplitude", "knee_amplitude", "hip_bias_rad", "knee_bias_rad")
    assert all(getattr(found, k) == getattr(shape, k) for k in kept)  # the shape as it was: the step (and cadence) new


@pytest.mark.parametrize(
    "args",
    [
        ["--synergy-span", "nan", "--synergy-iterations", "1"],
        ["--synergy-span", "0", "--synergy-iterations", "1"],
        ["--from-spec", "gaits/sources/walk-shape.yaml"],  # nothing to search: no synergy iterations
        ["--from-spec", "gaits/sources/walk-shape.yaml", "--synergy-iterations", "1", "--name", "amble"],
        ["--from-spec", "gaits/sources/bound.yaml", "--synergy-iterations", "1", "--name", "bound"],  # stepped
        ["--own-footfalls"],  # about whose footfalls? no --cycle-from
    ],
)
def test_reshape_refuses_a_bad_refinement_in_one_line(args, tmp_path, capsys):
    from stoch_pi.cli import main

    out = tmp_path / "out.yaml"
    code = main(["reshape", "gaits/sources/phase_shifted.yaml", "--gait", "walk", *args, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("stoch-pi: error: reshape: ") and not out.exists(), err


def test_the_shipped_fixture_library_is_what_the_pipeline_makes():
    """tests/data/synthetic-library.yaml (the unit tests' library, so the runtime's tests need no scipy) is the
    pipeline's output to the precision the file keeps: if the pipeline changes it, regenerate it with
    ``python -m tests.fixture_library``."""
    from stoch_pi.gait_file import load_library
    from tests.fixture_library import PATH, build

    shipped, made = load_library(PATH), build()
    np.testing.assert_allclose(shipped.kmps.P, made.kmps.P, rtol=1e-7, atol=1e-8)
    assert shipped.names() == made.names()
    for name in made.names():
        np.testing.assert_allclose(shipped[name].S, made[name].S, rtol=1e-7, atol=1e-8)
        np.testing.assert_allclose(shipped[name].Z, made[name].Z, rtol=1e-7, atol=1e-8)
        assert shipped[name].frequency_hz == pytest.approx(made[name].frequency_hz, rel=1e-7)
