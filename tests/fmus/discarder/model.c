/* Discards the first step that crosses t_discard: it stops there and reports it as
 * fmi2LastSuccessfulTime, so the master has to complete the step. With stall = true it makes no
 * progress at all (fmi2LastSuccessfulTime stays at the step start). */
#include "slave.h"

#define EPS 1e-12

enum { TIME, T_DISCARD }; /* Real */
enum { DISCARDS };        /* Integer */
enum { STALL };           /* Boolean */
const char *const MODEL_GUID = "{6d1c2a0e-7e4b-4c55-9d0a-discarder001}";
const unsigned N_REAL = 2, N_INTEGER = 1, N_BOOLEAN = 1;

void model_reset(Instance *m) {
    m->real[T_DISCARD] = 0.25;
    m->integer[DISCARDS] = 0;
    m->boolean[STALL] = fmi2False;
    m->flag = 0;
}

void model_update(Instance *m) { m->real[TIME] = m->time; }

fmi2Status model_step(Instance *m, double t, double h) {
    double t_discard = m->real[T_DISCARD];
    if (t + EPS < t_discard && t_discard < t + h - EPS) {
        if (m->boolean[STALL]) {
            m->integer[DISCARDS] += 1;
            m->last_successful_time = t;
            log_message(m, fmi2Discard, "logStatusDiscard", "stalled at t=%g", t);
            return fmi2Discard;
        }
        if (!m->flag) {
            m->flag = 1;
            m->integer[DISCARDS] += 1;
            m->time = t_discard;
            m->last_successful_time = t_discard;
            log_message(m, fmi2Discard, "logStatusDiscard", "step from t=%g discarded at t=%g", t, t_discard);
            return fmi2Discard;
        }
    }
    return fmi2OK;
}
