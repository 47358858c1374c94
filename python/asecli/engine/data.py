"""Where the bundled data files (aero tables, models, cases) are: the one place that
resolves them. An installed package carries them in ``asecli/data``; an editable
install runs from the source tree, whose ``data/`` folder holds the same files."""
from __future__ import annotations

from pathlib import Path

__all__ = ["data_dir"]

_PACKAGE = Path(__file__).resolve().parents[1]


def data_dir(kind: str) -> Path:
    """The folder of bundled ``kind`` files ("aero", "models", "cases"); raises
    FileNotFoundError naming both places looked in when neither exists."""
    places = (_PACKAGE / "data" / kind, _PACKAGE.parents[1] / "data" / kind)
    for p in places:
        if p.is_dir():
            return p
    raise FileNotFoundError(f"bundled {kind} data not found in {places[0]} or {places[1]}")
