"""Checks shared by the file readers (case, controller, reference and campaign files)."""
from __future__ import annotations

import json
import math
from pathlib import Path

from ..errors import InvalidInput

__all__ = ["is_finite_number", "read_json"]


def read_json(path, what: str):
    """The parsed JSON document of the ``what`` file ``path`` (e.g. "controller");
    InvalidInput naming the file when it is missing or not valid (UTF-8) JSON."""
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise InvalidInput(f"{path}: no such {what} file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise InvalidInput(f"{path}: not valid JSON ({e})") from None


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
