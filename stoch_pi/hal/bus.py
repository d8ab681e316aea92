"""One bus transaction, retried once at once: a glitch is absorbed within the tick, a dead bus is a BusError in
that same tick (the loop then cuts the outputs). Every driver's transfers go through here."""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

from stoch_pi.errors import BusError

T = TypeVar("T")


def retry_once(transfer: Callable[[], T], what: str, on_failure: Callable[[], None]) -> T:
    """``transfer()``, once more if it raised OSError; ``on_failure`` counts each failure; two are a BusError."""
    try:
        return transfer()
    except OSError:
        on_failure()
    try:
        return transfer()
    except OSError as exc:
        on_failure()
        raise BusError(f"{what} failed twice: {exc}") from exc
