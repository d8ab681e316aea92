"""The one way a value from outside (a file, a flag, a console line) is checked: NaN-proof, bool-proof, and
every refusal one InputError that says where the value came from, which field, and what is allowed."""

from __future__ import annotations

import argparse
import difflib
import math
from collections.abc import Iterable
from typing import Any

from stoch_pi.errors import InputError, field_error


def number(src: str, where: str, raw: Any, lo: float, hi: float, integer: bool = False) -> float:
    """A finite number in [lo, hi] (an integer if asked); ``true``, ``nan`` and strings are refused."""
    kind = "an integer" if integer else "a number"
    ok = (
        not isinstance(raw, bool)
        and isinstance(raw, int if integer else (int, float))
        and math.isfinite(raw)
        and lo <= raw <= hi  # written so that NaN fails it
    )
    if not ok:
        span = f"{int(lo)}..{int(hi)}" if integer else f"{lo:g}..{hi:g}"
        raise field_error(src, where, f"must be {kind} in {span}, got {raw!r}"[:200])
    return int(raw) if integer else float(raw)


def flag_number(lo: float, hi: float, integer: bool = False):
    """An argparse ``type=`` for a number flag in [lo, hi] (``number``'s checks: NaN refused)."""

    def parse(raw: str) -> float:
        try:
            value = float(raw)
            return number("flag", "value", int(value) if integer and value.is_integer() else value, lo, hi, integer)
        except (ValueError, InputError):
            kind = "a whole number" if integer else "a number"
            raise argparse.ArgumentTypeError(f"must be {kind} in {lo:g}..{hi:g}, got {raw!r}") from None

    return parse


def one_of(src: str, where: str, raw: Any, allowed: Iterable[Any]) -> Any:
    """One of a fixed set (compared by type too: ``1.0`` is not ``1``, ``true`` is not ``1``)."""
    allowed = list(allowed)
    if not any(type(raw) is type(a) and raw == a for a in allowed):
        raise field_error(src, where, f"must be one of {', '.join(map(str, allowed))}, got {raw!r}"[:200])
    return raw


def text(src: str, where: str, raw: Any, max_len: int = 1000) -> str:
    if not isinstance(raw, str) or len(raw) > max_len:
        raise field_error(src, where, f"must be text of at most {max_len} characters, got {type(raw).__name__}")
    return raw


def known_keys(src: str, where: str, mapping: dict, known: Iterable[str]) -> None:
    """Refuse a key that is not in ``known``, naming it and the nearest known one: a misspelled key must never
    fall back silently to a default."""
    known = list(known)
    extra = sorted(map(str, set(map(str, mapping)) - set(known)))
    if not extra:
        return
    key = extra[0]
    near = difflib.get_close_matches(key, known, n=1, cutoff=0.8)
    hint = f"did you mean {near[0]!r}?" if near else f"known: {', '.join(known)}"
    place = f"{where}.{key}" if where else key
    more = f" (and {len(extra) - 1} more unknown)" if len(extra) > 1 else ""
    raise field_error(src, place, f"unknown key{more}; {hint}")
