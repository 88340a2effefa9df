/* Records its own stepping, for multi-rate checks: the step count and size, where each step
 * started, the input value seen at that step, and the FMU's time. */
#include "slave.h"

enum { U, H, T_START, U_SEEN, TIME }; /* Real */
enum { STEPS };                       /* Integer */
const char *const MODEL_GUID = "{6d1c2a0e-7e4b-4c55-9d0a-sampler00001}";
const unsigned N_REAL = 5, N_INTEGER = 1, N_BOOLEAN = 0;

void model_reset(Instance *m) {
    m->real[U] = 0.0;
    m->real[H] = 0.0;
    m->real[T_START] = 0.0;
    m->real[U_SEEN] = 0.0;
    m->integer[STEPS] = 0;
}

void model_update(Instance *m) { m->real[TIME] = m->time; }

fmi2Status model_step(Instance *m, double t, double h) {
    m->integer[STEPS] += 1;
    m->real[H] = h;
    m->real[T_START] = t;
    m->real[U_SEEN] = m->real[U];
    return fmi2OK;
}
