/* Fails with fmi2Error, and says why in the log, in the step that would pass t_fail. */
#include "slave.h"

#define EPS 1e-12

enum { TIME, T_FAIL }; /* Real */
const char *const MODEL_GUID = "{6d1c2a0e-7e4b-4c55-9d0a-failer000001}";
const unsigned N_REAL = 2, N_INTEGER = 0, N_BOOLEAN = 0;

void model_reset(Instance *m) { m->real[T_FAIL] = 0.5; }

void model_update(Instance *m) { m->real[TIME] = m->time; }

fmi2Status model_step(Instance *m, double t, double h) {
    if (t + h > m->real[T_FAIL] + EPS) {
        log_message(m, fmi2Error, "logStatusError", "solver diverged (t_fail=%g reached)", m->real[T_FAIL]);
        return fmi2Error;
    }
    return fmi2OK;
}
