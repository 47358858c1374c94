"""A controller file's discrete controller as C99 source for flight software
(docs/controller-export.md).

:func:`export_controller_c` writes ``N.h`` and ``N.c``: a state struct, ``N_init`` and
``N_step`` evaluating

    y[k] = C x[k] + D u[k],    x[k+1] = A x[k] + B u[k]

with the file's stored discrete matrices (the Tustin discretisation asecli stores and
:func:`asecli.simulation.simulate.engine_controller` gives the simulator: one
discretisation, the one the library runs), in the stored realisation and in the
library's order of operations, so that in double precision the exported code follows the
library's discrete controller to rounding. No allocation, no library calls, no globals but
the ``static const`` coefficients; all state in the caller's ``N_state``.

:func:`float32_error_bound` is the derived bound on the single-precision code's deviation
from the double-precision controller over a given input sequence.
"""
from __future__ import annotations

import dataclasses
import hashlib
import re
from pathlib import Path
from typing import Optional

import numpy as np

from ..errors import InvalidInput

__all__ = ["CExport", "export_controller_c", "float32_error_bound", "PRECISIONS"]

PRECISIONS = ("double", "single")

# C99 keywords and the names a prefix must not shadow (N_step etc. are built from it).
_C_KEYWORDS = frozenset("""auto break case char const continue default do double else enum
extern float for goto if inline int long register restrict return short signed sizeof static
struct switch typedef union unsigned void volatile while _Bool _Complex _Imaginary""".split())
_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
# C99 5.2.4.1: 31 significant initial characters of an external identifier; the longest
# external name built from the prefix is N_init / N_step (5 more).
_MAX_NAME = 26

_UNIT_ROUNDOFF = {"double": 2.0 ** -53, "single": 2.0 ** -24}


@dataclasses.dataclass(frozen=True)
class CExport:
    """What :func:`export_controller_c` wrote."""

    name: str                 # the C prefix N
    header: Path              # N.h
    source: Path              # N.c
    precision: str            # "double" or "single"
    sample_time: float        # [s]
    states: int
    inputs: list              # [(name, unit)] in u[] order
    outputs: list             # [(name, unit)] in y[] order

    def to_dict(self) -> dict:
        return {"name": self.name, "header": str(self.header), "source": str(self.source),
                "precision": self.precision, "sample_time_s": self.sample_time,
                "sample_rate_hz": 1.0 / self.sample_time, "states": self.states,
                "inputs": [{"name": n, "unit": u} for n, u in self.inputs],
                "outputs": [{"name": n, "unit": u} for n, u in self.outputs]}


def _c_name(name: str) -> str:
    if not (isinstance(name, str) and _IDENT.match(name) and len(name) <= _MAX_NAME
            and name not in _C_KEYWORDS):
        raise InvalidInput(f"name {name!r}: must be a C identifier of 1-{_MAX_NAME} "
                           "characters starting with a letter (letters, digits, _), not a C "
                           "keyword")
    return name


def _default_name(source: Optional[Path], controller) -> str:
    """The file's stem (K.reduced.json -> K_reduced), else the controller's name, as an
    identifier."""
    base = source.name.split(".json")[0] if source is not None else controller.name
    base = re.sub(r"[^A-Za-z0-9_]", "_", base).strip("_") or "controller"
    if not base[0].isalpha():
        base = "K_" + base
    return base[:_MAX_NAME]


def _macro(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]", "_", text).strip("_").upper() or "SIGNAL"


def _comment(text) -> str:
    """Text safe inside a /* */ comment and in ASCII."""
    return str(text).replace("*/", "* /").encode("ascii", "backslashreplace").decode()


def _literal(value: float, precision: str) -> str:
    """An exact C constant: the shortest decimal that round-trips (at most 17 significant
    digits for double, 9 for float, so C99 Annex F's correctly rounded conversion gives
    back the same number)."""
    if precision == "double":
        return repr(float(value))
    text = np.format_float_scientific(np.float32(value), unique=True).replace(".e", ".0e")
    return text + "f"


def _matrix(prefix: str, key: str, M: np.ndarray, ctype: str, precision: str) -> str:
    rows = ",\n".join("    {" + ", ".join(_literal(v, precision) for v in row) + "}"
                      for row in M)
    return f"static const {ctype} {prefix}_{key}[{M.shape[0]}][{M.shape[1]}] = {{\n{rows}\n}};\n"


def _check_single(K, path) -> None:
    """Every nonzero coefficient must be a normal float: the rounding model of the bound
    (relative error 2^-24 per coefficient) and the controller itself need it."""
    tiny, huge = float(np.finfo(np.float32).tiny), float(np.finfo(np.float32).max)
    for key in "ABCD":
        M = np.abs(np.asarray(getattr(K, key), dtype=float))
        bad = M[(M != 0) & ((M < tiny) | (M > huge))]
        if bad.size:
            raise InvalidInput(f"{path}: discrete.{key} has coefficient {bad[0]:g} outside the "
                               f"normal single-precision range [{tiny:g}, {huge:g}]; export "
                               "with --precision double")


def export_controller_c(controller, out_dir, *, name: Optional[str] = None,
                        precision: str = "double") -> CExport:
    """Write ``N.h`` and ``N.c`` (C99) of the discrete controller of ``controller`` into
    ``out_dir`` (created if missing).

    Parameters
    ----------
    controller : Controller or path
        A :class:`~asecli.io.controller.Controller` or a controller file (``asecli synth``).
    out_dir : path
        Folder of the two files.
    name : str, optional
        The C prefix N of the files, the state type ``N_state``, the functions
        ``N_init`` / ``N_step`` and the macros ``N_...`` (upper case). Default: the
        file's stem as an identifier (``K.reduced.json`` → ``K_reduced``), or the
        controller's name.
    precision : {"double", "single"}
        Type of the coefficients, the state and the arithmetic. ``single`` rounds the
        coefficients to float; see :func:`float32_error_bound` for its error.

    Returns
    -------
    CExport
        The paths written and the interface (sample time [s], signal names and units).

    Examples
    --------
    >>> from asecli.codegen import export_controller_c
    >>> e = export_controller_c("data/controllers/case01-K.reduced.json", "out/fsw")
    >>> e.header.name, e.sample_time
    ('case01_K_reduced.h', 0.0004)
    """
    from ..io.controller import Controller, load_controller

    source = None
    if not isinstance(controller, Controller):
        source = Path(controller)
        controller = load_controller(source)
    if precision not in PRECISIONS:
        raise InvalidInput(f"precision {precision!r}: must be one of {', '.join(PRECISIONS)}")
    name = _c_name(_default_name(source, controller) if name is None else name)
    Kd = controller.discrete
    A, B, C, D = (np.atleast_2d(np.asarray(getattr(Kd, k), dtype=float)) for k in "ABCD")
    n, m, p = controller.order, len(controller.inputs), len(controller.outputs)
    A, B, C = A.reshape(n, n), B.reshape(n, m), C.reshape(p, n)
    if m == 0 or p == 0:
        raise InvalidInput(f"controller {controller.name!r} has {m} inputs and {p} outputs: "
                           "nothing to export")
    if precision == "single":
        _check_single(Kd, source or controller.name)

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    inputs = [(s, controller.input_units[s]) for s in controller.inputs]
    outputs = [(s, controller.output_units[s]) for s in controller.outputs]
    digest = hashlib.sha256(source.read_bytes()).hexdigest() if source is not None else None
    header = out_dir / f"{name}.h"
    code = out_dir / f"{name}.c"
    header.write_text(_header_text(name, controller, precision, inputs, outputs, source, digest))
    code.write_text(_source_text(name, precision, A, B, C, D))
    return CExport(name, header, code, precision, float(Kd.dt), n, inputs, outputs)


def _signal_lines(signals, array, prefix, macro_kind):
    width = max(len(s) for s, _ in signals)
    lines, macros, used = [], [], set()
    for i, (s, unit) in enumerate(signals):
        lines.append(f" *   {array}[{i}]  {_comment(s).ljust(width)}  [{_comment(unit) or '-'}]")
        macro = f"{prefix}_{macro_kind}_{_macro(s)}"
        if macro in used:   # two names that differ only in characters C cannot spell
            macro = f"{macro}_{i}"
        used.add(macro)
        macros.append(f"#define {macro} {i}")
    return lines, macros


def _header_text(name, K, precision, inputs, outputs, source, digest) -> str:
    from .. import __version__

    P = name.upper()
    ctype = "double" if precision == "double" else "float"
    dt = float(K.discrete.dt)
    prov = K.provenance
    origin = [f" * Controller {_comment(K.name)!s}: {K.order} states, "
              f"Tustin discretisation at {K.sample_rate_hz:g} Hz."]
    if source is not None:
        origin.append(f" * From {_comment(source.name)} (SHA-256 {digest}).")
    if prov.get("title") or prov.get("case") is not None:
        origin.append(f" * Design: case {_comment(prov.get('case'))}, "
                      f"{_comment(prov.get('title', ''))}".rstrip(", "))
    in_lines, in_macros = _signal_lines(inputs, "u", P, "IN")
    out_lines, out_macros = _signal_lines(outputs, "y", P, "OUT")
    if precision == "double":
        accuracy = [" * Precision: double (coefficients as stored, state and arithmetic in double,",
                    " * evaluated in the order of asecli's own discrete controller)."]
    else:
        accuracy = [" * Precision: single (coefficients rounded to float, state and arithmetic in",
                    " * float, inputs rounded to float on entry). Its deviation from the double",
                    " * controller over an input record is bounded by",
                    " * asecli.codegen.float32_error_bound (docs/controller-export.md)."]
    state_member = (f"    {ctype} x[{P}_N_STATES];  /* controller state (zero = rest) */"
                    if K.order else "    char unused;  /* the controller has no state */")
    lines = [
        f"/* {name}.h: discrete controller for flight software, generated by asecli",
        f" * {_comment(__version__)} (asecli export-controller). Do not edit: regenerate it from the",
        " * controller file.",
        " *",
        *origin,
        " *",
        " * Every sample period (" + f"{P}_SAMPLE_TIME" + " seconds), at the sample instant t_k:",
        f" *   {name}_step(&s, u, y);    y[k] = C x[k] + D u[k],  x[k+1] = A x[k] + B u[k]",
        " * u: the inputs sampled at t_k; y: the outputs to apply from t_k until t_(k+1)",
        " * (zero-order hold, no computational delay: as asecli simulate closes the loop).",
        f" * {name}_init(&s) sets the state to rest (zero) before the first step.",
        " *",
        f" * Inputs u[{P}_N_INPUTS] (SI units):",
        *in_lines,
        f" * Outputs y[{P}_N_OUTPUTS] (SI units; limits and saturation are not part of the",
        " * controller):",
        *out_lines,
        " *",
        *accuracy,
        " * No allocation, no library calls, no global state: every controller instance is",
        f" * one {name}_state (re-entrant; one thread per state). u and y may overlap.",
        " * Inputs must be finite: a NaN or Inf input enters the state and stays there.",
        " */",
        f"#ifndef {P}_H",
        f"#define {P}_H",
        "",
        "#ifdef __cplusplus",
        'extern "C" {',
        "#endif",
        "",
        f"#define {P}_SAMPLE_TIME {dt!r}  /* [s] */",
        f"#define {P}_SAMPLE_RATE_HZ {K.sample_rate_hz!r}  /* [Hz] */",
        f"#define {P}_N_STATES {K.order}",
        f"#define {P}_N_INPUTS {len(inputs)}",
        f"#define {P}_N_OUTPUTS {len(outputs)}",
        "",
        "/* Indices into u[] and y[]. */",
        *in_macros,
        *out_macros,
        "",
        f"typedef struct {name}_state {{",
        state_member,
        f"}} {name}_state;",
        "",
        f"void {name}_init({name}_state *s);",
        f"void {name}_step({name}_state *s, const double u[], double y[]);",
        "",
        "#ifdef __cplusplus",
        "}",
        "#endif",
        "",
        f"#endif /* {P}_H */",
        ""]
    return "\n".join(lines)


def _source_text(name, precision, A, B, C, D) -> str:
    P = name.upper()
    ctype = "double" if precision == "double" else "float"
    zero = "0.0" if precision == "double" else "0.0f"
    n = A.shape[0]
    mats = "".join(_matrix(P, k, M, ctype, precision)
                   for k, M in (("A", A), ("B", B), ("C", C), ("D", D)) if M.size)
    # Inputs rounded once to the working type (a no-op in double).
    load = (f"        w[j] = {'u[j]' if precision == 'double' else '(float)u[j]'};")
    cx = (f"        for (j = 0; j < {P}_N_STATES; ++j) cx += {P}_C[i][j] * s->x[j];\n"
          if n else "")
    if n:
        update = f"""    for (i = 0; i < {P}_N_STATES; ++i) {{
        {ctype} acc = {zero};
        for (j = 0; j < {P}_N_STATES; ++j) acc += {P}_A[i][j] * s->x[j];
        for (j = 0; j < {P}_N_INPUTS; ++j) acc += {P}_B[i][j] * w[j];
        x_next[i] = acc;
    }}
    for (i = 0; i < {P}_N_STATES; ++i) s->x[i] = x_next[i];
"""
        init = f"""    int i;
    for (i = 0; i < {P}_N_STATES; ++i) s->x[i] = {zero};"""
        scratch = f"    {ctype} x_next[{P}_N_STATES];\n"
    else:
        update, scratch = "    (void)s;  /* no state */\n", ""
        init = "    s->unused = 0;"
    d_rows = (f"        for (j = 0; j < {P}_N_INPUTS; ++j) du += {P}_D[i][j] * w[j];\n")
    return f"""/* {name}.c: generated by asecli export-controller; see {name}.h. Do not edit. */
#include "{name}.h"

/* The stored discrete realisation, row-major; exact {ctype} constants. */
{mats}
void {name}_init({name}_state *s)
{{
{init}
}}

/* The order of operations is the library's (asecli's discrete controller): the output
   from the state before the update, C x and D u summed separately, then
   x_next[i] = sum_j A[i][j] x[j] + sum_j B[i][j] u[j], each sum from index 0 upwards. */
void {name}_step({name}_state *s, const double u[], double y[])
{{
    {ctype} w[{P}_N_INPUTS];
    {ctype} y_next[{P}_N_OUTPUTS];
{scratch}    int i, j;
    for (j = 0; j < {P}_N_INPUTS; ++j)
{load}
    for (i = 0; i < {P}_N_OUTPUTS; ++i) {{
        {ctype} cx = {zero}, du = {zero};
{cx}{d_rows}        y_next[i] = cx + du;
    }}
{update}    for (i = 0; i < {P}_N_OUTPUTS; ++i) y[i] = y_next[i];
}}
"""


def float32_error_bound(controller, inputs) -> np.ndarray:
    """Bound on ``max_k |y_single[k] − y_double[k]|`` per output [output units] of the
    exported single-precision code against the double-precision discrete controller,
    both from rest, driven by ``inputs``.

    Derivation (docs/controller-export.md): with unit roundoff u = 2⁻²⁴, L = n + m and
    γ_L = L u / (1 − L u), one float step is the exact step of the double controller
    plus a local error |e_k| ≤ c (|A| |x̂_k| + |B| |u_k|) elementwise,
    c = 2u + u² + γ_L (1 + u)² + γ_L(2⁻⁵³) (coefficient and input rounding, the inner
    products, the double reference's own rounding). The state error ε_k = x̂_k − x_k
    obeys ε_(k+1) = A ε_k + e_k, so C ε_k = Σ_j C A^(k−1−j) e_j and

        |ŷ_k − y_k| ≤ W ē + c (max_k (|C| |x_k| + |D| |u_k|) + |C| 1 a),
        W = Σ_(i<K) |C A^i|,  ē = c (max_k (|A| |x_k| + |B| |u_k|) + |A| 1 a),

    where a ≥ max_k ‖ε_k‖∞ is a = c Σ S / (1 − c Σ ‖A‖∞) with Σ = Σ_(i<K) ‖A^i‖∞,
    S = max_k ‖|A| |x_k| + |B| |u_k|‖∞ (|x̂| ≤ |x| + a closes the loop on the float
    state). Maxima are elementwise over the run; x_k is the double controller's state.

    Parameters
    ----------
    controller : Controller or path
    inputs : array_like, shape (K, m)
        The input record in the controller's input order (SI units), one row per sample.

    Returns
    -------
    numpy.ndarray, shape (p,)
        The bound for each output.

    Raises
    ------
    InvalidInput
        Inputs of the wrong shape or non-finite.
    NumericalError
        c Σ ‖A‖∞ ≥ 1: the rounding can in the worst case grow without limit over this
        run, and no bound follows (a controller too close to instability for float).
    """
    from ..errors import NumericalError
    from ..io.controller import Controller, load_controller

    if not isinstance(controller, Controller):
        controller = load_controller(controller)
    Kd = controller.discrete
    n, m, p = controller.order, len(controller.inputs), len(controller.outputs)
    A = np.asarray(Kd.A, dtype=float).reshape(n, n)
    B = np.asarray(Kd.B, dtype=float).reshape(n, m)
    C = np.asarray(Kd.C, dtype=float).reshape(p, n)
    D = np.asarray(Kd.D, dtype=float).reshape(p, m)
    U = np.asarray(inputs, dtype=float)
    if U.ndim != 2 or U.shape[1] != m or U.shape[0] == 0 or not np.all(np.isfinite(U)):
        raise InvalidInput(f"inputs: must be a finite (K, {m}) array with K >= 1 (one column "
                           f"per controller input {controller.inputs}); got shape {U.shape}")
    u32 = _UNIT_ROUNDOFF["single"]
    L = n + m

    def gamma(u):
        return L * u / (1 - L * u)

    c = 2 * u32 + u32 ** 2 + gamma(u32) * (1 + u32) ** 2 + gamma(_UNIT_ROUNDOFF["double"])
    K = U.shape[0]
    X = np.empty((K, n))
    x = np.zeros(n)
    for k in range(K):
        X[k] = x
        x = A @ x + B @ U[k]
    absA, absB, absC, absD = np.abs(A), np.abs(B), np.abs(C), np.abs(D)
    local = np.abs(X) @ absA.T + np.abs(U) @ absB.T          # (K, n): |A||x_k| + |B||u_k|
    out = np.abs(X) @ absC.T + np.abs(U) @ absD.T            # (K, p): |C||x_k| + |D||u_k|
    sigma, W = 0.0, np.zeros((p, n))
    P, R = np.eye(n), C.copy()
    for _ in range(K):
        sigma += np.abs(P).sum(axis=1).max(initial=0.0)
        W += np.abs(R)
        P, R = P @ A, R @ A
    norm_a = absA.sum(axis=1).max(initial=0.0)
    growth = c * sigma * norm_a
    if growth >= 1:
        raise NumericalError(f"float32_error_bound: c Σ‖A^i‖ ‖A‖ = {growth:.3g} >= 1 over "
                             f"{K} samples: no bound on the single-precision rounding")
    a = c * sigma * local.max(initial=0.0) / (1 - growth)
    e_bar = c * (local.max(axis=0, initial=0.0) + absA.sum(axis=1) * a)
    return W @ e_bar + c * (out.max(axis=0) + absC.sum(axis=1) * a)
