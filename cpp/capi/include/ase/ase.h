/* C API of the asecli simulation engine (docs/c-api.md): a plain C99 interface to
 * ase::sim::Simulator for test harnesses, FMUs and other languages.
 *
 *   ase_sim* sim = NULL;
 *   if (ase_sim_create("model1.toml", "freeplay_deg = 0.2\nq = 500\n", &sim) != ASE_OK) {
 *       fprintf(stderr, "%s\n", ase_last_error());
 *       return 2;
 *   }
 *   size_t m_ext, gap;
 *   ase_sim_input_index(sim, "M_ext", &m_ext);
 *   ase_sim_output_index(sim, "gap", &gap);
 *   ase_sim_set_input(sim, m_ext, 1.0);
 *   ase_sim_advance(sim, 0.01);            // integrates to t = 0.01 s
 *   double y;
 *   ase_sim_get_output(sim, gap, &y);
 *   ase_sim_free(sim);
 *
 * Conventions:
 *   - Every function but ase_sim_free, ase_last_error and ase_version returns an
 *     ase_status; on anything but ASE_OK, ase_last_error() holds a one-line message
 *     (naming the file, key or value at fault) for the calling thread, and the outputs
 *     are left untouched.
 *   - No C++ exception crosses this interface.
 *   - Handles are independent (no shared mutable state): different handles may be used
 *     from different threads at the same time; calls on one handle are serialised by
 *     a lock of its own, so a handle may also be shared between threads.
 *   - SI units, angles in rad (the options text uses the units in its key names).
 */
#ifndef ASE_ASE_H
#define ASE_ASE_H

#include <stddef.h>

#if defined(_WIN32)
#define ASE_C_API __declspec(dllexport)
#else
#define ASE_C_API __attribute__((visibility("default")))
#endif

#ifdef __cplusplus
extern "C" {
#endif

typedef enum ase_status {
    ASE_OK = 0,
    ASE_INVALID_INPUT = 1,   /* bad argument, file, key, name or state blob */
    ASE_NUMERICAL_ERROR = 2, /* valid input, failed computation (integration, events) */
    ASE_INTERNAL_ERROR = 3   /* anything else (out of memory, a defect) */
} ase_status;

typedef struct ase_sim ase_sim; /* opaque simulator handle */

/* Message of the last failed call on this thread ("" when none); valid until the next
 * call on this thread. */
ASE_C_API const char* ase_last_error(void);
/* Engine version, "MAJOR.MINOR.PATCH". */
ASE_C_API const char* ase_version(void);

/* Builds a simulator of the model file at model_path (docs/model-format.md) with the
 * options given as TOML text (docs/c-api.md, "Options"); NULL or "" = the defaults
 * (aeroelastic loop, CVODE, the model's flight point, no freeplay). t = 0, zero inputs. */
ASE_C_API ase_status ase_sim_create(const char* model_path, const char* options_toml,
                                    ase_sim** out);
/* Frees the handle (NULL is ignored). */
ASE_C_API void ase_sim_free(ase_sim* sim);

/* Inputs ("F_ext" [N], "M_ext" [N m], then "current" [A] in the plant loop or
 * "command" [rad] in the closed loop) and outputs (see docs/c-api.md), by position. */
ASE_C_API ase_status ase_sim_input_count(const ase_sim* sim, size_t* count);
ASE_C_API ase_status ase_sim_output_count(const ase_sim* sim, size_t* count);
/* Name of input/output `index`; the string lives as long as the handle. */
ASE_C_API ase_status ase_sim_input_name(const ase_sim* sim, size_t index, const char** name);
ASE_C_API ase_status ase_sim_output_name(const ase_sim* sim, size_t index, const char** name);
/* Position of a named input/output; ASE_INVALID_INPUT for an unknown name. */
ASE_C_API ase_status ase_sim_input_index(const ase_sim* sim, const char* name, size_t* index);
ASE_C_API ase_status ase_sim_output_index(const ase_sim* sim, const char* name, size_t* index);

/* Holds input `index` at `value` (finite) from now on. */
ASE_C_API ase_status ase_sim_set_input(ase_sim* sim, size_t index, double value);
/* Integrates to time t [s] (t >= the current time; equal is a no-op). */
ASE_C_API ase_status ase_sim_advance(ase_sim* sim, double t);
/* Current time [s]. */
ASE_C_API ase_status ase_sim_time(const ase_sim* sim, double* t);
/* Moves the clock to t [s] (finite, >= 0) without integrating; the state is kept. */
ASE_C_API ase_status ase_sim_set_time(ase_sim* sim, double t);
/* Output `index` at the current time. */
ASE_C_API ase_status ase_sim_get_output(const ase_sim* sim, size_t index, double* value);
/* All outputs at the current time into out[0 .. count-1] (count = ase_sim_output_count). */
ASE_C_API ase_status ase_sim_get_outputs(const ase_sim* sim, double* out, size_t count);

/* Flight condition from now on: airspeed [m/s] (> 0), density [kg/m^3] (> 0), Mach
 * (NaN = unchanged / not used by the model's regime). Aerodynamic states carry over
 * (docs/simulation.md); ASE_INVALID_INPUT where the regime cannot change. */
ASE_C_API ase_status ase_sim_set_flight(ase_sim* sim, double speed, double density,
                                        double mach);

/* Complete state (plant, controller, encoder noise generator, contact mode, time, held
 * inputs, flight condition) as an opaque blob. Size query: buffer NULL (or capacity too
 * small, then ASE_INVALID_INPUT) writes the size needed to *size. */
ASE_C_API ase_status ase_sim_get_state(const ase_sim* sim, void* buffer, size_t capacity,
                                       size_t* size);
/* Restores a blob of ase_sim_get_state from a simulator of the same model and options;
 * ASE_INVALID_INPUT (state unchanged) for a foreign or corrupt blob. */
ASE_C_API ase_status ase_sim_set_state(ase_sim* sim, const void* buffer, size_t size);
/* Back to t = 0, the initial state, zero inputs, noise re-seeded. */
ASE_C_API ase_status ase_sim_reset(ase_sim* sim);

#ifdef __cplusplus
}
#endif

#endif /* ASE_ASE_H */
