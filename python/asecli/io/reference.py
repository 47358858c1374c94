"""Comparison of case results with user-supplied reference values (``--reference FILE``).

A reference file (TOML or JSON) holds published or previously accepted values keyed like
the case summary JSON (``case_summary.json``), by dotted paths; list elements are
addressed by their index::

    tolerance = 0.02                    # default: relative, 2 %
    source = "where the values come from"

    [cases.1]
    "analysis.q_upper" = 9500.0
    "analysis.f_upper_hz" = { value = 6.3, tolerance = 0.05 }
    "design.reduced_states" = { value = 14, absolute = 0 }
    "analysis.bandwidth_hz.0.bandwidth_hz" = { value = 7.9, absolute = 0.2, source = "Fig. 5" }

A number agrees when |ours − reference| ≤ tolerance·|reference| (or ≤ ``absolute``);
booleans and strings must be equal. The file is read and checked before any
computation. No reference values are shipped with asecli.
"""
from __future__ import annotations

import json
from pathlib import Path

from ..errors import InvalidInput
from .checks import is_finite_number

__all__ = ["load_reference", "compare", "SECTIONS"]

# Top-level sections of the case summary that reference keys may address.
SECTIONS = ("design", "analysis", "simulations", "q_study", "settings")
DEFAULT_TOLERANCE = 0.02


def _fail(path, msg):
    raise InvalidInput(f"{path}: {msg}")


def load_reference(path) -> dict:
    """Read and validate a reference file; returns ``{"file", "tolerance", "source",
    "cases": {case: {key: {"value", "relative" | "absolute", "source"}}}}``."""
    path = Path(path)
    if not path.is_file():
        _fail(path, "no such reference file")
    try:
        text = path.read_text()
        if path.suffix.lower() == ".json":
            raw = json.loads(text)
        else:
            import tomllib

            raw = tomllib.loads(text)
    except (ValueError, UnicodeDecodeError) as e:
        _fail(path, f"not valid {'JSON' if path.suffix.lower() == '.json' else 'TOML'}: {e}")
    if not isinstance(raw, dict):
        _fail(path, "must be a table of settings and [cases.N] tables")
    unknown = set(raw) - {"tolerance", "source", "cases"}
    if unknown:
        _fail(path, f"unknown top-level key(s) {sorted(unknown)}; allowed: tolerance, source, "
                    "cases")
    default = _tolerance(path, "tolerance", raw.get("tolerance", DEFAULT_TOLERANCE))
    cases = raw.get("cases")
    if not isinstance(cases, dict) or not cases:
        _fail(path, "no [cases.N] tables")
    out = {}
    for case, entries in cases.items():
        if not isinstance(entries, dict):
            _fail(path, f"cases.{case} must be a table of key = value entries")
        out[str(case)] = {key: _entry(path, f"cases.{case}.{key}", key, v, default)
                          for key, v in entries.items()}
    source = raw.get("source")
    if source is not None and not isinstance(source, str):
        _fail(path, "source must be a string")
    return {"file": str(path), "tolerance": default, "source": source, "cases": out}


def _tolerance(path, where, v):
    if not is_finite_number(v) or v < 0:
        _fail(path, f"{where} = {v!r}: must be a finite number >= 0")
    return float(v)


def _entry(path, where, key, v, default) -> dict:
    parts = key.split(".")
    if parts[0] not in SECTIONS or any(not p for p in parts):
        _fail(path, f"{where}: key must be a dotted path starting with one of {list(SECTIONS)}")
    spec = v if isinstance(v, dict) else {"value": v}
    unknown = set(spec) - {"value", "tolerance", "absolute", "source"}
    if unknown or "value" not in spec:
        _fail(path, f"{where}: a table entry needs 'value' and may have 'tolerance', "
                    f"'absolute', 'source' (got {sorted(spec)})")
    if "tolerance" in spec and "absolute" in spec:
        _fail(path, f"{where}: give either 'tolerance' (relative) or 'absolute', not both")
    value = spec["value"]
    if not isinstance(value, (bool, str)):
        if not is_finite_number(value):
            _fail(path, f"{where}: value {value!r} must be a finite number, a boolean or a string")
        value = float(value)
    entry = {"value": value, "source": spec.get("source")}
    if "absolute" in spec:
        entry["absolute"] = _tolerance(path, f"{where}.absolute", spec["absolute"])
    else:
        entry["relative"] = _tolerance(path, f"{where}.tolerance", spec.get("tolerance", default))
    return entry


def _lookup(summary: dict, key: str):
    node = summary
    for part in key.split("."):
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                return None
            node = node[int(part)]
        elif isinstance(node, dict) and part in node:
            node = node[part]
        else:
            return None
    return node


def _check(ours, e):
    """(difference, agrees) of one value against its reference entry."""
    ref = e["value"]
    if isinstance(ref, (bool, str)) or isinstance(ours, (bool, str)):
        return None, ours == ref
    diff = float(ours) - ref
    limit = e["absolute"] if "absolute" in e else e["relative"] * abs(ref)
    return diff, abs(diff) <= limit


def compare(summary: dict, reference: dict) -> dict:
    """Rows of ours vs reference for the case of ``summary``; status "ok", "DISAGREES"
    (outside tolerance) or "missing" (no such value in our results)."""
    case = str(summary["case"])
    rows = []
    for key, e in reference["cases"].get(case, {}).items():
        ours = _lookup(summary, key)
        if isinstance(ours, (dict, list)):
            ours = None
        if ours is None:
            diff, status = None, "missing"
        else:
            diff, ok = _check(ours, e)
            status = "ok" if ok else "DISAGREES"
        tol = (f"±{e['absolute']:g} (absolute)" if "absolute" in e
               else f"±{100 * e['relative']:g} %")
        rows.append({"case": case, "key": key, "ours": ours, "reference": e["value"],
                     "difference": diff, "tolerance_text": tol, "status": status,
                     "source": e["source"]})
    return {"file": reference["file"], "source": reference["source"], "checked": len(rows),
            "disagreements": sum(r["status"] != "ok" for r in rows), "rows": rows}
