"""Two distributions: the robot's wheel (the runtime and its data) and stoch-pi-sim (the simulated robot and the
lab), each installed outside a checkout and seen through only its own files."""

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tests.conftest import needs_hatchling

ROOT = Path(__file__).resolve().parents[1]


pytestmark = needs_hatchling  # the packaging tests build the wheels with it


def _wheel(source: Path, into: Path, pattern: str) -> Path:
    build = subprocess.run(
        # the test extra's hatchling, not a fresh build environment (which would install it again: 5 s a run)
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(into), str(source)],
        capture_output=True,
        text=True,
    )
    if build.returncode != 0:
        pytest.fail(f"wheel build of {source} failed: {build.stderr[-2000:]}")
    return next(into.glob(pattern))


def _install(wheels: list[Path], target: Path) -> Path:
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target),
                    *map(str, wheels)], check=True)  # fmt: skip
    return target


@pytest.fixture(scope="module")
def wheels(tmp_path_factory):
    d = tmp_path_factory.mktemp("wheels")
    return _wheel(ROOT, d, "stoch_pi-*.whl"), _wheel(ROOT / "sim_backend", d, "stoch_pi_sim-*.whl")


@pytest.fixture(scope="module")
def deps(tmp_path_factory):
    """numpy and PyYAML alone (links to this environment's), so a ``python -S`` run sees no other package: not
    the checkout, nor this environment's own editable installs and their entry points."""
    import numpy
    import yaml

    d = tmp_path_factory.mktemp("deps")
    for module in (numpy, yaml):
        site = Path(module.__file__).parent.parent
        for name in (module.__name__, f"{module.__name__}.libs", f"_{module.__name__}"):  # numpy.libs, _yaml
            if (site / name).exists():
                (d / name).symlink_to(site / name)
    return d


def _stoch_pi(site: Path, deps: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": f"{site}{os.pathsep}{deps}"}
    return subprocess.run([sys.executable, "-S", "-m", "stoch_pi", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=60)  # fmt: skip


def test_the_robots_wheel_carries_the_runtime_and_its_data_only(wheels):
    names = set(zipfile.ZipFile(wheels[0]).namelist())
    for needed in ("stoch_pi/_data/gaits/stoch.yaml", "stoch_pi/_data/calibration/emulated.yaml",
                   "stoch_pi/_data/calibration/template.yaml", "stoch_pi/_data/systemd/stoch-pi.service",
                   "stoch_pi/cli.py", "stoch_pi/hal/pca9685.py", "stoch_pi/console/page.html"):  # fmt: skip
        assert needed in names, needed
    assert not [n for n in names if n.startswith("sim_backend")]
    assert not [n for n in names if n.startswith("stoch_pi/_data/gaits/sources")]  # the robot needs the library only
    points = zipfile.ZipFile(wheels[0]).read("stoch_pi-0.1.0.dist-info/entry_points.txt").decode()
    assert "sim_backend" not in points and "hardware = stoch_pi.hal.hardware:HardwareBackend" in points


def test_the_simulators_wheel_carries_the_simulated_robot_the_lab_and_their_commands(wheels):
    archive = zipfile.ZipFile(wheels[1])
    names = set(archive.namelist())
    for needed in ("sim_backend/stoch.urdf", "sim_backend/backend.py", "sim_backend/chips/pca9685.py",
                   "sim_backend/lab/learn.py", "sim_backend/lab/kmp/extract.py",
                   "sim_backend/commands.py"):  # fmt: skip
        assert needed in names, needed
    assert not [n for n in names if n.startswith("stoch_pi/") or n.endswith("pyproject.toml")]
    points = archive.read("stoch_pi_sim-0.1.0.dist-info/entry_points.txt").decode()
    assert "sim = sim_backend.backend:SimBackend" in points and "sim_backend.commands:COMMANDS" in points


def test_the_runtime_alone_runs_and_names_the_distribution_for_the_rest(wheels, deps, tmp_path):
    site = _install([wheels[0]], tmp_path / "site")
    probe = subprocess.run(
        [sys.executable, "-S", "-c", "import stoch_pi.data as d; print(d.default_gait_library())"],
        cwd=tmp_path, env={**os.environ, "PYTHONPATH": f"{site}{os.pathsep}{deps}"}, capture_output=True, text=True,
    )  # fmt: skip
    assert probe.stdout.startswith(str(site)) and Path(probe.stdout.strip()).is_file(), probe.stderr
    listed = _stoch_pi(site, deps, tmp_path, "gaits", "list", "--json")
    assert "trot" in [g["name"] for g in json.loads(listed.stdout.splitlines()[-1])], listed.stderr
    walked = _stoch_pi(site, deps, tmp_path, "run", "--backend", "null", "--seconds", "0.2", "--json")
    assert walked.returncode == 0 and json.loads(walked.stdout.splitlines()[-1])["ticks"] >= 20, walked.stderr
    for args, says in ((("learn", "--out", "x"), "unknown command 'learn'"),
                       (("run", "--backend", "sim"), "unknown backend 'sim'")):  # fmt: skip
        proc = _stoch_pi(site, deps, tmp_path, *args)
        line = proc.stderr.strip().splitlines()[-1]
        assert proc.returncode == 2 and says in line and "pip install -e ./sim_backend" in line, proc.stderr
    assert "pip install -e ./sim_backend" in _stoch_pi(site, deps, tmp_path, "--help").stdout


def test_with_the_simulators_distribution_the_lab_is_on_the_same_command_line(wheels, deps, tmp_path):
    site = _install(list(wheels), tmp_path / "site")
    top = _stoch_pi(site, deps, tmp_path, "--help").stdout
    assert "learn" in top and "build-library" in top and "pip install -e ./sim_backend" not in top
    kmp = _stoch_pi(site, deps, tmp_path, "kmp", "extract", "--help")
    assert kmp.returncode == 0 and kmp.stdout.startswith("usage: stoch-pi kmp extract"), kmp.stderr
    sim = _stoch_pi(site, deps, tmp_path, "run", "--backend", "sim", "--seconds", "0.1")  # found, without pybullet
    assert sim.returncode == 2 and "backend 'sim' cannot load: No module named 'pybullet'" in sim.stderr, sim.stderr
