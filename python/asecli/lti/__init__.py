"""Linear time-invariant tools shared by every analysis: conversions between the engine's
and python-control's state space, frequency response, spectral abscissa, norms, reduction."""
