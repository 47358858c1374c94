"""Conversions between the engine's state space (:class:`asecli._core.StateSpace`,
:class:`asecli._core.Controller`) and python-control's :class:`control.StateSpace`,
signal names kept: the only place the two representations meet."""
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from ..errors import InvalidInput

__all__ = ["to_control", "to_engine", "to_engine_controller"]


def _names(given, default, what, size):
    names = list(default if given is None else given)
    if len(names) != size:
        raise InvalidInput(f"{len(names)} {what} names for {size} {what}")
    return names


def to_control(ss, *, name: Optional[str] = None, states: Optional[Sequence[str]] = None,
               inputs: Optional[Sequence[str]] = None,
               outputs: Optional[Sequence[str]] = None):
    """Convert an engine ``StateSpace`` to :class:`control.StateSpace` (continuous time).

    The engine's signal names are kept unless ``states``, ``inputs`` or ``outputs``
    give new ones (one per signal); ``name`` names the system for
    :func:`control.interconnect`.
    """
    import control  # deferred: heavy import

    A, B, C, D = (np.asarray(M, dtype=float) for M in (ss.A, ss.B, ss.C, ss.D))
    kw = {} if name is None else {"name": name}
    return control.ss(A, B, C, D,
                      states=_names(states, ss.states, "state", A.shape[0]),
                      inputs=_names(inputs, ss.inputs, "input", B.shape[1]),
                      outputs=_names(outputs, ss.outputs, "output", C.shape[0]), **kw)


def _matrices(sys):
    return tuple(np.atleast_2d(np.asarray(getattr(sys, k), dtype=float)) for k in "ABCD")


def to_engine(sys) -> "_core.StateSpace":
    """Convert a continuous-time :class:`control.StateSpace` to the engine's
    ``StateSpace`` with its state, input and output names (the engine wires loops
    by these names)."""
    from .. import _core

    if getattr(sys, "dt", 0) not in (0, None):
        raise InvalidInput(f"to_engine: {getattr(sys, 'name', 'system')} is discrete-time "
                           f"(dt = {sys.dt}); the engine's StateSpace is continuous")
    A, B, C, D = _matrices(sys)
    return _core.StateSpace(A, B, C, D, list(sys.state_labels), list(sys.input_labels),
                            list(sys.output_labels))


def to_engine_controller(sys, *, inputs: Optional[Sequence[str]] = None,
                         outputs: Optional[Sequence[str]] = None) -> "_core.Controller":
    """The simulator's ``Controller`` of a :class:`control.StateSpace`: continuous
    (``dt`` = 0) or sampled at ``dt`` [s] with zero-order hold; signal names from
    ``sys`` unless ``inputs``/``outputs`` rename them (one per signal)."""
    from .. import _core

    dt = sys.dt if sys.dt is not None else 0.0
    if dt is True:
        raise InvalidInput("to_engine_controller: a discrete-time controller needs a "
                           "numeric sample time dt")
    A, B, C, D = _matrices(sys)
    return _core.Controller(A, B, C, D, float(dt),
                            _names(inputs, sys.input_labels, "input", B.shape[1]),
                            _names(outputs, sys.output_labels, "output", C.shape[0]))
