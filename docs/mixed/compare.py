"""Mixed H2/H∞ design against the case's own design (H∞, H2 or D-K μ; docs/mixed.md,
"Mixed against the single robust design"): channel norms on the generalised plant, the
closed-loop instability limits on the physical plant and the z_q peaks, for each
controller file given.

    python docs/mixed/compare.py --out docs/mixed/comparison.json \\
        1 out/case01/K.json out/case01-mixed/K.json \\
        4 out/case04/K.json out/case04-mixed/K.json

Each triple is a case number, the case's own controller (``asecli synth N``) and the
mixed design's (``asecli synth docs/mixed/caseNN-mixed.toml``; ``-`` for the own
controller measures the mixed one alone, e.g. along a trade-off curve of
``--hinf-bound``); the reduced controllers beside them (``K.reduced.json``) are measured
too. The channels are those of the mixed
case file: γ∞ of its H∞ channel (AB13DD), H2 of its H2 channel (Gramian, strictly proper
part), and γ∞ of the whole weighted loop, which the H∞ design minimises. The limits are
the μ-method's (exact eigenvalue search on the δq channel), checked by the p-method
(plant rebuilt at each q) and the real-μ sweep, on the default q range of
``asecli analyze``; the bandwidth is that of θ_cmd → α at the design q, and the z_q
peaks those of the plunge and pitch z_q after a 1° θ_cmd step there (per degree; modes
below 1e-3 of the response set neither its time step nor its horizon, as for the
schedules: the D-K loops have a controller pole at -6e5 1/s beside a mode decaying at
0.2 1/s). Writes the JSON and a CSV beside it.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _norms(plant, K, channels):
    import control as ct
    import numpy as np

    from asecli.lti.abscissa import spectral_abscissa
    from asecli.lti.norms import h2_norm, hinf_norm
    from asecli.synthesis.riccati import closed_loop

    cl = closed_loop(plant.P, K, plant.n_meas, plant.n_ctrl)
    if not spectral_abscissa(cl.A) < 0:
        return {"weighted_loop_stable": False}

    def sub(sys, ch):
        cols = [list(sys.input_labels).index(s) for s in ch[0]]
        rows = [list(sys.output_labels).index(s) for s in ch[1]]
        return ct.ss(sys.A, sys.B[:, cols], sys.C[rows], sys.D[np.ix_(rows, cols)])

    hinf_ch, h2_ch = channels["hinf_channel"], channels["h2_channel"]
    return {"weighted_loop_stable": True,
            "gamma_inf_robustness": hinf_norm(sub(cl, hinf_ch)),
            "h2_performance": h2_norm(sub(cl, h2_ch), feedthrough=sub(plant.P, h2_ch).D),
            "weighted_hinf_norm": hinf_norm(cl)}


def _limits(case, controller, q_range):
    from asecli.closedloop import analysis as an
    from asecli.scheduling.verify import frozen_point

    model, U, q0 = case.model, case.design.speed, case.design.q
    mu = an.instability_limits(model, controller, U, q0, q_range)
    p = an.rebuilt_limits(model, controller, U, q0, q_range)
    rmu = an.real_mu_limits(model, controller, U, q0)
    at_q0 = frozen_point(case, controller, U, q0)   # bandwidth and z_q peaks at q0

    def q(x):
        return None if x is None else x.q

    return {"q_upper_Pa": q(mu.upper), "q_lower_Pa": q(mu.lower),
            "f_upper_hz": None if mu.upper is None else mu.upper.frequency_hz,
            "p_method_q_upper_Pa": q(p.upper), "p_method_q_lower_Pa": q(p.lower),
            "real_mu_q_upper_Pa": rmu["upper"] and rmu["upper"]["q"],
            "real_mu_q_lower_Pa": rmu["lower"] and rmu["lower"]["q"],
            "unstable_at_design": mu.unstable_at_design,
            "bandwidth_hz_at_q0": at_q0["bandwidth_hz"],
            "z_q_plunge_N_per_Pa_per_deg": at_q0["z_q_plunge_per_deg"],
            "z_q_pitch_Nm_per_Pa_per_deg": at_q0["z_q_pitch_per_deg"]}


def compare(number, own_file, mixed_file) -> list:
    from asecli.closedloop.standard import default_q_range, open_loop_flutter
    from asecli.io.cases import bundled_case, load_case
    from asecli.io.controller import load_controller
    from asecli.synthesis.design import mixed_channels, reduced_path

    case = load_case(bundled_case(number))
    mixed_case = load_case(HERE / f"case{number:02d}-mixed.toml")
    plant = case.plant()
    channels = mixed_channels(plant, mixed_case.mixed)
    ol = open_loop_flutter(case)
    q_range = default_q_range(case, ol["upper"]["q"] if ol["upper"] else None)
    rows = []
    designs = [("mixed", Path(mixed_file))]
    if own_file != "-":
        designs.insert(0, (case.synthesis, Path(own_file)))
    for design, path in designs:
        for order, p in (("full", path), ("reduced", reduced_path(path))):
            t0 = time.perf_counter()
            K = load_controller(p)
            syn = K.provenance.get("synthesis", {})
            row = {"case": number, "design": design, "controller": order,
                   "states": K.order, "file": str(p),
                   "synthesis_time_s": syn.get("synthesis_time_s", syn.get("time_s")),
                   "h2_bound": syn.get("h2_bound"), "gamma_bound": syn.get("gamma_bound"),
                   **_norms(plant, K.continuous, channels),
                   **_limits(case, K, q_range), "q_range_Pa": list(q_range)}
            row["measure_time_s"] = time.perf_counter() - t0
            print(f"case {number} {design} {order}: {row}", file=sys.stderr)
            rows.append(row)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, required=True, help="JSON file (CSV beside it)")
    ap.add_argument("triples", nargs="+", help="CASE OWN_K.json MIXED_K.json ...")
    a = ap.parse_args(argv)
    if len(a.triples) % 3:
        ap.error("give CASE OWN_K.json MIXED_K.json triples")
    rows = []
    for i in range(0, len(a.triples), 3):
        rows += compare(int(a.triples[i]), a.triples[i + 1], a.triples[i + 2])

    def clean(v):
        return None if isinstance(v, float) and not math.isfinite(v) else v

    rows = [{k: clean(v) for k, v in r.items()} for r in rows]
    a.out.write_text(json.dumps(rows, indent=1, allow_nan=False) + "\n")
    keys = [k for k in rows[0] if k not in ("file", "q_range_Pa")]
    with open(a.out.with_suffix(".csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
