"""Case runner commands: ``case`` (one case study end to end) and ``reproduce`` (all of
them and the comparison report)."""
from __future__ import annotations

from .common import add_command, case_arg, emit, examples, progress_bar, runner_options, stage


def register(sub):
    c = add_command(sub, "case", cmd_case,
                    help="one case study end to end: synthesis, reduction, analyses, "
                         "simulations, report",
                    epilog=examples("asecli case 1 --report out/case01",
                                    "asecli case 3 --report out/case03 --jobs 2 --reference "
                                    "published.toml",
                                    "asecli case data/cases/case10.toml --report out/case10 "
                                    "--quick",
                                    "asecli case 1 --scheduler tcp://10.0.0.5:8786"))
    c.add_argument("case", help="1-13 (bundled case) or a case file")
    runner_options(c)
    r = add_command(sub, "reproduce", cmd_reproduce,
                    help="all case studies and the comparison report",
                    epilog=examples("asecli reproduce --report out/all --jobs 2",
                                    "asecli reproduce --report out/quick --quick --cases 1 4 10"))
    r.add_argument("--cases", type=int, nargs="+", metavar="N", help="subset of 1-13")
    runner_options(r)


def _setup(a):
    """Grid, cache and reference of ``case``/``reproduce``; the reference file is read
    before any computation so that a bad one is refused at once."""
    from ..runner.cache import StageCache
    from ..runner.case_study import FULL, QUICK

    from ..defaults import MAX_JOBS

    if a.jobs is None:
        a.jobs = 1  # None only tells an explicit --jobs (excluded with --scheduler) apart
    if not 1 <= a.jobs <= MAX_JOBS:
        from ..errors import InvalidInput

        raise InvalidInput(f"--jobs {a.jobs}: must be in [1, {MAX_JOBS}]")
    ref = None
    if a.reference:
        from ..io.reference import load_reference

        ref = load_reference(a.reference)
    return QUICK if a.quick else FULL, StageCache(a.cache, force=a.force), ref


def _reference_line(s):
    return (f"reference: {s['reference']['checked']} values, "
            f"{s['reference']['disagreements']} outside tolerance")


def cmd_case(a):
    from ..runner.case_study import run_case

    grid, cache, ref = _setup(a)
    s = run_case(case_arg(a.case), a.report, grid=grid, cache=cache, jobs=a.jobs,
                 timeout=a.timeout, reference=ref, progress=stage(a), scheduler=a.scheduler)
    d, an = s["design"], s["analysis"]

    def lim(q, f):
        return "none in range" if q is None else f"{q:.1f} Pa at {f:.3f} Hz"

    norm = d["weighted_norm_reduced"]
    lines = [f"case {s['case']} ({d['method']}-method, {d['type']}): controller "
             f"{d['controller_states']} → {d['reduced_states']} states, reduced weighted norm "
             f"{norm if norm is None else format(norm, '.5g')}",
             f"upper instability {lim(an['q_upper'], an['f_upper_hz'])}, lower "
             f"{lim(an['q_lower'], an['f_lower_hz'])} (open loop "
             f"{lim(an['open_loop']['q_upper'], an['open_loop']['f_upper_hz'])})"]
    if "reference" in s:
        lines.append(_reference_line(s))
    if a.report:
        lines.append(f"report written to {a.report}")
    emit(s, a.json, "\n".join(lines))


def cmd_reproduce(a):
    from ..errors import NumericalError
    from ..runner.reproduce import ALL_CASES, reproduce

    grid, cache, ref = _setup(a)
    s = reproduce(a.report, cases=a.cases or ALL_CASES, grid=grid, cache=cache, jobs=a.jobs,
                  timeout=a.timeout, reference=ref, progress=progress_bar(a), say=stage(a),
                  scheduler=a.scheduler)

    def q(x):
        return "none in range" if x is None else f"{x:.1f} Pa"

    lines = [f"{len(s['cases'])} cases ({s['grid']} grid) in {s['time_s']:.0f} s"]
    lines += [f"  case {r['case']:2d}: " + (r["error"] if "error" in r else
              f"q upper {q(r['q_upper'])}, lower {q(r['q_lower'])}") for r in s["cases"]]
    if "reference" in s:
        lines.append(_reference_line(s))
    if a.report:
        lines.append(f"report written to {a.report}")
    emit(s, a.json, "\n".join(lines))
    if s["failed"]:
        raise NumericalError(f"cases {s['failed']} failed (see the report)")
