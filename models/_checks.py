"""Checks of derived quantities where they are formed: finite, positive and within the
range of normal floating-point numbers.

A quantity computed from valid-looking input can still overflow to inf, underflow to zero
or to a subnormal number (which has lost precision), or come out NaN: each is a physical
input beyond what the model can represent, reported as ValueError naming the quantity, its
value and what it was formed from.
"""
from __future__ import annotations

import math
import sys

__all__ = ["require_positive"]

#: Smallest positive normal float: below it a number has lost relative precision.
_TINY = sys.float_info.min


def require_positive(name: str, value: float, unit: str, formed_from: str) -> float:
    """Return `value` if it is a positive, finite, normal float; raise ValueError otherwise.

    Parameters
    ----------
    name : str
        The quantity, as the message should name it (e.g. ``"sphere mass m"``).
    value : float
    unit : str
        Its SI unit (e.g. ``"kg"``).
    formed_from : str
        The inputs it was computed from, with their values (for the message).
    """
    if not (math.isfinite(value) and value >= _TINY):
        if math.isnan(value):
            what = "is undefined (NaN)"
        elif value == math.inf:
            what = "overflows the floating-point range"
        elif value <= 0:
            what = "is not positive" if value < 0 else "underflows to zero"
        else:
            what = "underflows below the smallest normal float"
        raise ValueError(f"{name} = {value!r} {unit}, formed from {formed_from}, {what}")
    return value
