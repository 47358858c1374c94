"""What every command group shares: the parser class, option groups, model and case
resolution, output helpers and the error → exit-code mapping.

Nothing here imports the numerical stack; the command functions import what they
need when they run, so that ``asecli --help`` stays fast.
"""
from __future__ import annotations

import argparse
import json
import sys

from ..defaults import RUNNER_TIMEOUT_S

RAW = argparse.RawDescriptionHelpFormatter


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def error(self, message):
        sys.stderr.write(f"asecli {self.prog.split()[-1]}: error: {message}\n")
        sys.exit(2)


def add_command(sub, name, func, *, help, epilog=None):
    """A subcommand ``name`` of ``sub`` that runs ``func(args)``."""
    p = sub.add_parser(name, help=help, formatter_class=RAW, epilog=epilog)
    p.set_defaults(func=func)
    return p


def examples(*lines):
    """An ``examples:`` epilog, one command line each."""
    return "examples:\n" + "\n".join(f"  {x}" for x in lines)


def degrees(values):
    """``0.05 0.1 0.2 0.4``: a sequence of angles as typed on the command line."""
    return " ".join(f"{x:g}" for x in values)


# --- shared option groups ---------------------------------------------------------------

def flight_options(p):
    """--altitude/--mach or --speed/--density: the flight point (default: the model's)."""
    g = p.add_argument_group("flight point (default: the model file's)")
    g.add_argument("--altitude", type=float, help="ISA altitude [m] (with --mach)")
    g.add_argument("--mach", type=float, help="Mach number (with --altitude)")
    g.add_argument("--speed", type=float, help="airspeed [m/s] (with --density)")
    g.add_argument("--density", type=float, help="air density [kg/m^3] (with --speed)")


def runner_options(p):
    """The options of the case runner commands (``case``, ``reproduce``)."""
    p.add_argument("--report", metavar="DIR", help="write report.md/.html, PNGs and JSON here")
    p.add_argument("--quick", action="store_true",
                   help="coarser scans and shorter simulations (same synthesis)")
    p.add_argument("--force", action="store_true", help="recompute every stage (ignore the cache)")
    p.add_argument("--cache", metavar="DIR",
                   help="stage cache (default $ASECLI_CACHE or ~/.cache/asecli)")
    p.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="worker processes for independent stages/cases (default 1)")
    p.add_argument("--reference", metavar="FILE",
                   help="TOML/JSON of reference values keyed like case_summary.json: adds "
                        "'ours vs reference' columns")
    p.add_argument("--timeout", type=float, default=RUNNER_TIMEOUT_S,
                   help="wall-time limit of each synthesis worker [s] "
                        f"(default {RUNNER_TIMEOUT_S:g})")
    output_options(p)


def output_options(p):
    """--json (results as JSON on stdout only) and --quiet (no progress on stderr)."""
    p.add_argument("--json", action="store_true")
    p.add_argument("--quiet", action="store_true")


# --- inputs ---------------------------------------------------------------------------

def load(path, command, altitude=None, mach=None):
    """The model file ``path``, moved to ``altitude``/``mach`` if both are given and it is
    compressible (its aerodynamics depend on the Mach); aero-data warnings go to stderr
    as ``asecli COMMAND: warning: ...``."""
    from ..engine.model import load_model

    m = load_model(path)
    if m.compressible and mach is not None:
        if altitude is None:
            from ..errors import InvalidInput

            raise InvalidInput("--altitude and --mach must be given together")
        m = m.at_flight(altitude, mach)
    for w in m.warnings:
        sys.stderr.write(f"asecli {command}: warning: {w}\n")
    return m


def condition(model, a):
    """The flight condition of the flight-point options of ``a`` (see :func:`flight_options`)."""
    return model.condition(altitude=a.altitude, mach=a.mach, speed=a.speed, density=a.density)


def case_arg(spec: str):
    """The case named on the command line: its number (int; a bundled case, 1-13) or
    its file (Path). The library's case functions take either."""
    from pathlib import Path

    return int(spec) if spec.isdigit() else Path(spec)


def case_path(spec: str):
    """The file of the case named on the command line (see :func:`case_arg`)."""
    from ..io.cases import case_file

    return case_file(case_arg(spec))


def load_case(spec: str):
    """The loaded case of :func:`case_path` ``(spec)``."""
    from ..io.cases import as_case

    return as_case(case_arg(spec))


# --- output ---------------------------------------------------------------------------

def emit(payload, as_json, text):
    """``payload`` as JSON (non-finite numbers refused) or ``text``, on stdout."""
    if as_json:
        print(json.dumps(payload, indent=2, allow_nan=False))
    else:
        print(text)


def stage(a):
    """A ``say(msg)`` that writes ``asecli COMMAND: msg`` to stderr, None with --quiet."""
    if a.quiet:
        return None
    return lambda msg: sys.stderr.write(f"asecli {a.command}: {msg}\n")


def progress_bar(a):
    """The stderr progress bar of command ``a.command`` (hidden with --quiet)."""
    from ..progress import ProgressBar

    return ProgressBar(a.command, not a.quiet)


# --- errors ---------------------------------------------------------------------------

def one_line(e) -> str:
    # Library messages may list several problems on indented "- " bullet lines; only the
    # bullet goes, so an option name such as "--jobs" keeps its dashes.
    parts = (part.strip() for part in str(e).splitlines())
    return "; ".join(p[2:].lstrip() if p.startswith("- ") else p for p in parts if p)


def run(args) -> int:
    """Run the command of parsed ``args``; the exit code: 0 success, 2 bad input (one line
    on stderr), 3 numerical failure."""
    from ..errors import InvalidInput, NumericalError

    try:
        args.func(args)
    except InvalidInput as e:
        sys.stderr.write(f"asecli {args.command}: error: {one_line(e)}\n")
        return 2
    except (NumericalError, ArithmeticError) as e:
        sys.stderr.write(f"asecli {args.command}: numerical failure: {one_line(e)}\n")
        return 3
    except ValueError as e:  # e.g. NaN refused by json.dumps(allow_nan=False)
        if "JSON compliant" in str(e):
            sys.stderr.write(f"asecli {args.command}: numerical failure: non-finite result\n")
            return 3
        raise
    except OSError as e:
        sys.stderr.write(f"asecli {args.command}: error: {e.filename or ''}: {e.strerror}\n")
        return 2
    return 0
