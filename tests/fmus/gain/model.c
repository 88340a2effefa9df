/* y = k * u + b, direct feedthrough. */
#include "slave.h"

enum { U, Y, K, B };
const char *const MODEL_GUID = "{6d1c2a0e-7e4b-4c55-9d0a-gain00000001}";
const unsigned N_REAL = 4, N_INTEGER = 0, N_BOOLEAN = 0;

void model_reset(Instance *m) {
    m->real[U] = 0.0;
    m->real[K] = 1.0;
    m->real[B] = 0.0;
}

void model_update(Instance *m) { m->real[Y] = m->real[K] * m->real[U] + m->real[B]; }

fmi2Status model_step(Instance *m, double t, double h) {
    (void)m; (void)t; (void)h;
    return fmi2OK;
}
