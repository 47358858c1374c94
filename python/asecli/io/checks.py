"""Checks shared by the file readers (case, controller, reference and campaign files)."""
from __future__ import annotations

import math

__all__ = ["is_finite_number"]


def is_finite_number(v) -> bool:
    """Whether ``v`` is a real number (not a bool) that a float holds finitely.

    TOML and JSON integers are unbounded Python ints: ``math.isfinite`` and ``float``
    raise OverflowError beyond the float range, so such an integer is refused here, as a
    bad value of its key, instead of failing later as a numerical error.
    """
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:
        return False
