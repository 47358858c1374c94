"""``export-controller``: a controller file as C99 source for flight software
(docs/controller-export.md)."""
from __future__ import annotations

from .common import add_command, emit, examples, output_options

EPILOG = examples(
    "asecli export-controller out/case01/K.reduced.json --lang c --out fsw/",
    "asecli export-controller data/controllers/case01-K.reduced.json --lang c --name pitch_ctrl "
    "--precision single --out fsw/ --json")


def register(sub):
    p = add_command(sub, "export-controller", cmd_export_controller, epilog=EPILOG,
                    help="write a controller file's discrete controller as C source (N.h, N.c)")
    p.add_argument("controller", metavar="K.json",
                   help="controller file (JSON, as written by 'asecli synth')")
    p.add_argument("--lang", required=True, choices=("c",), help="target language (C99)")
    p.add_argument("--name", metavar="N",
                   help="C prefix of the files, types, functions and macros (default the "
                        "file's stem as an identifier: K.reduced.json -> K_reduced)")
    p.add_argument("--precision", choices=("double", "single"), default="double",
                   help="type of the coefficients, state and arithmetic")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for N.h and N.c")
    output_options(p)


def cmd_export_controller(a):
    from ..codegen import export_controller_c

    e = export_controller_c(a.controller, a.out, name=a.name, precision=a.precision)
    signals = ", ".join(f"{n} [{u}]" for n, u in e.inputs) + " -> " + \
        ", ".join(f"{n} [{u}]" for n, u in e.outputs)
    emit(e.to_dict(), a.json,
         f"wrote {e.header}\nwrote {e.source}\n{e.name}_step every {e.sample_time:g} s "
         f"({1 / e.sample_time:g} Hz, {e.states} states, {e.precision}): {signals}")
