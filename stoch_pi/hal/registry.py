"""Backends are found by name through the ``stoch_pi.backends`` entry points (as python-can finds its
interfaces), and imported only when asked for: the Pi never imports pybullet."""

from __future__ import annotations

from importlib import import_module, metadata

from stoch_pi.errors import InputError
from stoch_pi.hal.base import Backend

# Also known without installed metadata (a plain checkout on sys.path).
_BUILTIN = {
    "null": "stoch_pi.hal.null:NullBackend",
    "hardware": "stoch_pi.hal.hardware:HardwareBackend",
    "sim": "sim_backend.backend:SimBackend",
    "emulated": "sim_backend.emulated:EmulatedBackend",
}


def _entry_points() -> dict[str, str]:
    found = dict(_BUILTIN)
    for ep in metadata.entry_points(group="stoch_pi.backends"):
        found[ep.name] = ep.value
    return found


def available_backends() -> list[str]:
    return sorted(_entry_points())


def backend_class(name: str) -> type[Backend]:
    target = _entry_points().get(name)
    if target is None:
        raise InputError(f"unknown backend {name!r}; known: {', '.join(available_backends())}")
    module, _, attr = target.partition(":")
    try:
        return getattr(import_module(module), attr)
    except ImportError as exc:
        raise InputError(f"backend {name!r} cannot load: {exc} (is its extra installed?)") from None


def open_backend(name: str, **options) -> Backend:
    return backend_class(name)(**options)
