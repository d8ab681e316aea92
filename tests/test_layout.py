"""Three wings, one direction: the lab may import the simulated robot and the runtime, the simulated robot the
runtime, the runtime neither (read from the source, every import statement, lazy ones included)."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
WINGS = {"stoch_pi": ("sim_backend",), "sim_backend": ("sim_backend.lab",), "sim_backend.lab": ()}


def _imports(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            found.add(node.module)
            found.update(f"{node.module}.{a.name}" for a in node.names)
    return found


def _wing(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return "sim_backend.lab" if parts[:2] == ("sim_backend", "lab") else parts[0]


def _refused(module: str, wing: str) -> bool:
    return any(module == other or module.startswith(other + ".") for other in WINGS[wing])


@pytest.mark.parametrize("wing", list(WINGS))
def test_each_wing_imports_only_the_wings_below_it(wing):
    sources = [p for p in ROOT.joinpath(*wing.split(".")).rglob("*.py") if _wing(p) == wing]
    assert sources
    wrong = {f"{p.relative_to(ROOT)}: {m}" for p in sources for m in _imports(p) if _refused(m, wing)}
    assert not wrong, sorted(wrong)
