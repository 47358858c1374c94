"""Thin faces of the C++ engine (``asecli._core``): models and flight conditions,
open-loop flutter searches, sweeps and envelopes, match points, describing-function LCO."""
