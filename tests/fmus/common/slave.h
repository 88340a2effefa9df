/* A minimal, self-contained FMI 2.0 co-simulation layer for the test FMUs.
 *
 * It deliberately shares nothing with the project's own FMU adapter (fmus/common): these FMUs
 * stand for FMUs exported by other tools. Each model provides the few functions below; the layer
 * implements the FMI API on top of them (in the spirit of the Modelica Reference-FMUs). */
#ifndef TEST_FMU_SLAVE_H
#define TEST_FMU_SLAVE_H

#include "fmi2Functions.h"

#define MAX_VARIABLES 16

typedef enum { STATE_INSTANTIATED, STATE_INITIALIZATION, STATE_STEPPING, STATE_TERMINATED, STATE_ERROR } State;

typedef struct {
    fmi2CallbackFunctions callbacks;
    char *instance_name;
    State state;
    int dirty;                  /* inputs changed since the outputs were last computed */
    double time;                /* the FMU's own communication point */
    double last_successful_time;
    int terminated;             /* the model ended the simulation (fmi2Terminated) */
    double real[MAX_VARIABLES]; /* indexed by value reference, one array per base type */
    int integer[MAX_VARIABLES];
    fmi2Boolean boolean[MAX_VARIABLES];
    int flag;                   /* free for the model (e.g. "already discarded once") */
} Instance;

/* Provided by each model. */
extern const char *const MODEL_GUID;
extern const unsigned N_REAL, N_INTEGER, N_BOOLEAN;
void model_reset(Instance *m);     /* start values */
void model_update(Instance *m);    /* direct-feedthrough outputs from the current inputs */
/* Advances from t by h. On fmi2OK the layer moves time to t + h. On fmi2Discard the model sets
 * m->time and m->last_successful_time itself (and m->terminated if it ended the simulation). */
fmi2Status model_step(Instance *m, double t, double h);

void log_message(Instance *m, fmi2Status status, const char *category, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

#endif
