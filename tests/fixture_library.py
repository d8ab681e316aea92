"""The unit tests' small gait library, made by the kMP pipeline from a synthetic log and shipped as data, so the
runtime's tests run on the robot's own packages (no scipy there to run the pipeline).

    python -m tests.fixture_library        # rewrites tests/data/synthetic-library.yaml

``test_kmp_pipeline.py`` checks, where scipy is installed, that the pipeline still makes this file.
"""

from __future__ import annotations

from pathlib import Path

from stoch_pi import robot

PATH = Path(__file__).parent / "data" / "synthetic-library.yaml"
SEED = 11


def build(provenance: dict | None = None):
    """Trot from a synthetic log (4800 steps at 100 Hz), with the walk and the bound derived over its kMPs."""
    from sim_backend.lab.kmp.derive import DeriveSpec
    from sim_backend.lab.kmp.extract import extract_library
    from sim_backend.lab.kmp.log import check_log
    from sim_backend.lab.kmp.synthetic import synthetic_log

    s = synthetic_log(steps=4800, rate_hz=100.0, seed=SEED)
    log = check_log(s.t, s.q, list(robot.JOINTS), "synthetic")
    derive = [DeriveSpec.canonical(g) for g in ("walk", "bound")]
    return extract_library(log, derive=derive, provenance=provenance).library


def main() -> int:
    from stoch_pi.fileio import provenance

    PATH.parent.mkdir(exist_ok=True)
    build(provenance("python -m tests.fixture_library", SEED)).save(PATH)
    print(PATH)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
