"""``export-fmu``: an FMI 2.0 co-simulation FMU of the simulator (docs/fmu.md)."""
from __future__ import annotations

from ..defaults import SAMPLE_RATE_HZ, SIM_ATOL, SIM_MAX_STEPS, SIM_RTOL
from .common import add_command, emit, examples, output_options

EPILOG = examples(
    "asecli export-fmu data/models/model1.toml --q 500 --freeplay-deg 0.2 -o model1.fmu",
    "asecli export-fmu data/models/model1.toml --loop plant -o model1-plant.fmu",
    "asecli export-fmu 1 --loop closed --controller out/case01/K.reduced.json -o case1.fmu")


def register(sub):
    p = add_command(sub, "export-fmu", cmd_export_fmu, epilog=EPILOG,
                    help="write an FMI 2.0 co-simulation FMU of the simulation (model or case)")
    p.add_argument("target", metavar="MODEL|CASE",
                   help="model file, or a case (file or 1-13; its design point)")
    p.add_argument("--loop", choices=("aeroelastic", "plant", "closed"),
                   help="aeroelastic: shaft grounded; plant: EMA driven by the input current; "
                        "closed: with --controller (default closed with a controller, else "
                        "aeroelastic)")
    p.add_argument("--controller", metavar="K.json", help="controller file (closed loop)")
    p.add_argument("-o", "--output", required=True, metavar="NAME.fmu", help="FMU to write")
    p.add_argument("--q", type=float, help="start value of parameter q [Pa] (default the "
                   "model's flight point, a case's design q)")
    p.add_argument("--speed", type=float, help="start value of parameter speed [m/s]")
    p.add_argument("--freeplay-deg", type=float, default=0.0, metavar="D",
                   help="start value of parameter freeplay_deg")
    p.add_argument("--restitution", type=float, default=1.0,
                   help="start value of parameter restitution")
    p.add_argument("--fin-stop-deg", type=float, default=0.0,
                   help="start value of parameter fin_stop_deg (0 = no fin travel stop)")
    p.add_argument("--shaft-stop-deg", type=float, default=0.0,
                   help="start value of parameter shaft_stop_deg (0 = no shaft travel stop)")
    p.add_argument("--stop-stiffness", type=float, default=0.0,
                   help="start value of parameter stop_stiffness [N m/rad] (0 = 100 k_alpha)")
    p.add_argument("--stop-restitution", type=float, default=1.0,
                   help="start value of parameter stop_restitution")
    p.add_argument("--integrator", choices=("cvode", "exact"), default="cvode",
                   help="start value of parameter integrator")
    p.add_argument("--output-rate", type=float, default=SAMPLE_RATE_HZ, metavar="HZ",
                   help="the simulator's output grid [Hz] (continuous controllers sample "
                        "the sensor on it)")
    p.add_argument("--rtol", type=float, default=SIM_RTOL, help="CVODE relative tolerance")
    p.add_argument("--atol", type=float, default=SIM_ATOL, help="CVODE absolute tolerance")
    p.add_argument("--max-steps", type=int, default=SIM_MAX_STEPS,
                   help="CVODE steps per output interval")
    g = p.add_argument_group("closed loop (fixed in the FMU)")
    g.add_argument("--no-quantise", action="store_true", help="ideal sensor (no quantiser)")
    g.add_argument("--noise-lsb", type=float, default=1.0, help="uniform sensor noise [±LSB]")
    g.add_argument("--seed", type=int, default=1, help="noise seed")
    g.add_argument("--no-saturation", action="store_true", help="no torque saturation")
    g.add_argument("--continuous", action="store_true",
                   help="continuous controller instead of the discrete (Tustin) one")
    output_options(p)


def cmd_export_fmu(a):
    from ..fmu import export_fmu

    path = export_fmu(a.target, a.output, loop=a.loop, controller=a.controller, q=a.q,
                      speed=a.speed, freeplay_deg=a.freeplay_deg, restitution=a.restitution,
                      integrator=a.integrator, quantise=not a.no_quantise,
                      noise_lsb=a.noise_lsb, seed=a.seed, saturate=not a.no_saturation,
                      discrete=not a.continuous, output_rate=a.output_rate, rtol=a.rtol,
                      atol=a.atol, max_steps=a.max_steps, fin_stop_deg=a.fin_stop_deg,
                      shaft_stop_deg=a.shaft_stop_deg, stop_stiffness=a.stop_stiffness,
                      stop_restitution=a.stop_restitution)
    emit({"fmu": str(path)}, a.json, f"wrote {path}")
