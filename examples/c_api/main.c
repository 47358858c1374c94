/* A test-harness tick loop in C over the C API (include/ase/ase.h): Model 1's AE block
 * with 0.2 deg pitch freeplay at q = 500 Pa, a 1 N m / 10 ms moment pulse, 2500 Hz ticks
 * on the exact integrator. Halfway the complete state is saved; the run goes on to the
 * end, the state is restored and the second half re-run: it must give the same output
 * bit for bit.
 *   usage: ase_c_example MODEL.toml [t_end]
 *   exit 0 ok, 1 the re-run differs, 2 bad input, 3 numerical failure */
#include <ase/ase.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

static int fail(ase_status s) {
    fprintf(stderr, "error: %s\n", ase_last_error());
    return s == ASE_INVALID_INPUT ? 2 : 3;
}

#define CHECK(call)                            \
    do {                                       \
        ase_status s_ = (call);                \
        if (s_ != ASE_OK) {                    \
            int rc_ = fail(s_);                \
            free(state);                       \
            ase_sim_free(sim);                 \
            return rc_;                        \
        }                                      \
    } while (0)

int main(int argc, char** argv) {
    const double rate = 2500.0, pulse_end = 0.01;
    ase_sim* sim = NULL;
    void* state = NULL;
    size_t m_ext, gap, alpha, size, k, n, half;
    double y, peak = 0, gap_end, alpha_end, gap_again, alpha_again;
    if (argc < 2) {
        fprintf(stderr, "usage: %s MODEL.toml [t_end]\n", argv[0]);
        return 2;
    }
    n = (size_t)(rate * (argc > 2 ? atof(argv[2]) : 10.0));
    half = n / 2;
    CHECK(ase_sim_create(argv[1],
                         "integrator = \"exact\"\n"
                         "q = 500.0\n"
                         "freeplay_deg = 0.2\n",
                         &sim));
    CHECK(ase_sim_input_index(sim, "M_ext", &m_ext));
    CHECK(ase_sim_output_index(sim, "gap", &gap));
    CHECK(ase_sim_output_index(sim, "alpha", &alpha));
    CHECK(ase_sim_set_input(sim, m_ext, 1.0));
    for (k = 1; k <= n; ++k) {
        const double t = (double)k / rate;
        CHECK(ase_sim_advance(sim, t));
        if (t >= pulse_end) CHECK(ase_sim_set_input(sim, m_ext, 0.0));
        CHECK(ase_sim_get_output(sim, gap, &y));
        if (k > n / 2 && fabs(y) > peak) peak = fabs(y);
        if (k == half) {
            CHECK(ase_sim_get_state(sim, NULL, 0, &size));
            state = malloc(size);
            if (!state) {
                ase_sim_free(sim);
                return 3;
            }
            CHECK(ase_sim_get_state(sim, state, size, &size));
        }
    }
    CHECK(ase_sim_get_output(sim, gap, &gap_end));
    CHECK(ase_sim_get_output(sim, alpha, &alpha_end));

    CHECK(ase_sim_set_state(sim, state, size));
    for (k = half + 1; k <= n; ++k) CHECK(ase_sim_advance(sim, (double)k / rate));
    CHECK(ase_sim_get_output(sim, gap, &gap_again));
    CHECK(ase_sim_get_output(sim, alpha, &alpha_again));
    printf("ase %s: %zu ticks, second-half peak |gap| %.6f deg, state %zu bytes\n",
           ase_version(), n, peak * 180.0 / 3.14159265358979323846, size);
    printf("end: gap %.17g alpha %.17g; re-run from the saved state: gap %.17g alpha %.17g\n",
           gap_end, alpha_end, gap_again, alpha_again);
    free(state);
    ase_sim_free(sim);
    return gap_again == gap_end && alpha_again == alpha_end ? 0 : 1;
}
