"""Backends are found by name through the ``stoch_pi.backends`` entry points (as python-can finds its
interfaces), and imported only when asked for: the Pi never imports pybullet."""

from __future__ import annotations

from importlib import import_module, metadata

from stoch_pi.errors import InputError
from stoch_pi.hal.base import Backend

# The runtime's own, known without installed metadata; sim and emulated come with stoch-pi-sim's entry points.
_BUILTIN = {"null": "stoch_pi.hal.null:NullBackend", "hardware": "stoch_pi.hal.hardware:HardwareBackend"}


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
        more = (
            ""
            if "sim" in available_backends()
            else " (sim and emulated come with stoch-pi-sim: in a checkout, pip install -e ./sim_backend)"
        )
        raise InputError(f"unknown backend {name!r}; known: {', '.join(available_backends())}{more}")
    module, _, attr = target.partition(":")
    try:
        return getattr(import_module(module), attr)
    except ImportError as exc:
        raise InputError(f"backend {name!r} cannot load: {exc} (is its extra installed?)") from None


def open_backend(name: str, **options) -> Backend:
    return backend_class(name)(**options)
