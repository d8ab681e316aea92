"""The gait build (``sim_backend.build_gaits``) end to end, in miniature: every tool of the chain runs, nothing is
written outside ``--out-dir``, and the same seed builds the same library twice."""

import hashlib
import json
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _tracked_gaits() -> dict[str, str]:
    return {str(p): hashlib.sha256(p.read_bytes()).hexdigest() for p in (ROOT / "gaits").rglob("*") if p.is_file()}


def _without_run_details(path: Path, out_dir: Path) -> str:
    """The file's text less what differs between two runs by design: where they wrote, when, how long it took."""
    text = path.read_text().replace(str(out_dir), "OUT")
    return re.sub(r'^(\s*"?(?:date|\w*wall_s)"?: ).*$', r"\1-", text, flags=re.MULTILINE)


def test_a_miniature_build_runs_every_step_into_its_own_folder_and_repeats_exactly(tmp_path):
    from stoch_pi.gait import load_library

    before = _tracked_gaits()
    outs = [tmp_path / "a", tmp_path / "b"]
    command = [sys.executable, "-m", "sim_backend.build_gaits", "--scale", "miniature", "--seed", "0", "--out-dir"]
    pipe = {"stdout": subprocess.PIPE, "stderr": subprocess.STDOUT, "text": True}
    runs = [subprocess.Popen([*command, str(d)], cwd=ROOT, **pipe) for d in outs]  # side by side: a core each
    logs = [r.communicate(timeout=600)[0] for r in runs]
    assert [r.returncode for r in runs] == [0, 0], logs[0][-2000:]
    assert _tracked_gaits() == before  # the tracked library and its sources untouched

    lib = load_library(outs[0] / "stoch.yaml")
    assert lib.names() == ["trot", "walk", "pace", "bound", "gallop", "trot-long", "trot-high"]
    assert lib["trot"].turning is not None and lib["trot"].speed_curve is not None  # the miniature steers the trot
    assert all(lib[g].measured is not None for g in lib.names())  # and measures every gait
    for step in ("sim_backend.search", "learn --gait bound", "sim_backend.reshape", "kmp extract",
                 "sim_backend.steering", "sim_backend.randomised"):  # fmt: skip
        assert step in logs[0]
    assert "synergy_step:" in (outs[0] / "sources" / "bound.yaml").read_text()  # its synergy searched after its
    assert "synergy_step_max_rad" in lib["bound"].provenance  # shape, and the step carried into the gait
    a, b = (_without_run_details(d / "stoch.yaml", d) for d in outs)
    assert a == b
    for gait in ("trot", "bound", "gallop"):
        policies = [json.loads((d / "sources" / f"learned-{gait}" / "policy.json").read_text())["W"] for d in outs]
        assert policies[0] == policies[1]
