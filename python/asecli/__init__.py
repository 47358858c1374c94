"""asecli: aeroservoelastic analysis and robust flutter suppression of all-movable fins.

The physics lives in the C++ engine (``asecli._core``); this package loads models,
runs searches and writes results. SI units inside; degrees and Hz only at the edges.
"""
from .errors import InvalidInput, NumericalError
from .engine.flutter import (EnvelopeResult, FlutterResult, Instability, SweepResult, divergence,
                      envelope, flutter, sweep)
from .engine.lco import LcoResult, keq_scan, lco, lco_vs_q
from .engine.matchpoint import MachEnvelopeResult, MatchResult, mach_envelope, matchpoint
from .engine.model import FlightCondition, Model, load_model
from .lti.convert import to_control

__all__ = [
    "InvalidInput", "NumericalError", "Model", "FlightCondition", "load_model", "to_control",
    "flutter", "sweep", "envelope", "divergence", "lco", "lco_vs_q", "keq_scan",
    "FlutterResult", "Instability", "SweepResult", "EnvelopeResult", "LcoResult",
    "matchpoint", "mach_envelope", "MatchResult", "MachEnvelopeResult",
]
from ._core import __version__  # noqa: E402  the CMake project version, compiled in
