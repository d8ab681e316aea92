"""YAML files: loading with errors that name the file, atomic writes, provenance records."""

from __future__ import annotations

import datetime as _dt
import os
import platform
import sys
import tempfile
from importlib import metadata
from pathlib import Path
from typing import Any

import yaml

from stoch_pi.errors import InputError

try:  # libyaml is several times faster; the pure-Python loader is the fallback
    _Loader: type = yaml.CSafeLoader
    _Dumper: type = yaml.CSafeDumper
except AttributeError:  # pragma: no cover - depends on how PyYAML was built
    _Loader, _Dumper = yaml.SafeLoader, yaml.SafeDumper


def load_yaml(path: str | os.PathLike, kind: str) -> dict[str, Any]:
    """Read a YAML mapping; any failure becomes one InputError naming the file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"{path}: cannot read {kind} file: {exc.strerror or exc}") from None
    try:
        data = yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError(f"{path}: not valid YAML{where}: {problem}") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: a {kind} file must be a YAML mapping, got {type(data).__name__}")
    return data


class _FlowListDumper(_Dumper):
    """Writes lists of scalars on one line, so that matrices read as rows."""


def _represent_list(dumper: yaml.SafeDumper, data: list) -> yaml.Node:
    flow = all(not isinstance(x, (list, dict)) for x in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_FlowListDumper.add_representer(list, _represent_list)


def dump_yaml(data: dict[str, Any]) -> str:
    """YAML text with matrices as one flow list per row and keys in insertion order."""
    return yaml.dump(data, Dumper=_FlowListDumper, sort_keys=False, width=1 << 16, allow_unicode=True)


def write_atomic(path: str | os.PathLike, text: str, header: str = "", backup: bool = False) -> Path:
    """Write a text file through a temporary file and a rename, so a reader never sees half a file.

    With ``backup`` the previous file, if any, is kept as ``<name>.bak``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(header + text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)  # mkstemp makes it 0600; these are shared data files
        if backup and path.exists():
            os.replace(path, path.with_name(path.name + ".bak"))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def provenance(command: str | list[str], seed: int | None = None, **extra: Any) -> dict[str, Any]:
    """What produced a file: the command, the seed, the versions of what computed it, and the date."""
    if isinstance(command, list):
        command = " ".join(command)
    versions = {"python": platform.python_version()}
    for dist in ("stoch-pi", "numpy", "scipy", "pybullet"):
        v = _version(dist)
        if v is not None:
            versions[dist] = v
    record: dict[str, Any] = {
        "command": command,
        "seed": seed,
        "versions": versions,
        "date": _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat(),
    }
    record.update(extra)
    return record


def invoked_command() -> str:
    """The command line of this process as a user would type it: ``stoch-pi ...`` or ``python -m pkg.mod ...``,
    never this machine's absolute path to the script."""
    argv = list(sys.argv)
    if argv:
        script = Path(argv[0])
        if script.name in ("stoch-pi", "__main__.py") and script.parent.name in ("stoch_pi", "bin", ""):
            argv[0] = "stoch-pi"
        elif script.suffix == ".py" and script.parent.name in ("sim_backend", "stoch_pi"):
            argv[0] = f"python -m {script.parent.name}.{script.stem}"
        else:
            argv[0] = script.name
    return " ".join(argv)
