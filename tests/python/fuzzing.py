"""Helpers of the property-based input tests (test_fuzz_inputs.py): structured mutations of
valid input files, a TOML writer for the mutated tables, and the command line run in this
process with the output contract checked.

The contract (docs/reliability.md, Fuzzing): every input gives exit 0, 2 or 3; exit 2 or 3
writes exactly one line on stderr (never a traceback or an internal error); exit 0 with
``--json`` prints valid JSON without NaN or Infinity; every run ends within a time bound.
"""
from __future__ import annotations

import collections
import contextlib
import dataclasses
import functools
import io
import json
import math
import signal
import time
import warnings

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

# Per example: a run that takes longer is a hang (the slowest cheap command here takes
# well under a second on the valid files).
TIME_LIMIT_S = 30.0


def fuzz_settings(examples: int):
    """Deterministic (derandomized, no example database) and without hypothesis's own
    deadline, which would flake on a loaded machine: the time bound is checked by
    :func:`check_contract` against :data:`TIME_LIMIT_S` instead."""
    return settings(max_examples=examples, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])


def explore(strategy, examples: int, body) -> collections.Counter:
    """Run ``body(value)`` on ``examples`` values of ``strategy`` (hypothesis; a failure
    is shrunk to a minimal value) and count what each returned: the caller asserts that
    the generated inputs reached both outcomes (e.g. exit 0 and exit 2), so a property
    that held only because every input was refused early cannot pass."""
    seen = collections.Counter()

    @fuzz_settings(examples)
    @given(strategy)
    def prop(value):
        seen[body(value)] += 1

    prop()
    return seen


# ------------------------------------------------------------------ TOML writing

def toml_value(v) -> str:
    """``v`` as a TOML value (inline tables and arrays nested)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)  # a TOML basic string
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def toml_text(data: dict) -> str:
    """A TOML document of ``data``: scalars first, then one table per dict (nested tables
    as dotted headers), lists of dicts as inline tables."""
    def table(prefix, d, out):
        scalars = {k: v for k, v in d.items() if not isinstance(v, dict)}
        tables = {k: v for k, v in d.items() if isinstance(v, dict)}
        if prefix is not None and (scalars or not tables):
            out.append(f"[{prefix}]")
        for k, v in scalars.items():
            out.append(f"{json.dumps(k, ensure_ascii=False)} = {toml_value(v)}")
        for k, v in tables.items():
            name = json.dumps(k, ensure_ascii=False)
            table(name if prefix is None else f"{prefix}.{name}", v, out)
    out: list = []
    table(None, data, out)
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------ mutations

# Values a user (or a broken generator) may put where a number, string or table belongs.
ODD_VALUES = st.sampled_from([
    0, -1, 0.0, -0.0, 1e-300, 5e-324, 1e300, -1e300, float("nan"), float("inf"),
    float("-inf"), 2**63 - 1, -2**63, 2**31, 4294967310, 10**400, True, False, "", "1.0", "nan",
    "αβγ ∞ 🚀", "file:", "file:/nonexistent", [], [1.0, 2.0], ["a"], {}, {"x": 1.0},
])
NUMBERS = st.one_of(ODD_VALUES, st.floats(allow_nan=True, allow_infinity=True),
                    st.integers(min_value=-2**63, max_value=2**63 - 1))


def _paths(data, prefix=()):
    """Every (path to a key) of the nested dict ``data``, tables included."""
    for k, v in data.items():
        yield prefix + (k,)
        if isinstance(v, dict):
            yield from _paths(v, prefix + (k,))


def _parent(data, path):
    for k in path[:-1]:
        data = data[k]
    return data


@st.composite
def mutated(draw, base: dict, protect=()):
    """A deep copy of the parsed document ``base`` with one to three structured mutations:
    a value replaced by an odd one, a key or table removed, an unknown key added, a key
    renamed (unicode, case), a number scaled to an extreme. Keys in ``protect`` (paths)
    keep their value."""
    data = json.loads(json.dumps(base))
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(data) if p not in protect]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent, key = _parent(data, path), path[-1]
        kind = draw(st.sampled_from(["value", "value", "value", "scale", "delete", "extra",
                                     "rename"]))
        if kind == "value":
            parent[key] = draw(NUMBERS)
        elif kind == "scale" and isinstance(parent[key], (int, float)) \
                and not isinstance(parent[key], bool):
            parent[key] = parent[key] * draw(st.sampled_from([-1.0, 0.0, 1e-12, 1e12, 1e300]))
        elif kind == "delete":
            del parent[key]
        elif kind == "extra":
            target = parent[key] if isinstance(parent[key], dict) else parent
            target[draw(st.sampled_from(["extra", "K_ALPHA", "ünïcode", "x" * 300, ""]))] = \
                draw(NUMBERS)
        elif kind == "rename":
            parent[key.upper() + "é"] = parent.pop(key)
    return data


@st.composite
def mangled_text(draw, text: str):
    """``text`` truncated, with a line dropped or duplicated, or with odd characters
    spliced in: what a half-written or hand-edited file looks like."""
    lines = text.splitlines(keepends=True)
    kind = draw(st.sampled_from(["truncate", "drop", "duplicate", "splice"]))
    if kind == "truncate":
        return text[:draw(st.integers(0, len(text)))]
    i = draw(st.integers(0, max(0, len(lines) - 1)))
    if kind == "drop":
        return "".join(lines[:i] + lines[i + 1:])
    if kind == "duplicate":
        return "".join(lines[:i + 1] + lines[i:])
    at = draw(st.integers(0, len(text)))
    junk = draw(st.sampled_from(["\x00", "\ufeff", "[", "]", "=", '"', "\n[[x]]\n", "é",
                                 "\u2028", "{", "\t", "#", "'''"]))
    return text[:at] + junk + text[at:]


# ------------------------------------------------------------------ the command line

@dataclasses.dataclass
class Result:
    code: int
    out: str
    err: str
    seconds: float


class _Hang(BaseException):
    """Raised by the alarm: a BaseException, so the CLI's catch-all does not turn it into
    an exit code."""


@functools.lru_cache(maxsize=None)
def _parser():
    from asecli.cli.app import build_parser

    return build_parser()


def cli(*argv) -> Result:
    """``asecli ARGV`` run in this process as :func:`asecli.cli.main` runs it (parse, then
    :func:`asecli.cli.common.run`; the parser built once, as building it costs more than
    a cheap command), stdout and stderr captured, argparse's exit caught, warnings shown
    as in a user's process, not raised. A run longer than twice :data:`TIME_LIMIT_S` is
    interrupted (a Python-level hang)."""
    from asecli.cli.common import run

    out, err = io.StringIO(), io.StringIO()

    def alarm(signum, frame):
        raise _Hang(f"asecli {' '.join(map(str, argv))}: no answer in {2 * TIME_LIMIT_S:g} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(int(2 * TIME_LIMIT_S))
    start = time.perf_counter()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
                warnings.catch_warnings():
            warnings.simplefilter("default")
            try:
                code = run(_parser().parse_args([str(a) for a in argv]))
            except SystemExit as e:
                code = e.code
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    return Result(code, out.getvalue(), err.getvalue(), time.perf_counter() - start)


def _refuse_constant(name):
    raise AssertionError(f"non-finite number {name} in the JSON result")


def check_contract(r: Result, argv, as_json=True) -> Result:
    """Assert the output contract of one run (see the module docstring)."""
    what = f"asecli {' '.join(map(str, argv))}"
    assert r.code in (0, 2, 3), f"{what}: exit {r.code}\n{r.err}"
    assert r.seconds < TIME_LIMIT_S, f"{what}: {r.seconds:.1f} s"
    assert "Traceback" not in r.err, f"{what}:\n{r.err}"
    if r.code == 0:
        if as_json:
            json.loads(r.out, parse_constant=_refuse_constant)
    else:
        lines = r.err.strip().splitlines()
        assert len(lines) == 1, f"{what}: exit {r.code} with {len(lines)} stderr lines:\n{r.err}"
        assert "internal error" not in lines[0], f"{what}: {lines[0]}"
    return r
