import math

import numpy as np
import pytest
import yaml

from stoch_pi import robot
from stoch_pi.errors import InputError
from stoch_pi.gait_file import load_library


@pytest.fixture
def lib_file(tmp_path, synthetic_library):
    return synthetic_library, synthetic_library.save(tmp_path / "lib.yaml")


def test_save_then_load_gives_the_same_gaits(lib_file):
    lib, path = lib_file
    back = load_library(path)
    assert back.names() == ["trot", "walk", "bound"]
    for name in back.names():
        x = np.linspace(0, 1, 57)
        assert np.allclose(back[name].q_many(x), lib[name].q_many(x), atol=1e-7)
    assert back.kmps.cumulative_variance == pytest.approx(lib.kmps.cumulative_variance, abs=1e-8)


def test_evaluation_is_q_equals_p_s_plus_z_on_the_grid(lib_file):
    lib, _ = lib_file
    g = lib["walk"]
    n = lib.kmps.samples
    assert np.allclose(g.q_many(np.arange(n) / n), lib.kmps.P @ g.S + g.Z, atol=1e-9)
    assert np.allclose(g.q(0.25), g.q_many(np.array([0.25]))[0])


def test_a_file_with_joints_in_another_order_loads_the_same(lib_file, tmp_path):
    lib, path = lib_file
    data = yaml.safe_load(path.read_text())
    perm = list(reversed(robot.JOINTS))
    idx = [robot.JOINTS.index(j) for j in perm]
    data["joints"] = perm
    for g in data["gaits"].values():
        g["S"] = [[row[i] for i in idx] for row in g["S"]]
        g["Z"] = [g["Z"][i] for i in idx]
        g["reference_cycle"] = [[row[i] for i in idx] for row in g["reference_cycle"]]
    other = tmp_path / "perm.yaml"
    other.write_text(yaml.safe_dump(data))
    assert np.allclose(load_library(other)["trot"].q(0.3), lib["trot"].q(0.3), atol=1e-7)


def _measured(fell=False, **randomised):
    r = {"trials": 20, "seconds": 20.0, "median_mps": 0.6, "worst_mps": 0.5, "falls": 0, "backwards": 0}
    return {"nominal": {"seconds": 60.0, "speed_mps": 0.7, "fell": fell}, "randomised": {**r, **randomised}}


def test_measured_figures_survive_a_save_and_load(lib_file, tmp_path):
    _, path = lib_file
    data = yaml.safe_load(path.read_text())
    data["gaits"]["trot"]["measured"] = {**_measured(), "provenance": {"command": "stoch-pi bench-randomised"}}
    path.write_text(yaml.safe_dump(data))
    m = load_library(path)["trot"].measured
    assert (m.nominal_mps, m.median_mps, m.worst_mps, m.trials, m.nominal_fell) == (0.7, 0.6, 0.5, 20, False)
    again = load_library(load_library(path).save(tmp_path / "again.yaml"))
    assert again["trot"].measured == m and again["walk"].measured is None


def _broken(path, tmp_path, edit):
    data = yaml.safe_load(path.read_text())
    edit(data)
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data))
    return bad


BREAKAGES = {
    "format": (lambda d: d.update(format="stoch-gaits/0"), "format"),
    "joints": (lambda d: d.update(joints=d["joints"][:7]), "joints"),
    "P shape": (lambda d: d["kmps"]["P"].pop(), "kmps.samples"),
    "P nan": (lambda d: d["kmps"]["P"][3].__setitem__(1, float("nan")), "kmps.P: contains NaN"),
    "S shape": (lambda d: d["gaits"]["trot"]["S"].pop(), "gaits.trot.S: expected shape 4x8"),
    "Z text": (lambda d: d["gaits"]["walk"].update(Z="zero"), "gaits.walk.Z"),
    "frequency": (lambda d: d["gaits"]["trot"].update(frequency_hz=-1), "gaits.trot.frequency_hz"),
    "offsets": (lambda d: d["gaits"]["trot"]["phase_offsets"].pop("RH"), "gaits.trot.phase_offsets"),
    "offset range": (lambda d: d["gaits"]["trot"]["phase_offsets"].update(RH=1.5), "phase_offsets.RH"),
    "limits": (lambda d: d["gaits"]["trot"].update(Z=[1.5] * 8), "outside|allowed -45..45 deg"),
    "speed": (lambda d: d["gaits"]["walk"].update(frequency_hz=9.5), "deg/s"),
    "no gaits": (lambda d: d.update(gaits={}), "gaits: expected a mapping"),
    "variance": (lambda d: d["kmps"].update(cumulative_variance=[0.9, 0.8, 0.95, 1.0]), "non-decreasing"),
    "measured": (lambda d: d["gaits"]["trot"].update(measured={"nominal": {}}), "gaits.trot.measured"),
    "measured nan": (
        lambda d: d["gaits"]["trot"].update(measured=_measured(median_mps=float("nan"))),
        "gaits.trot.measured.randomised.median_mps",
    ),
    "measured falls": (lambda d: d["gaits"]["trot"].update(measured=_measured(falls=21)), "randomised.falls"),
    "measured fell": (lambda d: d["gaits"]["trot"].update(measured=_measured(fell="no")), "nominal.fell"),
}


@pytest.mark.parametrize("kind", list(BREAKAGES))
def test_each_kind_of_broken_library_gets_one_clear_error(lib_file, tmp_path, kind):
    _, path = lib_file
    edit, match = BREAKAGES[kind]
    bad = _broken(path, tmp_path, edit)
    with pytest.raises(InputError, match=match) as info:
        load_library(bad)
    assert str(bad) in str(info.value) and "\n" not in str(info.value)


def test_not_yaml_and_missing_files_are_clear(tmp_path):
    bad = tmp_path / "x.yaml"
    bad.write_text("format: [unclosed\n")
    with pytest.raises(InputError, match="not valid YAML"):
        load_library(bad)
    with pytest.raises(InputError, match="cannot read"):
        load_library(tmp_path / "missing.yaml")


def test_unknown_gait_names_the_known_ones(lib_file):
    lib, _ = lib_file
    with pytest.raises(InputError, match="known: trot, walk"):
        lib["gallop"]


def test_peak_speed_is_the_largest_joint_rate(lib_file):
    lib, _ = lib_file
    g = lib["trot"]
    x = np.linspace(0, 1, 4001)
    numeric = np.abs(np.diff(g.q_many(x), axis=0)).max() / (x[1] - x[0]) * g.frequency_hz
    assert g.peak_speed() == pytest.approx(numeric, rel=1e-3)
    assert g.peak_speed() < robot.MAX_JOINT_SPEED_RAD_S
    assert math.isfinite(g.peak_speed())
