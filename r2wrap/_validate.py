"""The type-and-range checks of a user's argument that r2wrap's constructors and functions share.

Each check returns the value as a plain Python ``int``, ``float`` or ``bool``, or raises
:class:`~r2wrap.errors.InvalidParameterError` naming the argument, what is valid and the value
received, in Gymnasium's form: "`gamma` should be a number in (0, 1]. Received 1.5". A bool is
never a number here (``True`` is an ``int`` to Python), and NaN or infinity is never in range.

Example:
    >>> check_int("n_envs", 4), check_number("noise", 0), check_interval("gamma", 0.95, 0, 1, closed="(]")
    (4, 0.0, 0.95)
    >>> check_int("n_envs", 0)
    Traceback (most recent call last):
    ...
    r2wrap.errors.InvalidParameterError: `n_envs` should be an integer >= 1. Received 0
    >>> check_flag("verify", "yes")
    Traceback (most recent call last):
    ...
    r2wrap.errors.InvalidParameterError: `verify` should be True or False. Received 'yes'
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from r2wrap.errors import InvalidParameterError

__all__ = [
    "check_flag",
    "check_fraction",
    "check_int",
    "check_interval",
    "check_number",
    "check_optional_int",
    "is_int",
]

_INTEGERS = (int, np.integer)
_NUMBERS = (int, float, np.integer, np.floating)


def _named(name: str, symbol: str) -> str:
    """```name``` and, where the paper has one, its symbol: ```horizon` (L)``."""
    return f"`{name}` ({symbol})" if symbol else f"`{name}`"


def _is_number(value: Any) -> bool:
    return isinstance(value, _NUMBERS) and not isinstance(value, bool | np.bool_)


def is_int(value: object, minimum: int = 1) -> bool:
    """Whether ``value`` is an integer (not a bool) ≥ ``minimum``, for checks that allow more than that.

    Example:
        >>> is_int(3), is_int(np.int64(0), 0), is_int(True), is_int(2.0), is_int(0)
        (True, True, False, False, False)
    """
    return bool(isinstance(value, _INTEGERS) and not isinstance(value, bool) and value >= minimum)


def check_int(
    name: str, value: object, minimum: int = 1, *, symbol: str = "", note: str = "", whole_floats: bool = False
) -> int:
    """``value`` as an ``int`` ≥ ``minimum``.

    Args:
        name: the argument's name, as the caller wrote it.
        value: what the caller passed.
        minimum: the smallest valid value.
        symbol: the paper's symbol for it (``"L"``), shown after the name.
        note: more of what is valid, after the range (``" (transitions; 0: off)"``).
        whole_floats: also take a finite float that is a whole number (``5.0``), as a YAML file may give.

    Raises:
        InvalidParameterError: a bool, a non-integer or a value below ``minimum``.
    """
    v: Any = value
    whole = whole_floats and _is_number(v) and math.isfinite(v) and v == int(v)
    if not (is_int(v, minimum) or (whole and v >= minimum)):
        raise InvalidParameterError(f"{_named(name, symbol)} should be an integer >= {minimum}{note}. Received {v!r}")
    return int(v)


def check_optional_int(name: str, value: object, minimum: int = 1) -> int | None:
    """``value`` as an ``int`` ≥ ``minimum``, or None.

    Raises:
        InvalidParameterError: anything else (the message says None is valid too).
    """
    if value is None:
        return None
    if not is_int(value, minimum):
        raise InvalidParameterError(f"`{name}` should be None or an integer >= {minimum}. Received {value!r}")
    return int(value)  # type: ignore[call-overload]


def check_number(
    name: str, value: object, minimum: float = 0.0, *, strict: bool = False, symbol: str = "", note: str = ""
) -> float:
    """``value`` as a finite ``float`` ≥ ``minimum`` (> with ``strict``).

    Example:
        >>> check_number("success_reward", 0.0, strict=True, symbol="R")
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: `success_reward` (R) should be a finite number > 0. Received 0.0

    Raises:
        InvalidParameterError: a bool, a non-number, NaN, an infinity or a value out of range.
    """
    v: Any = value
    if not (_is_number(v) and math.isfinite(v)) or (v <= minimum if strict else v < minimum):
        op = ">" if strict else ">="
        raise InvalidParameterError(
            f"{_named(name, symbol)} should be a finite number {op} {minimum:g}{note}. Received {v!r}"
        )
    return float(v)


def _in_interval(name: str, value: Any, low: float, high: float, closed: str, also: str = "") -> float:
    inside = _is_number(value) and (
        (low <= value if closed[0] == "[" else low < value) and (value <= high if closed[1] == "]" else value < high)
    )  # NaN fails every comparison
    if not inside:
        raise InvalidParameterError(
            f"`{name}` should be a number in {closed[0]}{low:g}, {high:g}{closed[1]}{also}. Received {value!r}"
        )
    return float(value)


def check_interval(name: str, value: object, low: float, high: float, *, closed: str = "[]", note: str = "") -> float:
    """``value`` as a ``float`` in the interval from ``low`` to ``high``.

    Example:
        >>> check_interval("min_improvement", 1.0, 0, 1, closed="[)")
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: `min_improvement` should be a number in [0, 1). Received 1.0

    Args:
        name: the argument's name.
        value: what the caller passed.
        low, high: the interval's ends.
        closed: which ends belong to it: ``"[]"``, ``"(]"``, ``"[)"`` or ``"()"``.
        note: more of what is valid, after the interval (``" or None"`` where the caller takes None first).

    Raises:
        InvalidParameterError: a bool, a non-number, NaN or a value outside the interval.
    """
    return _in_interval(name, value, low, high, closed, note)


def check_fraction(name: str, value: object) -> float:
    """``value`` as a ``float`` in [0, 1] (a share of a batch, of a buffer, ...).

    Example:
        >>> check_fraction("demo_fraction", 0.5)
        0.5
        >>> check_fraction("demo_fraction", 1.5)
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: `demo_fraction` should be a number in [0, 1]. Received 1.5

    Raises:
        InvalidParameterError: a bool, a non-number, NaN or a value outside [0, 1].
    """
    return _in_interval(name, value, 0.0, 1.0, "[]")


def check_flag(name: str, value: object, *, yaml: bool = False) -> bool:
    """``value`` as a ``bool`` if it is one (numpy's too); ``0``, ``1`` or ``"yes"`` are refused, most often a slip.

    Args:
        name: the argument's name.
        value: what the caller passed.
        yaml: the message spells the values as a YAML file or ``--set`` writes them (``true or false``).

    Raises:
        InvalidParameterError: anything but True or False.
    """
    if not isinstance(value, bool | np.bool_):
        words = "true or false" if yaml else "True or False"
        raise InvalidParameterError(f"`{name}` should be {words}. Received {value!r}")
    return bool(value)
