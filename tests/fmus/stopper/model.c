/* Ends the simulation at t_stop: the step that would pass it stops there, returns fmi2Discard
 * and reports fmi2Terminated. */
#include "slave.h"

#define EPS 1e-12

enum { TIME, T_STOP }; /* Real */
enum { STEPS };        /* Integer */
const char *const MODEL_GUID = "{6d1c2a0e-7e4b-4c55-9d0a-stopper00001}";
const unsigned N_REAL = 2, N_INTEGER = 1, N_BOOLEAN = 0;

void model_reset(Instance *m) {
    m->real[T_STOP] = 0.5;
    m->integer[STEPS] = 0;
}

void model_update(Instance *m) { m->real[TIME] = m->time; }

fmi2Status model_step(Instance *m, double t, double h) {
    double t_stop = m->real[T_STOP];
    if (t + h > t_stop + EPS) {
        m->time = t_stop > t ? t_stop : t;
        m->last_successful_time = m->time;
        m->terminated = 1;
        log_message(m, fmi2OK, "logEvents", "end of the experiment at t=%g", m->time);
        return fmi2Discard;
    }
    m->integer[STEPS] += 1;
    return fmi2OK;
}
