"""FMI 2.0 co-simulation FMUs of the simulator (docs/fmu.md).

:func:`export_fmu` assembles an FMU: the prebuilt binary ``asecli_sim.so`` (built by
the package's CMake build from the engine, cpp/fmu, installed beside the extension
module), the model (and controller) files in ``resources/``, and ``modelDescription.xml``
written from what that binary reports for them (``asecli_fmu_describe``), so the
variables and value references cannot disagree with the binary.
"""
from __future__ import annotations

import ctypes
import hashlib
import json
import math
import shutil
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from typing import Optional
from xml.etree import ElementTree as ET

from ..errors import InvalidInput

__all__ = ["export_fmu", "fmu_binary", "MODEL_IDENTIFIER", "LOOPS"]

MODEL_IDENTIFIER = "asecli_sim"
LOOPS = ("aeroelastic", "plant", "closed")
_PLATFORM = "linux64"

# Units of the simulator's signals (SI, angles in rad) and of the parameters.
_UNITS = {"F_ext": "N", "M_ext": "N.m", "current": "A", "command": "rad", "h": "m",
          "alpha": "rad", "theta": "rad", "gap": "rad", "alpha_dot": "rad/s", "torque": "N.m",
          "sensor": "rad", "z_q_h": "N/Pa", "z_q_alpha": "N.m/Pa", "mode": "1"}
_BASE_UNITS = {"N": dict(kg="1", m="1", s="-2"), "N.m": dict(kg="1", m="2", s="-2"),
               "A": dict(A="1"), "rad": dict(rad="1"), "rad/s": dict(rad="1", s="-1"),
               "m": dict(m="1"), "m/s": dict(m="1", s="-1"), "Pa": dict(kg="1", m="-1", s="-2"),
               "deg": dict(rad="1", factor=repr(math.pi / 180)), "N/Pa": dict(m="2"),
               "N.m/Pa": dict(m="3"), "N.m/rad": dict(kg="1", m="2", s="-2", rad="-1"),
               "s": dict(s="1"), "1": {}}
_DESCRIPTIONS = {
    "F_ext": "external plunge force on the fin", "M_ext": "external pitch moment on the fin",
    "current": "motor current (held between steps)",
    "command": "fin angle command (sampled by the controller)",
    "h": "plunge", "alpha": "fin pitch", "theta": "shaft angle at the fin (motor / N)",
    "gap": "alpha - theta (freeplay gap)", "alpha_dot": "pitch rate",
    "torque": "motor torque (after saturation)", "sensor": "encoder reading of alpha",
    "command_out": "limited command", "z_q_h": "plunge force per dynamic pressure",
    "z_q_alpha": "pitch moment per dynamic pressure",
    "mode": "contact/saturation mode id (docs/simulation.md)"}


def fmu_binary() -> Path:
    """The FMU binary of this installation (beside ``asecli._core``)."""
    from .. import _core

    path = Path(_core.__file__).resolve().parent / "fmu" / f"{MODEL_IDENTIFIER}.so"
    if not path.is_file():
        raise InvalidInput(f"FMU binary {path} not found: this asecli was built without it "
                           "(reinstall asecli from source)")
    if sys.platform != "linux":
        raise InvalidInput(f"FMU export builds {_PLATFORM} binaries only (this is {sys.platform})")
    return path


def _describe(binary: Path, model: Path, options: str) -> dict:
    """The variables the binary serves for the model file and options text."""
    lib = ctypes.CDLL(str(binary))
    fn = lib.asecli_fmu_describe
    fn.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_size_t,
                   ctypes.POINTER(ctypes.c_size_t)]
    fn.restype = ctypes.c_int
    need = ctypes.c_size_t(0)
    fn(str(model).encode(), options.encode(), None, 0, ctypes.byref(need))
    buf = ctypes.create_string_buffer(need.value)
    rc = fn(str(model).encode(), options.encode(), buf, need.value, ctypes.byref(need))
    text = buf.value.decode()
    if rc != 0:
        raise InvalidInput(text)
    return json.loads(text)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string
    return repr(v)


def _options_text(loop, *, sensor, saturate, output_rate, cvode, limiter) -> str:
    """The options of the export that are not FMU parameters (docs/c-api.md: Options);
    top-level keys first, then the tables."""
    lines = [f'loop = "{loop}"', f"saturate = {_toml_value(saturate)}",
             f"output_rate = {output_rate!r}"]
    for table, values in (("sensor", sensor), ("cvode", cvode), ("limiter", limiter)):
        if values:
            lines.append(f"[{table}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in values.items()]
    return "\n".join(lines) + "\n"


def _model_description(name, guid, desc, starts, integrator, description) -> bytes:
    root = ET.Element("fmiModelDescription", fmiVersion="2.0", modelName=name, guid=guid,
                      description=description, generationTool=f"asecli {_version()}",
                      variableNamingConvention="flat", numberOfEventIndicators="0")
    ET.SubElement(root, "CoSimulation", modelIdentifier=MODEL_IDENTIFIER,
                  canHandleVariableCommunicationStepSize="true",
                  canGetAndSetFMUstate="true", canSerializeFMUstate="true",
                  canInterpolateInputs="false", canRunAsynchronuously="false",
                  canBeInstantiatedOnlyOncePerProcess="false",
                  canNotUseMemoryManagementFunctions="true", needsExecutionTool="false",
                  providesDirectionalDerivative="false")
    units = ET.SubElement(root, "UnitDefinitions")
    used = sorted({p["unit"] for p in desc["parameters"]}
                  | {_UNITS[v["name"]] for v in desc["inputs"] + desc["outputs"]
                     if v["name"] in _UNITS})
    for u in used:
        e = ET.SubElement(units, "Unit", name=u)
        ET.SubElement(e, "BaseUnit", **_BASE_UNITS[u])
    types = ET.SubElement(root, "TypeDefinitions")
    enum = ET.SubElement(ET.SubElement(types, "SimpleType", name="Integrator"), "Enumeration")
    for item, value in desc["integrator_items"].items():
        ET.SubElement(enum, "Item", name=item, value=str(value),
                      description={"cvode": "SUNDIALS CVODE (BDF, contact root finding)",
                                   "exact": "matrix exponential between contact events"}[item])
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime="10.0",
                  stepSize=repr(1.0 / 2500.0))
    mv = ET.SubElement(root, "ModelVariables")
    outputs = []

    def var(name, vr, causality, variability, description, **attrs):
        sv = ET.SubElement(mv, "ScalarVariable", name=name, valueReference=str(vr),
                           causality=causality, variability=variability,
                           description=description, **attrs)
        return sv

    for p in desc["parameters"]:
        sv = var(p["name"], p["vr"], "parameter", "fixed", p["description"])
        ET.SubElement(sv, "Real", start=repr(float(starts[p["name"]])), unit=p["unit"])
    sv = var("integrator", desc["integrator_vr"], "parameter", "fixed", "integrator")
    ET.SubElement(sv, "Enumeration", declaredType="Integrator", start=str(integrator))
    for v in desc["inputs"]:
        sv = var(v["name"], v["vr"], "input", "continuous", _DESCRIPTIONS.get(v["name"], ""))
        ET.SubElement(sv, "Real", start="0.0", **_unit(v["name"]))
    inputs = {v["name"] for v in desc["inputs"]}
    for v in desc["outputs"]:
        # FMI names are unique: an output sharing an input's name (the closed loop's
        # limited command, the plant loop's current) gets "_out".
        name = v["name"] + "_out" if v["name"] in inputs else v["name"]
        sv = var(name, v["vr"], "output", "continuous", _DESCRIPTIONS.get(
            "command_out" if v["name"] == "command" else v["name"], ""))
        ET.SubElement(sv, "Real", **_unit(v["name"]))
        outputs.append(len(mv))  # 1-based index of the variable
    ms = ET.SubElement(root, "ModelStructure")
    out = ET.SubElement(ms, "Outputs")
    init = ET.SubElement(ms, "InitialUnknowns")
    for k in outputs:
        ET.SubElement(out, "Unknown", index=str(k))
        ET.SubElement(init, "Unknown", index=str(k))
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8")


def _unit(name):
    return {"unit": _UNITS[name]} if name in _UNITS else {}


def _version():
    from .. import __version__

    return __version__


def export_fmu(target, out, *, loop: Optional[str] = None, controller=None,
               q: Optional[float] = None, speed: Optional[float] = None,
               freeplay_deg: float = 0.0, restitution: float = 1.0, integrator: str = "cvode",
               quantise: bool = True, noise_lsb: float = 1.0, seed: int = 1,
               saturate: bool = True, discrete: bool = True, output_rate: float = 2500.0,
               rtol: float = 1e-8, atol: float = 1e-10, max_steps: int = 100000,
               max_command_deg: float = math.inf, max_rate_deg_s: float = math.inf,
               fin_stop_deg: float = 0.0, shaft_stop_deg: float = 0.0,
               stop_stiffness: float = 0.0, stop_restitution: float = 1.0) -> Path:
    """Write the FMI 2.0 co-simulation FMU ``out`` of ``target`` (a model file, or a
    case: a case file or bundled case number 1-13) and return its path.

    ``loop``: "aeroelastic" (shaft grounded), "plant" (EMA driven by the input current)
    or "closed" (with ``controller``, a controller file such as K.json: the discrete
    Tustin controller, or the continuous one with ``discrete`` False); default
    "closed" for a case with a controller, else "aeroelastic". The flight condition is
    the model's flight point (a case: its design point), ``q`` [Pa] and ``speed``
    [m/s] overriding it as in ``asecli simulate``; they become the start values of the
    FMU parameters, with ``freeplay_deg``, ``restitution``, the travel stops
    (``fin_stop_deg``, ``shaft_stop_deg``: 0 = none; ``stop_stiffness``, 0 = 100 k_α;
    ``stop_restitution``; docs/simulation.md: Travel stops) and ``integrator``. The
    sensor (``quantise``, ``noise_lsb``, ``seed``: the closed loop's encoder), torque
    saturation, CVODE tolerances and the command limiter are fixed in the FMU."""
    from ..engine.model import load_model
    from ..io.cases import Case, as_case, case_file

    out = Path(out)
    if out.suffix != ".fmu":
        raise InvalidInput(f"output {out}: the file name must end in .fmu")
    case = None
    if isinstance(target, Case):
        case = target
    elif isinstance(target, int) or (isinstance(target, str) and target.isdigit()):
        case = as_case(target)
    else:
        p = Path(target)
        if not p.is_file():
            raise InvalidInput(f"{p}: no such model or case file")
        try:
            import tomllib

            is_case = "case" in tomllib.loads(p.read_text())
        except (ValueError, UnicodeDecodeError):
            is_case = False  # the model loader reports the problem
        if is_case:
            case = as_case(case_file(p))
    model_path = Path(case.model_path if case is not None else target)
    model = case.model if case is not None else load_model(model_path)
    if model.compressible:
        raise InvalidInput(f"{model_path}: {model.regime} models read the installed aero "
                           "tables, which an FMU does not carry yet; export an incompressible "
                           "model")
    if loop is None:
        loop = "closed" if controller is not None else "aeroelastic"
    if loop not in LOOPS:
        raise InvalidInput(f"--loop {loop!r}: must be one of {', '.join(LOOPS)}")
    if (loop == "closed") != (controller is not None):
        raise InvalidInput("--loop closed needs --controller K.json" if loop == "closed"
                           else f"--controller goes with --loop closed, not {loop}")
    if integrator not in ("cvode", "exact"):
        raise InvalidInput(f"integrator {integrator!r}: must be 'cvode' or 'exact'")

    if case is not None:
        d = case.design
        altitude, mach, U, qq = d.altitude, d.mach, d.speed, d.q
    else:
        f = model.data.flight
        U, qq = f.resolved_speed, f.dynamic_pressure
        altitude = f.altitude if f.by_altitude else 0.0
        mach = f.mach if f.by_altitude else 0.0
    U = U if speed is None else speed
    qq = qq if q is None else q
    starts = {"q": qq, "speed": U, "altitude": altitude, "mach": mach,
              "freeplay_deg": freeplay_deg, "restitution": restitution,
              "fin_stop_deg": fin_stop_deg, "shaft_stop_deg": shaft_stop_deg,
              "stop_stiffness": stop_stiffness, "stop_restitution": stop_restitution}
    # Fault slots (docs/fmu.md): empty at the start; a run sets them as parameters.
    starts.update({f"fault{n}_{field}": 0.0 for n in (1, 2)
                   for field in ("kind", "start", "end", "value")})
    for k, v in starts.items():
        if not (isinstance(v, (int, float)) and math.isfinite(v)):
            raise InvalidInput(f"{k} = {v!r}: must be a finite number")

    sensor = ({"quantise": bool(quantise), "noise_lsb": float(noise_lsb), "seed": int(seed)}
              if loop == "closed" else {})
    limiter = {k: float(v) for k, v in (("max_amplitude_deg", max_command_deg),
                                        ("max_rate_deg_s", max_rate_deg_s)) if math.isfinite(v)}
    base = _options_text(loop, sensor=sensor, saturate=saturate, output_rate=float(output_rate),
                         cvode={"rtol": float(rtol), "atol": float(atol),
                                "max_steps": int(max_steps)}, limiter=limiter)
    if loop == "closed" and not discrete:
        base = 'controller_form = "continuous"\n' + base
    binary = fmu_binary()
    with tempfile.TemporaryDirectory(prefix="asecli-fmu-") as tmp:
        res = Path(tmp) / "resources"
        res.mkdir()
        shutil.copyfile(model_path, res / "model.toml")
        (res / "options.toml").write_text(base)
        # The options the binary composes from the parameters (altitude and mach only
        # serve when speed <= 0 or q < 0).
        head = "".join(f"{k} = {_toml_value(float(starts[k]))}\n"
                       for k in ("speed", "q", "freeplay_deg", "restitution"))
        stops = {k: float(starts[s]) for k, s in (("fin_deg", "fin_stop_deg"),
                                                  ("shaft_deg", "shaft_stop_deg")) if starts[s]}
        if stops:  # as the binary writes them (an inline table: base holds tables)
            stops.update(stiffness=float(stop_stiffness), restitution=float(stop_restitution))
            head += ("stops = { " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in stops.items())
                     + " }\n")
        head += f'integrator = "{integrator}"\n'
        if loop == "closed":
            shutil.copyfile(controller, res / "K.json")
            head += f"controller = {_toml_value(str(res / 'K.json'))}\n"
        # The binary checks every option now, as the FMU will at initialisation.
        try:
            desc = _describe(binary, res / "model.toml", head + base)
        except InvalidInput as e:  # name the user's file, not the scratch copy
            raise InvalidInput(str(e).replace(str(res / "model.toml"), str(model_path))) from None
        items = desc["integrator_items"]
        digest = hashlib.sha256()
        for f in sorted(res.iterdir()):
            digest.update(f.name.encode() + b"\0" + f.read_bytes())
        digest.update(json.dumps([starts, integrator, desc], sort_keys=True).encode())
        digest.update(binary.read_bytes())
        guid = "{" + str(uuid.UUID(digest.hexdigest()[:32])) + "}"
        fmu_toml = (f'guid = "{guid}"\ninputs = {len(desc["inputs"])}\n'
                    f'controller = {_toml_value(loop == "closed")}\n[start]\n'
                    + "".join(f"{k} = {_toml_value(float(v))}\n" for k, v in starts.items())
                    + f"integrator = {items[integrator]}\n")
        (res / "fmu.toml").write_text(fmu_toml)
        label = (f"case {case.number}" if case is not None and case.number is not None
                 else model.name)
        xml = _model_description(
            out.stem, guid, desc, starts, items[integrator],
            f"asecli {loop} loop of {label} ({model.name}, {model.regime})")
        out.parent.mkdir(parents=True, exist_ok=True)
        licence = binary.parent / "FMI2-LICENSE.txt"
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", xml)
            z.write(binary, f"binaries/{_PLATFORM}/{MODEL_IDENTIFIER}.so")
            for f in sorted(res.iterdir()):
                z.write(f, f"resources/{f.name}")
            if licence.is_file():
                z.write(licence, "documentation/licenses/FMI2-LICENSE.txt")
    return out
