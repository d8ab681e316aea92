"""The hardware abstraction: one backend interface, several worlds (hardware, sim, emulated, null)."""

from stoch_pi.hal.base import Backend, Command, GroundTruth, ImuSample, State
from stoch_pi.hal.registry import available_backends, open_backend

__all__ = ["Backend", "Command", "GroundTruth", "ImuSample", "State", "available_backends", "open_backend"]
