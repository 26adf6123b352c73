/* The FMI 2.0 entry points of atdrive's FMUs (model exchange and co-simulation) over the
 * instance layer fmu.h. Each function checks its instance and its pointers, hands the call
 * to the instance, which checks the state and the values, and returns the status; every
 * error goes to the importer's logger with its reason. Standard: FMI 2.0.4, Modelica
 * Association (https://fmi-standard.org), whose headers are in third_party/fmi. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu/fmu.h"

typedef struct fmi2_instance {
    atd_fmu *fmu;
    fmi2CallbackFunctions cb;
    char name[128];
    int cs;
    int setup;          /* fmi2SetupExperiment was called */
    double t_start, t_stop;
    int stop_defined;
} fmi2_instance;

static void log_fmi2(void *user, atd_fmu_status status, const char *category, const char *message)
{
    const fmi2_instance *in = user;
    if (in->cb.logger != NULL) {
        in->cb.logger(in->cb.componentEnvironment, in->name, (fmi2Status)status, category, "%s",
                      message);
    }
}

/* The path of a file: URI ("file:///dir/resources", "file:/dir", with %XX escapes) into
 * out[len]; 0, or -1 for another scheme or a path too long. */
static int uri_path(const char *uri, char *out, size_t len)
{
    const char *p = uri;
    if (strncmp(p, "file://", 7) == 0) {
        p += 7;
        if (strncmp(p, "localhost/", 10) == 0) {
            p += 9;
        }
    } else if (strncmp(p, "file:", 5) == 0) {
        p += 5;
    } else if (p[0] != '/') {
        return -1;
    }
    size_t n = 0;
    while (*p != '\0') {
        int c = (unsigned char)*p;
        if (c == '%' && p[1] != '\0' && p[2] != '\0') {
            char hex[3] = {p[1], p[2], '\0'};
            char *end = NULL;
            long v = strtol(hex, &end, 16);
            if (end != hex + 2) {
                return -1;
            }
            c = (int)v;
            p += 3;
        } else {
            p++;
        }
        if (n + 1 >= len) {
            return -1;
        }
        out[n++] = (char)c;
    }
    out[n] = '\0';
    return 0;
}

static void early_log(const fmi2CallbackFunctions *cb, fmi2String name, const char *msg)
{
    if (cb != NULL && cb->logger != NULL) {
        cb->logger(cb->componentEnvironment, name != NULL ? name : "", fmi2Error,
                   "logStatusError", "%s", msg);
    }
}

const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    (void)visible;
    (void)fmuGUID;
    if (functions == NULL || instanceName == NULL) {
        early_log(functions, instanceName, "fmi2Instantiate: null instance name or callbacks");
        return NULL;
    }
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        early_log(functions, instanceName, "fmi2Instantiate: unknown fmuType");
        return NULL;
    }
    char dir[4096];
    if (fmuResourceLocation == NULL || uri_path(fmuResourceLocation, dir, sizeof dir) != 0) {
        early_log(functions, instanceName,
                  "fmi2Instantiate: fmuResourceLocation is not a file URI of the FMU's "
                  "resources folder");
        return NULL;
    }
    fmi2_instance *in = calloc(1, sizeof *in);
    if (in == NULL) {
        early_log(functions, instanceName, "fmi2Instantiate: out of memory");
        return NULL;
    }
    in->cb = *functions;
    in->cs = fmuType == fmi2CoSimulation;
    snprintf(in->name, sizeof in->name, "%s", instanceName);
    in->fmu = atd_fmu_create(instanceName, dir, in->cs, log_fmi2, in, loggingOn != fmi2False);
    if (in->fmu == NULL) {
        free(in);
        return NULL;
    }
    return in;
}

/* The instance of c, or NULL (then nothing can be logged: the importer gave no instance). */
#define INSTANCE(c) fmi2_instance *in = (fmi2_instance *)(c); \
    if (in == NULL) { return fmi2Error; }

void fmi2FreeInstance(fmi2Component c)
{
    fmi2_instance *in = c;
    if (in != NULL) {
        atd_fmu_destroy(in->fmu);
        free(in);
    }
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    INSTANCE(c);
    (void)nCategories;
    (void)categories;
    atd_fmu_set_logging(in->fmu, loggingOn != fmi2False);
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime)
{
    INSTANCE(c);
    (void)toleranceDefined;
    (void)tolerance;
    /* FMI 2 gives the times here; the instance takes them when initialization begins. */
    if (atd_fmu_check_instantiated(in->fmu, "fmi2SetupExperiment") != ATD_FMU_OK) {
        return fmi2Error;
    }
    in->setup = 1;
    in->t_start = startTime;
    in->stop_defined = stopTimeDefined != fmi2False;
    in->t_stop = stopTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    INSTANCE(c);
    return (fmi2Status)atd_fmu_enter_init(in->fmu, in->setup ? in->t_start : NAN,
                                          in->setup && in->stop_defined, in->t_stop);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    INSTANCE(c);
    return (fmi2Status)atd_fmu_exit_init(in->fmu);
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    INSTANCE(c);
    return (fmi2Status)atd_fmu_terminate(in->fmu);
}

fmi2Status fmi2Reset(fmi2Component c)
{
    INSTANCE(c);
    in->setup = 0;
    return (fmi2Status)atd_fmu_reset(in->fmu);
}

/* ---- values ------------------------------------------------------------------------------ */

#define GET_SET_CHUNK 256

/* The values of the next chunk: at most GET_SET_CHUNK of the left ones. */
static size_t chunk(size_t left)
{
    return left < GET_SET_CHUNK ? left : GET_SET_CHUNK;
}

static fmi2Status get_values(fmi2_instance *in, char kind, const fmi2ValueReference vr[],
                             size_t nvr, double *out, fmi2Real *r, fmi2Integer *i, fmi2Boolean *b)
{
    if (nvr > 0 && vr == NULL) {
        return (fmi2Status)atd_fmu_get(in->fmu, kind, NULL, nvr, out);
    }
    for (size_t at = 0; at < nvr; at += GET_SET_CHUNK) {
        size_t n = chunk(nvr - at);
        fmi2Status s = (fmi2Status)atd_fmu_get(in->fmu, kind, vr + at, n, out);
        if (s > fmi2Warning) {
            return s;
        }
        for (size_t k = 0; k < n; k++) {
            if (r != NULL) {
                r[at + k] = out[k];
            } else if (i != NULL) {
                i[at + k] = (fmi2Integer)out[k];
            } else {
                b[at + k] = out[k] != 0.0 ? fmi2True : fmi2False;
            }
        }
    }
    return fmi2OK;
}

/* GetReal, GetInteger and GetBoolean: the values of kind through get_values, whose argument of
 * that type is value (one definition each, generated). */
#define GET_FUNCTION(Name, Type, kind, r, i, b)                                                   \
    fmi2Status fmi2Get##Name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,          \
                             Type value[])                                                        \
    {                                                                                             \
        INSTANCE(c);                                                                              \
        double out[GET_SET_CHUNK];                                                                \
        if (nvr > 0 && value == NULL) {                                                           \
            return (fmi2Status)atd_fmu_get(in->fmu, kind, vr, nvr, NULL);                         \
        }                                                                                         \
        return get_values(in, kind, vr, nvr, out, r, i, b);                                       \
    }

GET_FUNCTION(Real, fmi2Real, 'r', value, NULL, NULL)
GET_FUNCTION(Integer, fmi2Integer, 'i', NULL, value, NULL)
GET_FUNCTION(Boolean, fmi2Boolean, 'b', NULL, NULL, value)

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    INSTANCE(c);
    (void)value;
    if (nvr == 0) {
        return fmi2OK;
    }
    (void)vr;
    return (fmi2Status)atd_fmu_unsupported(in->fmu, "fmi2GetString (the FMU has no string variables)");
}

static fmi2Status set_values(fmi2_instance *in, char kind, const fmi2ValueReference vr[],
                             size_t nvr, const fmi2Real *r, const fmi2Integer *i,
                             const fmi2Boolean *b)
{
    double v[GET_SET_CHUNK];
    if (nvr > 0 && (vr == NULL || (r == NULL && i == NULL && b == NULL))) {
        return (fmi2Status)atd_fmu_set(in->fmu, kind, NULL, nvr, NULL);
    }
    for (size_t at = 0; at < nvr; at += GET_SET_CHUNK) {
        size_t n = chunk(nvr - at);
        for (size_t k = 0; k < n; k++) {
            v[k] = r != NULL ? r[at + k] : i != NULL ? (double)i[at + k] : (b[at + k] ? 1.0 : 0.0);
        }
        fmi2Status s = (fmi2Status)atd_fmu_set(in->fmu, kind, vr + at, n, v);
        if (s > fmi2Warning) {
            return s;
        }
    }
    return fmi2OK;
}

/* SetReal, SetInteger and SetBoolean: the values of kind through set_values, whose argument of
 * that type is value (one definition each, generated). */
#define SET_FUNCTION(Name, Type, kind, r, i, b)                                                   \
    fmi2Status fmi2Set##Name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,          \
                             const Type value[])                                                  \
    {                                                                                             \
        INSTANCE(c);                                                                              \
        return set_values(in, kind, vr, nvr, r, i, b);                                            \
    }

SET_FUNCTION(Real, fmi2Real, 'r', value, NULL, NULL)
SET_FUNCTION(Integer, fmi2Integer, 'i', NULL, value, NULL)
SET_FUNCTION(Boolean, fmi2Boolean, 'b', NULL, NULL, value)

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    INSTANCE(c);
    (void)vr;
    (void)value;
    if (nvr == 0) {
        return fmi2OK;
    }
    return (fmi2Status)atd_fmu_unsupported(in->fmu, "fmi2SetString (the FMU has no string variables)");
}

/* ---- FMU state (fmu.h: one flat block, also its serialized form) ------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    INSTANCE(c);
    return (fmi2Status)atd_fmu_state_get(in->fmu, FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    INSTANCE(c);
    return (fmi2Status)atd_fmu_state_set(in->fmu, FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    INSTANCE(c);
    return (fmi2Status)atd_fmu_state_free(in->fmu, FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    INSTANCE(c);
    return (fmi2Status)atd_fmu_state_size(in->fmu, FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size)
{
    INSTANCE(c);
    return (fmi2Status)atd_fmu_state_serialize(in->fmu, FMUstate, serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    INSTANCE(c);
    return (fmi2Status)atd_fmu_state_deserialize(in->fmu, serializedState, size, FMUstate);
}

/* ---- what the FMU does not support (the capability flags of these are false) -------------- */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) /* NOLINT(readability-non-const-parameter): the standard's signature */
{
    INSTANCE(c);
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return (fmi2Status)atd_fmu_unsupported(in->fmu, "fmi2GetDirectionalDerivative");
}

/* ---- model exchange ---------------------------------------------------------------------- */

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    INSTANCE(c);
    return (fmi2Status)atd_fmu_enter_event_mode(in->fmu);
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    INSTANCE(c);
    if (info == NULL) {
        return (fmi2Status)atd_fmu_update_discrete(in->fmu, NULL, NULL);
    }
    int changed = 0;
    double next = INFINITY;
    fmi2Status s = (fmi2Status)atd_fmu_update_discrete(in->fmu, &changed, &next);
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = isfinite(next) ? fmi2True : fmi2False;
    info->nextEventTime = isfinite(next) ? next : 0.0;
    return s;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    INSTANCE(c);
    return (fmi2Status)atd_fmu_enter_continuous_mode(in->fmu);
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    INSTANCE(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    int enter = 0;
    if (enterEventMode == NULL || terminateSimulation == NULL) {
        return (fmi2Status)atd_fmu_completed_step(in->fmu, NULL);
    }
    fmi2Status s = (fmi2Status)atd_fmu_completed_step(in->fmu, &enter);
    *enterEventMode = enter ? fmi2True : fmi2False;
    *terminateSimulation = fmi2False;
    return s;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    INSTANCE(c);
    return (fmi2Status)atd_fmu_set_time(in->fmu, time);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    INSTANCE(c);
    return (fmi2Status)atd_fmu_set_states(in->fmu, x, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    INSTANCE(c);
    return (fmi2Status)atd_fmu_get_derivatives(in->fmu, derivatives, nx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    INSTANCE(c);
    return (fmi2Status)atd_fmu_get_indicators(in->fmu, eventIndicators, ni);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    INSTANCE(c);
    return (fmi2Status)atd_fmu_get_states(in->fmu, x, nx);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    INSTANCE(c);
    return (fmi2Status)atd_fmu_get_nominals(in->fmu, x_nominal, nx);
}

/* ---- co-simulation ----------------------------------------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    INSTANCE(c);
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return (fmi2Status)atd_fmu_unsupported(in->fmu, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[]) /* NOLINT(readability-non-const-parameter): the standard's signature */
{
    INSTANCE(c);
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return (fmi2Status)atd_fmu_unsupported(in->fmu, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    INSTANCE(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)atd_fmu_do_step(in->fmu, currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    INSTANCE(c);
    return (fmi2Status)atd_fmu_unsupported(in->fmu, "fmi2CancelStep (DoStep never returns fmi2Pending)");
}

static fmi2Status status_query(fmi2_instance *in, const fmi2StatusKind s, const char *what)
{
    (void)s;
    return (fmi2Status)atd_fmu_unsupported(in->fmu, what);
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) /* NOLINT(readability-non-const-parameter): the standard's signature */
{
    INSTANCE(c);
    (void)value;
    return status_query(in, s, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    INSTANCE(c);
    if (s == fmi2LastSuccessfulTime && value != NULL) {
        *value = atd_fmu_time(in->fmu);
        return fmi2OK;
    }
    return status_query(in, s, "fmi2GetRealStatus (but fmi2LastSuccessfulTime)");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) /* NOLINT(readability-non-const-parameter): the standard's signature */
{
    INSTANCE(c);
    (void)value;
    return status_query(in, s, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    INSTANCE(c);
    if (s == fmi2Terminated && value != NULL) {
        *value = fmi2False;
        return fmi2OK;
    }
    return status_query(in, s, "fmi2GetBooleanStatus (but fmi2Terminated)");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    INSTANCE(c);
    (void)value;
    return status_query(in, s, "fmi2GetStringStatus");
}
