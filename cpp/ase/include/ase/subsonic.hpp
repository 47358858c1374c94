#pragma once
// Subsonic compressible indicial functions (docs/user-guide.md: Regimes and their validity): the Mazelsky–Drischler
// tables (M 0.5, 0.6, 0.7), a generic model for any 0 < M <= 0.8, the physical
// limit checks, and the reduced (refitted) realisation.
//
// "Primed" sets are in Mazelsky's notation: pitch about the 3/4-chord point, moment
// about the 1/4-chord point. mazelsky_to_elastic_axis (indicial.hpp) converts them.
#include <string>
#include <vector>

#include "ase/indicial.hpp"

namespace ase {

// The tabulated Mach numbers, ascending.
const std::vector<double>& mazelsky_machs();

// Primed set at one tabulated Mach (|mach - M_tab| <= 1e-9) read from
// `data_dir`/mazelsky_drischler.toml; source "mazelsky-drischler". With
// corrected_m4 the M 0.5 φ'_cMq row is replaced by its corrected version (see
// corrected_m4_row). Throws InvalidInput for an untabulated Mach (naming the
// tabulated ones), a missing or malformed file.
IndicialSet mazelsky_drischler(double mach, const std::string& data_dir,
                               bool corrected_m4 = false);

// Primed set at `mach` (|mach - M_file| <= 1e-9) from a user's TOML file in the
// layout of mazelsky_drischler.toml ([[set]] tables with mach, phi_c, phi_cM,
// phi_cq, phi_cMq = {b0, b, beta}), any subsonic Mach; source = path. Throws
// InvalidInput for a missing or malformed file or a Mach the file does not hold.
IndicialSet load_indicial_file(const std::string& path, double mach);

// A φ'_cMq row with its exponents β_i and its b0 kept and its amplitudes changed
// so that the initial value is piston theory, -1/(24πM), exactly, with the least
// L2 change of the curve on s ∈ [0, s_max] (rationale in subsonic.cpp). Throws
// InvalidInput for an invalid row, mach outside (0, 1) or s_max <= 0.
ExponentialSum corrected_m4_row(const ExponentialSum& published, double mach,
                                double s_max = 35.0);

// One physical limit of one primed function: piston theory at s = 0
// (φ'_c = 2/(πM), φ'_cM = φ'_cq = -1/(2πM), φ'_cMq = -1/(24πM)) and
// Prandtl–Glauert at s → ∞ (φ'_c = 1/β, φ'_cM = 0, φ'_cq = 0, φ'_cMq = -1/(16β)).
struct LimitCheck {
    std::string function;  // "phi'_c", "phi'_cM", "phi'_cq", "phi'_cMq"
    std::string limit;     // "initial (piston theory)" | "final (Prandtl-Glauert)"
    double value = 0.0;
    double expected = 0.0;
    bool pass = false;
};
// All eight checks of a primed subsonic set. A check passes when
// |value - expected| <= tolerance * max(|expected|, reference) where reference is
// the scale of the function's own b0 and φ'(0) (so a zero expected value is judged
// against the size of the function). The tolerance default covers the 3-4 digit
// rounding of the published tables.
std::vector<LimitCheck> check_subsonic_limits(const IndicialSet& primed,
                                              double tolerance = 0.05);

// Generic compressible model (Leishman's indicial approximations, documented in
// subsonic.cpp) for 0 < M <= 0.8, primed notation, source "generic-subsonic".
// Throws InvalidInput outside that range.
IndicialSet generic_subsonic(double mach);

// Reduced realisation of an EA-notation set: φ_cM, φ_cq, φ_cMq refit to `terms`
// exponentials on s ∈ [0, options.s_max] with b0 fixed to the exact constant term
// (the source's method); φ_c is kept. Residuals are Σ (fit - exact)^2 on the samples.
struct ReducedSet {
    IndicialSet set;
    double residual_cM = 0.0, residual_cq = 0.0, residual_cMq = 0.0;
};
ReducedSet reduce_indicial_set(const IndicialSet& ea, int terms,
                               const FitOptions& options = {});

}  // namespace ase
