/* Explicit Euler integrator: x(t + h) = x(t) + h * u(t). No direct feedthrough. */
#include "slave.h"

enum { U, X, X0 };
const char *const MODEL_GUID = "{6d1c2a0e-7e4b-4c55-9d0a-integrator01}";
const unsigned N_REAL = 3, N_INTEGER = 0, N_BOOLEAN = 0;

void model_reset(Instance *m) {
    m->real[U] = 0.0;
    m->real[X0] = 0.0;
    m->flag = 0;
}

void model_update(Instance *m) {
    if (!m->flag) m->real[X] = m->real[X0]; /* before the first step, x follows its start value x0 */
}

fmi2Status model_step(Instance *m, double t, double h) {
    (void)t;
    m->flag = 1;
    m->real[X] += h * m->real[U];
    return fmi2OK;
}
