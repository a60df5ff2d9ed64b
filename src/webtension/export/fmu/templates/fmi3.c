/* FMI 3.0 co-simulation functions over the line model (model.h); webtension.export.fmu. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi3Functions.h"
#include "model.h"

typedef struct {
    wt_model *m;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    int initializing;
} wt_instance;

static void wt_log(wt_instance *c, fmi3Status status, const char *category, const char *fmt, ...) {
    char text[512];
    va_list ap;
    if (!c || !c->log) return;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    c->log(c->env, status, category, text);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn,
                               size_t nCategories, const fmi3String categories[]) {
    (void)instance; (void)loggingOn; (void)nCategories; (void)categories;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    wt_instance probe = {NULL, instanceEnvironment, logMessage, 1}, *c;
    (void)instanceName; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)eventModeUsed; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    if (instantiationToken && strcmp(instantiationToken, WT_TOKEN) != 0) {
        wt_log(&probe, fmi3Error, "logStatusError", "instantiation token %s does not match "
               "this FMU's %s", instantiationToken, WT_TOKEN);
        return NULL;
    }
    c = (wt_instance *)calloc(1, sizeof *c);
    if (!c) return NULL;
    *c = probe;
    c->m = wt_new();
    if (!c->m) { free(c); return NULL; }
    return c;
}

void fmi3FreeInstance(fmi3Instance instance) {
    wt_instance *c = (wt_instance *)instance;
    if (!c) return;
    wt_free(c->m);
    free(c);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    if (!instance) return fmi3Error;
    wt_instance *c = (wt_instance *)instance;
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    c->initializing = 1;
    wt_set_start(c->m, startTime);
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    if (!instance) return fmi3Error;
    ((wt_instance *)instance)->initializing = 0;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return instance ? fmi3OK : fmi3Error;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    return instance ? fmi3OK : fmi3Error;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    if (!instance) return fmi3Error;
    wt_instance *c = (wt_instance *)instance;
    wt_reset(c->m);
    c->initializing = 1;
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    if (!instance) return fmi3Error;
    wt_instance *c = (wt_instance *)instance;
    size_t k;
    if (nValues < nValueReferences) return fmi3Error;
    for (k = 0; k < nValueReferences; k++)
        if (wt_get(c->m, valueReferences[k], &values[k])) {
            wt_log(c, fmi3Error, "logStatusError", "no Float64 variable has value reference %u",
                   (unsigned)valueReferences[k]);
            return fmi3Error;
        }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
    if (!instance) return fmi3Error;
    wt_instance *c = (wt_instance *)instance;
    size_t k;
    static const char *why[] = {"", "no Float64 variable has value reference %u",
                                "value reference %u is a fixed parameter: set it before "
                                "fmi3ExitInitializationMode", "value reference %u is an output"};
    if (nValues < nValueReferences) return fmi3Error;
    for (k = 0; k < nValueReferences; k++) {
        int code = wt_set(c->m, valueReferences[k], values[k], c->initializing);
        if (code) {
            wt_log(c, fmi3Error, "logStatusError", why[code], (unsigned)valueReferences[k]);
            return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    if (!instance) return fmi3Error;
    wt_instance *c = (wt_instance *)instance;
    double now = wt_now(c->m), h = communicationStepSize;
    long long n = llround(h / WT_STEP_SIZE);
    char text[256];
    (void)noSetFMUStatePriorToCurrentPoint;
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = now;
    if (wt_status(c->m, text, sizeof text)) {
        wt_log(c, fmi3Error, "logStatusError", "%s", text);
        return fmi3Error;
    }
    if (fabs(currentCommunicationPoint - now) > 1e-9 * fmax(1.0, fabs(now))) {
        wt_log(c, fmi3Error, "logStatusError", "communication point %.17g s is not the "
               "model's time %.17g s", currentCommunicationPoint, now);
        return fmi3Error;
    }
    if (n < 0 || fabs(n * WT_STEP_SIZE - h) > 1e-9 * fmax(WT_STEP_SIZE, fabs(h))) {
        wt_log(c, fmi3Error, "logStatusError", "communication step %.17g s is not a whole "
               "number of the model's steps of %.17g s", h, WT_STEP_SIZE);
        return fmi3Error;
    }
    if (wt_do_steps(c->m, (int64_t)n)) {
        wt_status(c->m, text, sizeof text);
        wt_log(c, fmi3Error, "logStatusError", "%s", text);
        if (terminateSimulation) *terminateSimulation = fmi3True;
        if (lastSuccessfulTime) *lastSuccessfulTime = wt_now(c->m);
        return fmi3Error;
    }
    if (lastSuccessfulTime) *lastSuccessfulTime = wt_now(c->m);
    return fmi3OK;
}

/* Every other function of the standard refuses (generated from fmi3FunctionTypes.h). */
@STUBS@
