"""YAML files: loading with errors that name the file, atomic writes, provenance records."""

from __future__ import annotations

import contextlib
import datetime as _dt
import functools
import glob
import os
import platform
import shutil
import stat
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from importlib import metadata
from pathlib import Path
from typing import Any, BinaryIO

import yaml

from stoch_pi.errors import InputError

try:  # libyaml is several times faster; the pure-Python loader is the fallback
    _BaseLoader: type = yaml.CSafeLoader
    _Dumper: type = yaml.CSafeDumper
except AttributeError:  # pragma: no cover - depends on how PyYAML was built
    _BaseLoader, _Dumper = yaml.SafeLoader, yaml.SafeDumper

MAX_FILE_BYTES = 4 << 20  # the shipped gait library is ~90 KB; nothing we read is near this


_NUMBER = {"tag:yaml.org,2002:float": float, "tag:yaml.org,2002:int": int}


class _StrictLoader(_BaseLoader):
    """SafeLoader that refuses what a hand-edited file gets wrong silently or an attacker uses:

    * a duplicate key (YAML keeps the last one: a second ``us_per_rad`` would silently flip a servo);
    * an alias (``*name``): ours never need one, and aliases nest into "billion laughs" bombs.
    """

    def construct_object(self, node, deep=False):
        if node in self.constructed_objects or node in self.recursive_objects:
            raise yaml.constructor.ConstructorError(
                None, None, "YAML aliases (*name) are not accepted: write the value out in full", node.start_mark
            )
        if isinstance(node, yaml.SequenceNode):
            numbers = self._numbers(node)
            if numbers is not None:
                return numbers
        return super().construct_object(node, deep)

    def _numbers(self, node) -> list | None:
        """A list of plain numbers (the matrices: most of a gait library) built without PyYAML's per-node
        machinery, ~4x faster; None when any item needs the general constructor (which then refuses an alias,
        or reads YAML-only forms such as .inf or 0x1F)."""
        children = node.value
        try:
            out = [_NUMBER[c.tag](c.value) for c in children]
        except (KeyError, ValueError, AttributeError):
            return None
        seen = self.constructed_objects
        if len({id(c) for c in children}) != len(children) or any(c in seen for c in children):
            return None
        for c, v in zip(children, out, strict=True):
            seen[c] = v
        seen[node] = out
        return out

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                key = key_node.value if isinstance(key_node, yaml.ScalarNode) else id(key_node)
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {str(key)[:40]!r}", key_node.start_mark
                    )
                seen.add(key)
        return super().construct_mapping(node, deep)


def read_text(path: str | os.PathLike, kind: str, max_bytes: int = MAX_FILE_BYTES) -> str:
    """A regular file's UTF-8 text, at most ``max_bytes``; any failure is one InputError naming the file.

    Refuses devices and FIFOs (``/dev/zero`` would read until memory runs out) before reading a byte.
    """
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise InputError(f"{path}: cannot read {kind} file: {exc.strerror or exc}") from None
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        what = "is a directory" if stat.S_ISDIR(st.st_mode) else "is not a regular file"
        raise InputError(f"{path}: {what}; give a {kind} file")
    with os.fdopen(fd, "rb") as f:
        if st.st_size > max_bytes:
            raise InputError(f"{path}: the {kind} file is {st.st_size} bytes; at most {max_bytes} are accepted")
        try:
            data = f.read(max_bytes + 1)
        except OSError as exc:
            raise InputError(f"{path}: cannot read {kind} file: {exc.strerror or exc}") from None
    if len(data) > max_bytes:
        raise InputError(f"{path}: the {kind} file is over {max_bytes} bytes")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: the {kind} file is not UTF-8 text (byte {exc.start})") from None


def load_yaml(path: str | os.PathLike, kind: str) -> dict[str, Any]:
    """Read a YAML mapping; any failure becomes one InputError naming the file."""
    text = read_text(path, kind)
    try:
        data = yaml.load(text, Loader=_StrictLoader)
    except (yaml.YAMLError, RecursionError) as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        problem = getattr(exc, "problem", None) or (str(exc).splitlines() or ["nesting too deep"])[0]
        raise InputError(f"{path}: not valid YAML{where}: {problem}") from None
    if not isinstance(data, dict):
        got = "an empty file" if data is None else f"a {type(data).__name__}"
        raise InputError(f"{path}: a {kind} file must be a YAML mapping (key: value lines), got {got}")
    return data


class _FlowListDumper(_Dumper):
    """Writes lists of scalars on one line, so that matrices read as rows; never writes an alias (the loader
    refuses them), even where two entries share one object."""

    def ignore_aliases(self, data) -> bool:
        return True


def _represent_list(dumper: yaml.SafeDumper, data: list) -> yaml.Node:
    flow = all(not isinstance(x, (list, dict)) for x in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_FlowListDumper.add_representer(list, _represent_list)


def dump_yaml(data: dict[str, Any]) -> str:
    """YAML text with matrices as one flow list per row and keys in insertion order."""
    return yaml.dump(data, Dumper=_FlowListDumper, sort_keys=False, width=1 << 16, allow_unicode=True)


@contextlib.contextmanager
def replaced_atomically(path: str | os.PathLike, backup: bool = False) -> Iterator[BinaryIO]:
    """A binary file to write that becomes ``path`` by a rename once the block ends without an error, so a
    reader never sees half a file; on an error (or a kill) ``path`` is untouched. The temporary file is
    ``.<name>.*.tmp`` beside it (what a kill -9 may leave). With ``backup`` the previous file is kept as
    ``<name>.bak``."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path}: is a directory; give a file name to write")
    path.parent.mkdir(parents=True, exist_ok=True)
    clear_leftovers(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)  # mkstemp makes it 0600; these are shared data files
        if backup and path.exists():
            _backup(path)
        os.replace(tmp, path)  # the target is never missing: the old file stays until this rename
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def clear_leftovers(path: Path) -> None:
    """Remove what interrupted writes of ``path`` left beside it (a kill -9 between the temporary file and its
    rename): ``.<name>.*.tmp`` and ``.<name>.bak.*``. Writers of one file do not run side by side here (one
    runtime per robot; a tool writes its own output), so any such file is a leftover."""
    name = glob.escape(path.name)
    for pattern in (f".{name}.*.tmp", f".{name}.bak.*"):
        for stale in path.parent.glob(pattern):
            with contextlib.suppress(OSError):
                stale.unlink()


def write_atomic(path: str | os.PathLike, text: str, header: str = "", backup: bool = False) -> Path:
    """Write a UTF-8 text file atomically (``replaced_atomically``)."""
    with replaced_atomically(path, backup=backup) as f:
        f.write((header + text).encode("utf-8"))
    return Path(path)


def _backup(path: Path) -> None:
    """``path.bak`` becomes a copy of ``path`` while ``path`` itself stays in place (a hard link, or a copy
    where the file system has none), so a crash at any point leaves the target readable."""
    bak = path.with_name(path.name + ".bak")
    fd, tmp = tempfile.mkstemp(prefix=f".{bak.name}.", dir=path.parent)
    os.close(fd)
    try:
        os.unlink(tmp)
        try:
            os.link(path, tmp)
        except OSError:
            shutil.copy2(path, tmp)
        os.replace(tmp, bak)
        # a rename between two links of one file does nothing (POSIX): after a save killed between its backup and
        # its rename, the file and its .bak are one file, and the link made here would stay behind
        Path(tmp).unlink(missing_ok=True)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


DATA_DIRS = ("gaits", "calibration", "docs")  # what the commands write: a build's own outputs leave its code clean


@functools.cache
def source_commit(root: Path | None = None) -> str | None:
    """The commit of the checkout this code runs from (``-dirty`` with tracked files changed outside the data it
    writes, ``DATA_DIRS``), or None outside one (an installed wheel): what a rebuild of a shipped file starts
    from."""
    root = root or Path(__file__).resolve().parents[1]
    if not (root / ".git").exists():
        return None
    try:
        git = ["git", "-C", str(root)]
        head = subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10, check=True)
        code = ["--", ".", *(f":(exclude){d}" for d in DATA_DIRS)]
        changed = subprocess.run([*git, "status", "--porcelain", "--untracked-files=no", *code], capture_output=True,
                                 text=True, timeout=10, check=True)  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip() + ("-dirty" if changed.stdout.strip() else "")


def provenance(command: str | list[str], seed: int | None = None, **extra: Any) -> dict[str, Any]:
    """What produced a file: the command, the seed, the commit and versions of what computed it, and the date."""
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
        "commit": source_commit(),
        "versions": versions,
        "date": _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat(),
    }
    record.update(extra)
    return record


def invoked_command() -> str:
    """The command line of this process as a user would type it (``stoch-pi ...``), never this machine's absolute
    path to the script."""
    argv = list(sys.argv)
    if argv:
        script = Path(argv[0])
        if script.name in ("stoch-pi", "__main__.py") and script.parent.name in ("stoch_pi", "bin", ""):
            argv[0] = "stoch-pi"
        else:
            argv[0] = script.name
    return " ".join(argv)
