/* Direct feedthrough of the discrete types: out = not in, twice = 2 * n. */
#include "slave.h"

enum { IN, OUT };  /* Boolean */
enum { N, TWICE }; /* Integer */
const char *const MODEL_GUID = "{6d1c2a0e-7e4b-4c55-9d0a-toggle000001}";
const unsigned N_REAL = 0, N_INTEGER = 2, N_BOOLEAN = 2;

void model_reset(Instance *m) {
    m->boolean[IN] = fmi2False;
    m->integer[N] = 0;
}

void model_update(Instance *m) {
    m->boolean[OUT] = !m->boolean[IN];
    m->integer[TWICE] = 2 * m->integer[N];
}

fmi2Status model_step(Instance *m, double t, double h) {
    (void)m; (void)t; (void)h;
    return fmi2OK;
}
