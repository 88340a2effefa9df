/* The FMI 2.0 co-simulation API of the test FMUs, on top of the model functions in slave.h. */
#include "slave.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#define TIME_TOLERANCE 1e-9

void log_message(Instance *m, fmi2Status status, const char *category, const char *format, ...) {
    char buffer[512];
    va_list args;
    if (!m || !m->callbacks.logger) return;
    va_start(args, format);
    vsnprintf(buffer, sizeof buffer, format, args);
    va_end(args);
    /* The message is a printf format for the master: pass ours as an argument, never as the format. */
    m->callbacks.logger(m->callbacks.componentEnvironment, m->instance_name, status, category, "%s", buffer);
}

static fmi2Status fail(Instance *m, const char *function, const char *why) {
    log_message(m, fmi2Error, "logStatusError", "%s: %s", function, why);
    return fmi2Error;
}

static void refresh(Instance *m) {
    if (m->dirty) {
        model_update(m);
        m->dirty = 0;
    }
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)c; (void)loggingOn; (void)nCategories; (void)categories;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *m;
    (void)fmuResourceLocation; (void)visible; (void)loggingOn;
    if (!functions || !functions->allocateMemory || !functions->freeMemory || !instanceName) return NULL;
    if (fmuType != fmi2CoSimulation || !fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                              "fmi2Instantiate: wrong FMU type or GUID");
        return NULL;
    }
    m = functions->allocateMemory(1, sizeof(Instance));
    if (!m) return NULL;
    m->callbacks = *functions;
    m->instance_name = functions->allocateMemory(strlen(instanceName) + 1, 1);
    if (!m->instance_name) {
        functions->freeMemory(m);
        return NULL;
    }
    strcpy(m->instance_name, instanceName);
    m->state = STATE_INSTANTIATED;
    model_reset(m);
    m->dirty = 1;
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *m = c;
    if (!m) return;
    m->callbacks.freeMemory(m->instance_name);
    m->callbacks.freeMemory(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *m = c;
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (!m || m->state != STATE_INSTANTIATED) return fail(m, "fmi2SetupExperiment", "not instantiated");
    m->time = startTime;
    m->last_successful_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *m = c;
    if (!m || m->state != STATE_INSTANTIATED) return fail(m, "fmi2EnterInitializationMode", "bad state");
    m->state = STATE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *m = c;
    if (!m || m->state != STATE_INITIALIZATION) return fail(m, "fmi2ExitInitializationMode", "bad state");
    m->state = STATE_STEPPING;
    m->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *m = c;
    if (!m || m->state == STATE_ERROR) return fmi2Error;
    m->state = STATE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *m = c;
    if (!m) return fmi2Error;
    m->state = STATE_INSTANTIATED;
    m->terminated = 0;
    m->flag = 0;
    model_reset(m);
    m->dirty = 1;
    return fmi2OK;
}

/* Getters and setters: one array per base type, indexed by value reference. */
#define ACCESSORS(Type, ctype, array, count)                                                          \
    fmi2Status fmi2Get##Type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, ctype value[]) { \
        Instance *m = c;                                                                              \
        size_t i;                                                                                     \
        if (!m || m->state == STATE_ERROR) return fmi2Error;                                          \
        refresh(m);                                                                                   \
        for (i = 0; i < nvr; i++) {                                                                   \
            if (vr[i] >= count) return fail(m, "fmi2Get" #Type, "unknown value reference");           \
            value[i] = m->array[vr[i]];                                                               \
        }                                                                                             \
        return fmi2OK;                                                                                \
    }                                                                                                 \
    fmi2Status fmi2Set##Type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,               \
                             const ctype value[]) {                                                   \
        Instance *m = c;                                                                              \
        size_t i;                                                                                     \
        if (!m || m->state == STATE_ERROR || m->state == STATE_TERMINATED) return fmi2Error;          \
        for (i = 0; i < nvr; i++) {                                                                   \
            if (vr[i] >= count) return fail(m, "fmi2Set" #Type, "unknown value reference");           \
            m->array[vr[i]] = value[i];                                                               \
        }                                                                                             \
        m->dirty = 1;                                                                                 \
        return fmi2OK;                                                                                \
    }

ACCESSORS(Real, fmi2Real, real, N_REAL)
ACCESSORS(Integer, fmi2Integer, integer, N_INTEGER)
ACCESSORS(Boolean, fmi2Boolean, boolean, N_BOOLEAN)

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)vr; (void)value;
    return nvr == 0 ? fmi2OK : fail(c, "fmi2GetString", "no String variables");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)vr; (void)value;
    return nvr == 0 ? fmi2OK : fail(c, "fmi2SetString", "no String variables");
}

/* Optional capabilities this FMU does not have (all declared false in modelDescription.xml). */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return fail(c, "fmi2GetFMUstate", "not supported");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s;
    return fail(c, "fmi2SetFMUstate", "not supported");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return fail(c, "fmi2FreeFMUstate", "not supported");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)s; (void)size;
    return fail(c, "fmi2SerializedFMUstateSize", "not supported");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte bytes[], size_t size) {
    (void)s; (void)bytes; (void)size;
    return fail(c, "fmi2SerializeFMUstate", "not supported");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *s) {
    (void)s; (void)bytes; (void)size;
    return fail(c, "fmi2DeSerializeFMUstate", "not supported");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[], size_t nUnknown,
                                        const fmi2ValueReference vKnown[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown; (void)nUnknown; (void)vKnown; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return fail(c, "fmi2GetDirectionalDerivative", "not supported");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail(c, "fmi2SetRealInputDerivatives", "not supported");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail(c, "fmi2GetRealOutputDerivatives", "not supported");
}
fmi2Status fmi2CancelStep(fmi2Component c) { return fail(c, "fmi2CancelStep", "not supported"); }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *m = c;
    fmi2Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!m || m->state != STATE_STEPPING) return fail(m, "fmi2DoStep", "not in step mode");
    if (m->terminated) return fail(m, "fmi2DoStep", "the simulation has already ended");
    if (!(h > 0.0)) return fail(m, "fmi2DoStep", "communicationStepSize must be positive");
    /* A master that loses track of the communication points is a bug worth failing loudly on. */
    if (fabs(t - m->time) > TIME_TOLERANCE * fmax(1.0, fabs(t))) {
        log_message(m, fmi2Error, "logStatusError", "fmi2DoStep: currentCommunicationPoint %.17g, but the FMU is at %.17g",
                    t, m->time);
        m->state = STATE_ERROR;
        return fmi2Error;
    }
    refresh(m);
    status = model_step(m, t, h);
    if (status == fmi2OK || status == fmi2Warning) {
        m->time = t + h;
        m->last_successful_time = m->time;
    } else if (status >= fmi2Error) {
        m->state = STATE_ERROR;
    }
    m->dirty = 1;
    return status;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *m = c;
    if (!m || s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = m->last_successful_time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *m = c;
    if (!m || s != fmi2Terminated) return fmi2Discard;
    *value = m->terminated ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}
