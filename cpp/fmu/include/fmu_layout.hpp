#pragma once
// The variables of the FMU binary, declared once: the binary serves them and reports
// them (asecli_fmu_describe) to `asecli export-fmu`, which writes modelDescription.xml
// from that report, so the two cannot disagree.
#include <cstddef>

namespace ase::fmu {

// Real parameters, value reference = position.
enum Parameter {
    kQ,
    kSpeed,
    kAltitude,
    kMach,
    kFreeplayDeg,
    kRestitution,
    kFinStopDeg,
    kShaftStopDeg,
    kStopStiffness,
    kStopRestitution,
    // Fault slots (docs/fmu.md): kind code, start, end, value of each.
    kFault1Kind,
    kFault1Start,
    kFault1End,
    kFault1Value,
    kFault2Kind,
    kFault2Start,
    kFault2End,
    kFault2Value,
    kParameterCount
};

// Fault slots: kFault1Kind + kFaultStride * slot.
inline constexpr int kFaultSlots = 2, kFaultStride = 4;

struct ParameterInfo {
    const char* name;
    const char* unit;
    const char* description;
};

inline constexpr ParameterInfo kParameters[kParameterCount] = {
    {"q", "Pa", "dynamic pressure at the airspeed; < 0: from the ISA density at altitude"},
    {"speed", "m/s", "airspeed; <= 0: mach times the ISA speed of sound at altitude"},
    {"altitude", "m", "ISA altitude (used where speed <= 0 or q < 0)"},
    {"mach", "1", "Mach number (used where speed <= 0)"},
    {"freeplay_deg", "deg", "pitch freeplay half-width (total gap twice)"},
    {"restitution", "1", "contact coefficient of restitution in (0, 1]; 1 = no contact damper"},
    {"fin_stop_deg", "deg", "fin pitch travel stop at +-this; 0 = none"},
    {"shaft_stop_deg", "deg", "output shaft travel stop at +-this (plant, closed); 0 = none"},
    {"stop_stiffness", "N.m/rad", "travel stop stiffness; 0 = 100 k_alpha"},
    {"stop_restitution", "1", "travel stop coefficient of restitution in (0, 1]"},
#define ASE_FMU_FAULT_SLOT(n)                                                                 \
    {"fault" #n "_kind", "1",                                                                 \
     "fault kind: 0 none, 1 stuck, 2 hold, 3 dropout, 4 bias, 5 noise_burst, 6 current_loss, " \
     "7 stuck_current, 8 torque_constant, 9 jammed_shaft"},                                   \
        {"fault" #n "_start", "s", "fault start"},                                            \
        {"fault" #n "_end", "s", "fault end; 0 = permanent"},                                 \
        {"fault" #n "_value", "1",                                                            \
         "hold: period [s]; bias, noise_burst: bias, RMS [deg]; torque_constant: k_T factor"}
    ASE_FMU_FAULT_SLOT(1),
    ASE_FMU_FAULT_SLOT(2),
#undef ASE_FMU_FAULT_SLOT
};

// Enumeration parameter `integrator` (items 1 cvode, 2 exact).
inline constexpr unsigned kIntegratorRef = 50;
// The parameters' value references (0 .. kParameterCount - 1) end below it.
static_assert(kParameterCount <= static_cast<int>(kIntegratorRef),
              "parameter value references overlap kIntegratorRef");
inline constexpr int kIntegratorCvode = 1, kIntegratorExact = 2;

// Inputs kInputBase + i, outputs kOutputBase + j (the simulator's order).
inline constexpr unsigned kInputBase = 100;
inline constexpr unsigned kOutputBase = 200;
inline constexpr unsigned kMaxOutputs = 100;

// Files in resources/.
inline constexpr const char* kModelFile = "model.toml";
inline constexpr const char* kOptionsFile = "options.toml";
inline constexpr const char* kControllerFile = "K.json";
inline constexpr const char* kFmuFile = "fmu.toml";

}  // namespace ase::fmu
