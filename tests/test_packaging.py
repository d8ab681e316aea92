"""The wheel carries the shipped gaits, calibration and unit file, and an installed stoch-pi finds them."""

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tests.conftest import needs_hatchling

ROOT = Path(__file__).resolve().parents[1]


pytestmark = needs_hatchling  # the packaging tests build the wheel with it


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    d = tmp_path_factory.mktemp("wheel")
    build = subprocess.run(
        # the test extra's hatchling, not a fresh build environment (which would install it again: 5 s a run)
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(d), str(ROOT)],
        capture_output=True,
        text=True,
    )
    if build.returncode != 0:
        pytest.fail(f"wheel build failed: {build.stderr[-2000:]}")
    wheel = next(d.glob("stoch_pi-*.whl"))
    target = d / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(wheel)],
                   check=True)  # fmt: skip
    return wheel, target


def test_the_wheel_contains_the_data_and_both_packages(installed):
    wheel, _ = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    for needed in ("stoch_pi/_data/gaits/stoch.yaml", "stoch_pi/_data/calibration/emulated.yaml",
                   "stoch_pi/_data/calibration/template.yaml", "stoch_pi/_data/systemd/stoch-pi.service",
                   "sim_backend/stoch.urdf", "stoch_pi/cli.py"):  # fmt: skip
        assert needed in names, needed
    assert not [n for n in names if n.startswith("stoch_pi/_data/gaits/sources")]  # the robot needs the library only


def test_an_installed_stoch_pi_finds_its_shipped_files_outside_a_checkout(installed, tmp_path):
    _, target = installed
    env = {**os.environ, "PYTHONPATH": str(target)}
    probe = "import stoch_pi.data as d; print(d.default_gait_library()); print(d.emulated_calibration())"
    out = subprocess.run(
        [sys.executable, "-c", probe], cwd=tmp_path, env=env, capture_output=True, text=True, check=True
    )
    gaits, cal = out.stdout.split()
    assert gaits.startswith(str(target)) and Path(gaits).is_file() and Path(cal).is_file()
    listed = subprocess.run([sys.executable, "-m", "stoch_pi", "gaits", "list", "--json"], cwd=tmp_path, env=env,
                            capture_output=True, text=True, check=True)  # fmt: skip
    assert "trot" in [g["name"] for g in json.loads(listed.stdout.splitlines()[-1])]
