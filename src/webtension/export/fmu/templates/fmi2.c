/* FMI 2.0 co-simulation functions over the line model (model.h); webtension.export.fmu. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"
#include "model.h"

typedef struct {
    wt_model *m;
    fmi2CallbackFunctions cb;
    char name[128];
    int initializing;
} wt_instance;

#define WT_LOG(c, status, ...) do { if ((c)->cb.logger) (c)->cb.logger( \
    (c)->cb.componentEnvironment, (c)->name, status, "logStatusError", __VA_ARGS__); } while (0)

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)c; (void)loggingOn; (void)nCategories; (void)categories;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    wt_instance *c;
    (void)fmuResourceLocation; (void)visible; (void)loggingOn;
    if (fmuType != fmi2CoSimulation || (fmuGUID && strcmp(fmuGUID, WT_TOKEN) != 0)) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "this FMU is for co-simulation, GUID %s",
                              WT_TOKEN);
        return NULL;
    }
    c = (wt_instance *)calloc(1, sizeof *c);
    if (!c) return NULL;
    if (functions) c->cb = *functions;
    snprintf(c->name, sizeof c->name, "%s", instanceName ? instanceName : "webtension");
    c->initializing = 1;
    c->m = wt_new();
    if (!c->m) { free(c); return NULL; }
    return c;
}

void fmi2FreeInstance(fmi2Component c) {
    if (!c) return;
    wt_free(((wt_instance *)c)->m);
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    if (!c) return fmi2Error;
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    wt_set_start(((wt_instance *)c)->m, startTime);
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    if (!c) return fmi2Error;
    ((wt_instance *)c)->initializing = 1;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    if (!c) return fmi2Error;
    ((wt_instance *)c)->initializing = 0;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    return c ? fmi2OK : fmi2Error;
}

fmi2Status fmi2Reset(fmi2Component c) {
    if (!c) return fmi2Error;
    wt_reset(((wt_instance *)c)->m);
    ((wt_instance *)c)->initializing = 1;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    if (!c) return fmi2Error;
    wt_instance *w = (wt_instance *)c;
    size_t k;
    for (k = 0; k < nvr; k++)
        if (wt_get(w->m, vr[k], &value[k])) {
            WT_LOG(w, fmi2Error, "no Real variable has value reference %u", (unsigned)vr[k]);
            return fmi2Error;
        }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    if (!c) return fmi2Error;
    wt_instance *w = (wt_instance *)c;
    size_t k;
    for (k = 0; k < nvr; k++) {
        int code = wt_set(w->m, vr[k], value[k], w->initializing);
        if (code == 2) {
            WT_LOG(w, fmi2Error, "value reference %u is a fixed parameter: set it before "
                   "fmi2ExitInitializationMode", (unsigned)vr[k]);
            return fmi2Error;
        }
        if (code) {
            WT_LOG(w, fmi2Error, "value reference %u cannot be set", (unsigned)vr[k]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    if (!c) return fmi2Error;
    wt_instance *w = (wt_instance *)c;
    double now = wt_now(w->m), h = communicationStepSize;
    long long n = llround(h / WT_STEP_SIZE);
    char text[256];
    (void)noSetFMUStatePriorToCurrentPoint;
    if (wt_status(w->m, text, sizeof text)) {
        WT_LOG(w, fmi2Error, "%s", text);
        return fmi2Error;
    }
    if (fabs(currentCommunicationPoint - now) > 1e-9 * fmax(1.0, fabs(now))) {
        WT_LOG(w, fmi2Error, "communication point %.17g s is not the model's time %.17g s",
               currentCommunicationPoint, now);
        return fmi2Error;
    }
    if (n < 0 || fabs(n * WT_STEP_SIZE - h) > 1e-9 * fmax(WT_STEP_SIZE, fabs(h))) {
        WT_LOG(w, fmi2Error, "communication step %.17g s is not a whole number of the "
               "model's steps of %.17g s", h, WT_STEP_SIZE);
        return fmi2Error;
    }
    if (wt_do_steps(w->m, (int64_t)n)) {
        wt_status(w->m, text, sizeof text);
        WT_LOG(w, fmi2Error, "%s", text);
        return fmi2Error;
    }
    return fmi2OK;
}

/* Every other function of the standard refuses (generated from fmi2FunctionTypes.h). */
@STUBS@
