"""Checks of parameter values that name the parameter and the values it allows.

Each stage validates the block it reads where it reads it (a config dataclass's
``__post_init__`` or the first lines of a domain function), so validation never widens a
node's parameter inputs. ``name`` is the parameter's dotted name as the user writes it in
``conf/<env>/parameters_<stage>.yml`` (``ingestion.workers``).
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Iterable, Mapping
from numbers import Real
from typing import Any


class ParameterError(ValueError):
    """A parameter has a value the stage cannot use; the message names it."""


def fail(name: str, expected: str, value: Any) -> None:
    raise ParameterError(f"parameter {name} must be {expected}, got {value!r}")


def _is_number(value: Any) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool) and not math.isnan(value)


def integer(name: str, value: Any, minimum: int | None = None) -> int:
    """``value`` as an int; it must be a whole number (``3`` or ``3.0``, not ``"3"``)."""
    if not (_is_number(value) and float(value).is_integer()):
        fail(name, "an integer" + (f" >= {minimum}" if minimum is not None else ""), value)
    if minimum is not None and value < minimum:
        fail(name, f"an integer >= {minimum}", value)
    return int(value)


def number(
    name: str, value: Any, low: float | None = None, high: float | None = None, open_ends: str = ""
) -> float:
    """``value`` as a float within ``[low, high]``; ``open_ends`` ``low``, ``high`` or ``both``
    excludes those ends (``(`` / ``)``)."""
    low_open, high_open = open_ends in ("low", "both"), open_ends in ("high", "both")
    lo = "" if low is None else ("(" if low_open else "[") + f"{low}"
    hi = "" if high is None else f"{high}" + (")" if high_open else "]")
    expected = f"a number in {lo or '(-inf'}, {hi or 'inf)'}"
    if not _is_number(value):
        fail(name, expected, value)
    if low is not None and (value < low or (low_open and value == low)):
        fail(name, expected, value)
    if high is not None and (value > high or (high_open and value == high)):
        fail(name, expected, value)
    return float(value)


def positive(name: str, value: Any) -> float:
    return number(name, value, low=0, open_ends="low")


def one_of(name: str, value: Any, allowed: Iterable[Any]) -> Any:
    allowed = tuple(allowed)
    if value not in allowed:
        fail(name, f"one of {list(allowed)}", value)
    return value


def workers(name: str, value: Any) -> int:
    """A process count: an integer >= 1, or ``"auto"`` for the machine's CPU count."""
    if value == "auto":
        return max(1, os.cpu_count() or 1)
    if not (_is_number(value) and float(value).is_integer() and value >= 1):
        fail(name, 'an integer >= 1 or "auto"', value)
    return int(value)


def with_defaults(defaults: Mapping[str, Any], given: Mapping[str, Any] | None, where: str) -> dict[str, Any]:
    """A copy of ``defaults`` updated by ``given``; a key of ``given`` that ``defaults`` lacks is an
    error naming it and ``where`` (a typo in configuration must not pass as a default)."""
    given = dict(given or {})
    unknown = sorted(set(given) - set(defaults))
    if unknown:
        raise ParameterError(f"Unknown parameter(s) {unknown} for {where}; known: {sorted(defaults)}")
    return {**copy.deepcopy(dict(defaults)), **given}
