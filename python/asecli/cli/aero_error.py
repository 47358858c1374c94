"""``asecli aero-error``: a controller's closed-loop limits on its case's design model, on
fits of increasing order and with the exact aerodynamics (docs/aero-error.md)."""
from __future__ import annotations

from .common import add_command, emit, examples, load_case, output_options, stage


def register(sub):
    ae = add_command(sub, "aero-error", cmd_aero_error,
                     help="closed-loop limits with fits of increasing order and with exact "
                          "aerodynamics",
                     epilog=examples("asecli aero-error 1 --controller "
                                     "data/controllers/case01-K.reduced.json",
                                     "asecli aero-error 1 --controller out/case01/K.reduced.json "
                                     "--orders 1 2 4 --json"))
    ae.add_argument("case", help="case file, or 1-13 for the bundled data/cases/caseNN.toml")
    ae.add_argument("--controller", required=True, metavar="K.json",
                    help="controller file (JSON, as written by 'asecli synth')")
    ae.add_argument("--orders", type=int, nargs="+", choices=range(1, 9), metavar="N",
                    help="fit orders: exponentials per function, 1-8 (default: all that the "
                         "regime's fit takes; supersonic from 2)")
    ae.add_argument("--q-range", type=float, nargs=2, metavar=("LO", "HI"),
                    help="searched range of absolute q [Pa] (default: the closed-loop "
                         "analyses' range)")
    output_options(ae)


def cmd_aero_error(a):
    from ..io.controller import load_controller
    from ..studies.aero_error import aero_error, table_lines

    case = load_case(a.case)
    K = load_controller(a.controller)
    r = aero_error(case, K, q_range=a.q_range, orders=a.orders, progress=stage(a))
    emit(r, a.json, "\n".join(table_lines(r)))
