/* An Integer counter: count += increment per step while enable; odd tells the parity. */
#include "slave.h"

enum { INCREMENT, COUNT, START_COUNT }; /* Integer */
enum { ENABLE, ODD };                   /* Boolean */
const char *const MODEL_GUID = "{6d1c2a0e-7e4b-4c55-9d0a-counter00001}";
const unsigned N_REAL = 0, N_INTEGER = 3, N_BOOLEAN = 2;

void model_reset(Instance *m) {
    m->integer[INCREMENT] = 1;
    m->integer[START_COUNT] = 0;
    m->boolean[ENABLE] = fmi2True;
    m->flag = 0;
}

void model_update(Instance *m) {
    if (!m->flag) m->integer[COUNT] = m->integer[START_COUNT];
    m->boolean[ODD] = m->integer[COUNT] % 2 != 0;
}

fmi2Status model_step(Instance *m, double t, double h) {
    (void)t; (void)h;
    m->flag = 1;
    if (m->boolean[ENABLE]) m->integer[COUNT] += m->integer[INCREMENT];
    return fmi2OK;
}
