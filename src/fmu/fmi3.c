/* The FMI 3.0 entry points of atdrive's FMUs (model exchange and co-simulation) over the
 * instance layer fmu.h, as fmi2.c for FMI 2.0. Every function of the standard is exported;
 * those the FMU does not support (scheduled execution, clocks, FMU states, directional
 * derivatives, the types it has no variable of) return fmi3Error with a message naming the
 * function. Co-simulation has no event mode (hasEventMode false in modelDescription.xml):
 * the FMU handles every event inside DoStep. Standard: FMI 3.0.1, Modelica Association
 * (https://fmi-standard.org), whose headers are in third_party/fmi. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3FunctionTypes.h"
#include "fmu/fmu.h"

#define FMI3_EXPORT __attribute__((visibility("default")))

/* The declarations fmi3Functions.h would give. */
FMI3_EXPORT fmi3GetVersionTYPE fmi3GetVersion;
FMI3_EXPORT fmi3SetDebugLoggingTYPE fmi3SetDebugLogging;
FMI3_EXPORT fmi3InstantiateModelExchangeTYPE fmi3InstantiateModelExchange;
FMI3_EXPORT fmi3InstantiateCoSimulationTYPE fmi3InstantiateCoSimulation;
FMI3_EXPORT fmi3InstantiateScheduledExecutionTYPE fmi3InstantiateScheduledExecution;
FMI3_EXPORT fmi3FreeInstanceTYPE fmi3FreeInstance;
FMI3_EXPORT fmi3EnterInitializationModeTYPE fmi3EnterInitializationMode;
FMI3_EXPORT fmi3ExitInitializationModeTYPE fmi3ExitInitializationMode;
FMI3_EXPORT fmi3EnterEventModeTYPE fmi3EnterEventMode;
FMI3_EXPORT fmi3TerminateTYPE fmi3Terminate;
FMI3_EXPORT fmi3ResetTYPE fmi3Reset;
FMI3_EXPORT fmi3GetFloat32TYPE fmi3GetFloat32;
FMI3_EXPORT fmi3GetFloat64TYPE fmi3GetFloat64;
FMI3_EXPORT fmi3GetInt8TYPE fmi3GetInt8;
FMI3_EXPORT fmi3GetUInt8TYPE fmi3GetUInt8;
FMI3_EXPORT fmi3GetInt16TYPE fmi3GetInt16;
FMI3_EXPORT fmi3GetUInt16TYPE fmi3GetUInt16;
FMI3_EXPORT fmi3GetInt32TYPE fmi3GetInt32;
FMI3_EXPORT fmi3GetUInt32TYPE fmi3GetUInt32;
FMI3_EXPORT fmi3GetInt64TYPE fmi3GetInt64;
FMI3_EXPORT fmi3GetUInt64TYPE fmi3GetUInt64;
FMI3_EXPORT fmi3GetBooleanTYPE fmi3GetBoolean;
FMI3_EXPORT fmi3GetStringTYPE fmi3GetString;
FMI3_EXPORT fmi3GetBinaryTYPE fmi3GetBinary;
FMI3_EXPORT fmi3GetClockTYPE fmi3GetClock;
FMI3_EXPORT fmi3SetFloat32TYPE fmi3SetFloat32;
FMI3_EXPORT fmi3SetFloat64TYPE fmi3SetFloat64;
FMI3_EXPORT fmi3SetInt8TYPE fmi3SetInt8;
FMI3_EXPORT fmi3SetUInt8TYPE fmi3SetUInt8;
FMI3_EXPORT fmi3SetInt16TYPE fmi3SetInt16;
FMI3_EXPORT fmi3SetUInt16TYPE fmi3SetUInt16;
FMI3_EXPORT fmi3SetInt32TYPE fmi3SetInt32;
FMI3_EXPORT fmi3SetUInt32TYPE fmi3SetUInt32;
FMI3_EXPORT fmi3SetInt64TYPE fmi3SetInt64;
FMI3_EXPORT fmi3SetUInt64TYPE fmi3SetUInt64;
FMI3_EXPORT fmi3SetBooleanTYPE fmi3SetBoolean;
FMI3_EXPORT fmi3SetStringTYPE fmi3SetString;
FMI3_EXPORT fmi3SetBinaryTYPE fmi3SetBinary;
FMI3_EXPORT fmi3SetClockTYPE fmi3SetClock;
FMI3_EXPORT fmi3GetNumberOfVariableDependenciesTYPE fmi3GetNumberOfVariableDependencies;
FMI3_EXPORT fmi3GetVariableDependenciesTYPE fmi3GetVariableDependencies;
FMI3_EXPORT fmi3GetFMUStateTYPE fmi3GetFMUState;
FMI3_EXPORT fmi3SetFMUStateTYPE fmi3SetFMUState;
FMI3_EXPORT fmi3FreeFMUStateTYPE fmi3FreeFMUState;
FMI3_EXPORT fmi3SerializedFMUStateSizeTYPE fmi3SerializedFMUStateSize;
FMI3_EXPORT fmi3SerializeFMUStateTYPE fmi3SerializeFMUState;
FMI3_EXPORT fmi3DeserializeFMUStateTYPE fmi3DeserializeFMUState;
FMI3_EXPORT fmi3GetDirectionalDerivativeTYPE fmi3GetDirectionalDerivative;
FMI3_EXPORT fmi3GetAdjointDerivativeTYPE fmi3GetAdjointDerivative;
FMI3_EXPORT fmi3EnterConfigurationModeTYPE fmi3EnterConfigurationMode;
FMI3_EXPORT fmi3ExitConfigurationModeTYPE fmi3ExitConfigurationMode;
FMI3_EXPORT fmi3GetIntervalDecimalTYPE fmi3GetIntervalDecimal;
FMI3_EXPORT fmi3GetIntervalFractionTYPE fmi3GetIntervalFraction;
FMI3_EXPORT fmi3GetShiftDecimalTYPE fmi3GetShiftDecimal;
FMI3_EXPORT fmi3GetShiftFractionTYPE fmi3GetShiftFraction;
FMI3_EXPORT fmi3SetIntervalDecimalTYPE fmi3SetIntervalDecimal;
FMI3_EXPORT fmi3SetIntervalFractionTYPE fmi3SetIntervalFraction;
FMI3_EXPORT fmi3SetShiftDecimalTYPE fmi3SetShiftDecimal;
FMI3_EXPORT fmi3SetShiftFractionTYPE fmi3SetShiftFraction;
FMI3_EXPORT fmi3EvaluateDiscreteStatesTYPE fmi3EvaluateDiscreteStates;
FMI3_EXPORT fmi3UpdateDiscreteStatesTYPE fmi3UpdateDiscreteStates;
FMI3_EXPORT fmi3EnterContinuousTimeModeTYPE fmi3EnterContinuousTimeMode;
FMI3_EXPORT fmi3CompletedIntegratorStepTYPE fmi3CompletedIntegratorStep;
FMI3_EXPORT fmi3SetTimeTYPE fmi3SetTime;
FMI3_EXPORT fmi3SetContinuousStatesTYPE fmi3SetContinuousStates;
FMI3_EXPORT fmi3GetContinuousStateDerivativesTYPE fmi3GetContinuousStateDerivatives;
FMI3_EXPORT fmi3GetEventIndicatorsTYPE fmi3GetEventIndicators;
FMI3_EXPORT fmi3GetContinuousStatesTYPE fmi3GetContinuousStates;
FMI3_EXPORT fmi3GetNominalsOfContinuousStatesTYPE fmi3GetNominalsOfContinuousStates;
FMI3_EXPORT fmi3GetNumberOfEventIndicatorsTYPE fmi3GetNumberOfEventIndicators;
FMI3_EXPORT fmi3GetNumberOfContinuousStatesTYPE fmi3GetNumberOfContinuousStates;
FMI3_EXPORT fmi3EnterStepModeTYPE fmi3EnterStepMode;
FMI3_EXPORT fmi3GetOutputDerivativesTYPE fmi3GetOutputDerivatives;
FMI3_EXPORT fmi3DoStepTYPE fmi3DoStep;
FMI3_EXPORT fmi3ActivateModelPartitionTYPE fmi3ActivateModelPartition;

typedef struct fmi3_instance {
    atd_fmu *fmu;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    int cs;
} fmi3_instance;

static void log3(void *user, atd_fmu_status status, const char *category, const char *message)
{
    const fmi3_instance *in = user;
    if (in->log != NULL) {
        in->log(in->env, (fmi3Status)status, category, message);
    }
}

#define INSTANCE(c) fmi3_instance *in = (fmi3_instance *)(c); \
    if (in == NULL) { return fmi3Error; }

const char *fmi3GetVersion(void)
{
    return "3.0";
}

static fmi3Instance instantiate(fmi3String instanceName, fmi3String resourcePath, int cs,
                                fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                fmi3LogMessageCallback logMessage)
{
    if (instanceName == NULL || resourcePath == NULL) {
        if (logMessage != NULL) {
            logMessage(env, fmi3Error, "logStatusError",
                       "Instantiate: null instance name or resource path (the FMU's scenario is "
                       "in its resources folder)");
        }
        return NULL;
    }
    fmi3_instance *in = calloc(1, sizeof *in);
    if (in == NULL) {
        return NULL;
    }
    in->env = env;
    in->log = logMessage;
    in->cs = cs;
    in->fmu = atd_fmu_create(instanceName, resourcePath, cs, log3, in, loggingOn);
    if (in->fmu == NULL) {
        free(in);
        return NULL;
    }
    return in;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instantiationToken;
    (void)visible;
    return instantiate(instanceName, resourcePath, 0, loggingOn, instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)instantiationToken;
    (void)visible;
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    if (eventModeUsed) {
        if (logMessage != NULL) {
            logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                       "fmi3InstantiateCoSimulation: eventModeUsed, but this FMU has no event "
                       "mode in co-simulation (hasEventMode=\"false\"): it handles every event "
                       "inside fmi3DoStep");
        }
        return NULL;
    }
    return instantiate(instanceName, resourcePath, 1, loggingOn, instanceEnvironment, logMessage);
}

void fmi3FreeInstance(fmi3Instance instance)
{
    fmi3_instance *in = instance;
    if (in != NULL) {
        atd_fmu_destroy(in->fmu);
        free(in);
    }
}

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    INSTANCE(instance);
    (void)nCategories;
    (void)categories;
    atd_fmu_set_logging(in->fmu, loggingOn);
    return fmi3OK;
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    INSTANCE(instance);
    (void)toleranceDefined;
    (void)tolerance;
    return (fmi3Status)atd_fmu_enter_init(in->fmu, startTime, stopTimeDefined, stopTime);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    INSTANCE(instance);
    return (fmi3Status)atd_fmu_exit_init(in->fmu);
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    INSTANCE(instance);
    if (in->cs) {
        return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3EnterEventMode in co-simulation");
    }
    return (fmi3Status)atd_fmu_enter_event_mode(in->fmu);
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    INSTANCE(instance);
    return (fmi3Status)atd_fmu_terminate(in->fmu);
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    INSTANCE(instance);
    return (fmi3Status)atd_fmu_reset(in->fmu);
}

/* ---- values ------------------------------------------------------------------------------ */

#define CHUNK 256

/* nValues must equal nValueReferences: the FMU has scalar variables only. */
static fmi3Status check_counts(fmi3_instance *in, size_t nvr, size_t nv, const char *what)
{
    if (nvr != nv) {
        return (fmi3Status)atd_fmu_unsupported(
            in->fmu, what[0] == 'G' ? "Get with nValues != nValueReferences (no arrays)"
                                    : "Set with nValues != nValueReferences (no arrays)");
    }
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    INSTANCE(instance);
    if (check_counts(in, nValueReferences, nValues, "Get") != fmi3OK) {
        return fmi3Error;
    }
    return (fmi3Status)atd_fmu_get(in->fmu, 'r', valueReferences, nValueReferences, values);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    INSTANCE(instance);
    if (check_counts(in, nValueReferences, nValues, "Set") != fmi3OK) {
        return fmi3Error;
    }
    return (fmi3Status)atd_fmu_set(in->fmu, 'r', valueReferences, nValueReferences, values);
}

/* The conversions of the integer and boolean values to and from the instance's doubles. */
static fmi3Int32 from_double_Int32(double v)
{
    return (fmi3Int32)v;
}

static fmi3Boolean from_double_Boolean(double v)
{
    return v != 0.0;
}

static double to_double_Int32(fmi3Int32 v)
{
    return v;
}

static double to_double_Boolean(fmi3Boolean v)
{
    return v ? 1.0 : 0.0;
}

/* GetInt32, SetInt32, GetBoolean and SetBoolean: the values of kind, converted chunk by chunk
 * (one definition each, generated). */
#define GET_CONVERTED(Type, kind)                                                                 \
    fmi3Status fmi3Get##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],   \
                             size_t nValueReferences, fmi3##Type values[], size_t nValues)        \
    {                                                                                             \
        INSTANCE(instance);                                                                       \
        double v[CHUNK];                                                                          \
        if (check_counts(in, nValueReferences, nValues, "Get") != fmi3OK) {                       \
            return fmi3Error;                                                                     \
        }                                                                                         \
        if (nValueReferences > 0 && (valueReferences == NULL || values == NULL)) {                \
            return (fmi3Status)atd_fmu_get(in->fmu, kind, NULL, nValueReferences, NULL);          \
        }                                                                                         \
        for (size_t at = 0; at < nValueReferences; at += CHUNK) {                                 \
            size_t n = nValueReferences - at < CHUNK ? nValueReferences - at : CHUNK;             \
            fmi3Status s = (fmi3Status)atd_fmu_get(in->fmu, kind, valueReferences + at, n, v);    \
            if (s > fmi3Warning) {                                                                \
                return s;                                                                         \
            }                                                                                     \
            for (size_t k = 0; k < n; k++) {                                                      \
                values[at + k] = from_double_##Type(v[k]);                                        \
            }                                                                                     \
        }                                                                                         \
        return fmi3OK;                                                                            \
    }

#define SET_CONVERTED(Type, kind)                                                                 \
    fmi3Status fmi3Set##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],   \
                             size_t nValueReferences, const fmi3##Type values[], size_t nValues)  \
    {                                                                                             \
        INSTANCE(instance);                                                                       \
        double v[CHUNK];                                                                          \
        if (check_counts(in, nValueReferences, nValues, "Set") != fmi3OK) {                       \
            return fmi3Error;                                                                     \
        }                                                                                         \
        if (nValueReferences > 0 && (valueReferences == NULL || values == NULL)) {                \
            return (fmi3Status)atd_fmu_set(in->fmu, kind, NULL, nValueReferences, NULL);          \
        }                                                                                         \
        for (size_t at = 0; at < nValueReferences; at += CHUNK) {                                 \
            size_t n = nValueReferences - at < CHUNK ? nValueReferences - at : CHUNK;             \
            for (size_t k = 0; k < n; k++) {                                                      \
                v[k] = to_double_##Type(values[at + k]);                                          \
            }                                                                                     \
            fmi3Status s = (fmi3Status)atd_fmu_set(in->fmu, kind, valueReferences + at, n, v);    \
            if (s > fmi3Warning) {                                                                \
                return s;                                                                         \
            }                                                                                     \
        }                                                                                         \
        return fmi3OK;                                                                            \
    }

GET_CONVERTED(Int32, 'i')
SET_CONVERTED(Int32, 'i')
GET_CONVERTED(Boolean, 'b')
SET_CONVERTED(Boolean, 'b')

/* ---- model exchange ---------------------------------------------------------------------- */

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    INSTANCE(instance);
    if (discreteStatesNeedUpdate == NULL || terminateSimulation == NULL ||
        nominalsOfContinuousStatesChanged == NULL || valuesOfContinuousStatesChanged == NULL ||
        nextEventTimeDefined == NULL || nextEventTime == NULL) {
        return (fmi3Status)atd_fmu_update_discrete(in->fmu, NULL, NULL);
    }
    int changed = 0;
    double next = INFINITY;
    fmi3Status s = (fmi3Status)atd_fmu_update_discrete(in->fmu, &changed, &next);
    *discreteStatesNeedUpdate = false;
    *terminateSimulation = false;
    *nominalsOfContinuousStatesChanged = false;
    *valuesOfContinuousStatesChanged = changed != 0;
    *nextEventTimeDefined = isfinite(next) != 0;
    *nextEventTime = isfinite(next) ? next : 0.0;
    return s;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    INSTANCE(instance);
    return (fmi3Status)atd_fmu_enter_continuous_mode(in->fmu);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation)
{
    INSTANCE(instance);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (enterEventMode == NULL || terminateSimulation == NULL) {
        return (fmi3Status)atd_fmu_completed_step(in->fmu, NULL);
    }
    int enter = 0;
    fmi3Status s = (fmi3Status)atd_fmu_completed_step(in->fmu, &enter);
    *enterEventMode = enter != 0;
    *terminateSimulation = false;
    return s;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    INSTANCE(instance);
    return (fmi3Status)atd_fmu_set_time(in->fmu, time);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    INSTANCE(instance);
    return (fmi3Status)atd_fmu_set_states(in->fmu, continuousStates, nContinuousStates);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    INSTANCE(instance);
    return (fmi3Status)atd_fmu_get_derivatives(in->fmu, derivatives, nContinuousStates);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators)
{
    INSTANCE(instance);
    return (fmi3Status)atd_fmu_get_indicators(in->fmu, eventIndicators, nEventIndicators);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    INSTANCE(instance);
    return (fmi3Status)atd_fmu_get_states(in->fmu, continuousStates, nContinuousStates);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates)
{
    INSTANCE(instance);
    return (fmi3Status)atd_fmu_get_nominals(in->fmu, nominals, nContinuousStates);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    INSTANCE(instance);
    if (nEventIndicators == NULL) {
        return (fmi3Status)atd_fmu_get_indicators(in->fmu, NULL, 1);
    }
    *nEventIndicators = atd_fmu_ng(in->fmu);
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    INSTANCE(instance);
    if (nContinuousStates == NULL) {
        return (fmi3Status)atd_fmu_get_states(in->fmu, NULL, 1);
    }
    *nContinuousStates = atd_fmu_nx(in->fmu);
    return fmi3OK;
}

/* ---- co-simulation ----------------------------------------------------------------------- */

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    INSTANCE(instance);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (eventHandlingNeeded == NULL || terminateSimulation == NULL || earlyReturn == NULL ||
        lastSuccessfulTime == NULL) {
        return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3DoStep with a null output argument");
    }
    fmi3Status s = (fmi3Status)atd_fmu_do_step(in->fmu, currentCommunicationPoint,
                                               communicationStepSize);
    *eventHandlingNeeded = false;
    *terminateSimulation = false;
    *earlyReturn = false;
    *lastSuccessfulTime = atd_fmu_time(in->fmu);
    return s;
}

/* ---- what the FMU does not support --------------------------------------------------------- */

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)instanceEnvironment;
    (void)logMessage;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    return NULL;
}

/* The getters and setters of the types the FMU has no variable of: an error naming the
 * function (one definition each, generated). */
/* NOLINTBEGIN(readability-non-const-parameter) */
#define UNSUPPORTED_GET(Type)                                                                     \
    fmi3Status fmi3Get##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],   \
                             size_t nValueReferences, fmi3##Type values[], size_t nValues)        \
    {                                                                                             \
        INSTANCE(instance);                                                                       \
        (void)valueReferences;                                                                    \
        (void)nValueReferences;                                                                   \
        (void)values;                                                                             \
        (void)nValues;                                                                            \
        return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3Get" #Type);                         \
    }

#define UNSUPPORTED_SET(Type)                                                                     \
    fmi3Status fmi3Set##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],   \
                             size_t nValueReferences, const fmi3##Type values[], size_t nValues)  \
    {                                                                                             \
        INSTANCE(instance);                                                                       \
        (void)valueReferences;                                                                    \
        (void)nValueReferences;                                                                   \
        (void)values;                                                                             \
        (void)nValues;                                                                            \
        return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3Set" #Type);                         \
    }

UNSUPPORTED_GET(Float32)
UNSUPPORTED_GET(Int8)
UNSUPPORTED_GET(UInt8)
UNSUPPORTED_GET(Int16)
UNSUPPORTED_GET(UInt16)
UNSUPPORTED_GET(UInt32)
UNSUPPORTED_GET(Int64)
UNSUPPORTED_GET(UInt64)
UNSUPPORTED_GET(String)
/* NOLINTEND(readability-non-const-parameter) */

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], /* NOLINT(readability-non-const-parameter) */
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[], /* NOLINT(readability-non-const-parameter) */
                         size_t nValues)
{
    INSTANCE(instance);
    (void)valueReferences;
    (void)nValueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3GetBinary");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], /* NOLINT(readability-non-const-parameter) */
                        size_t nValueReferences, fmi3Clock values[]) /* NOLINT(readability-non-const-parameter) */
{
    INSTANCE(instance);
    (void)valueReferences;
    (void)nValueReferences;
    (void)values;
    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3GetClock");
}

UNSUPPORTED_SET(Float32)
UNSUPPORTED_SET(Int8)
UNSUPPORTED_SET(UInt8)
UNSUPPORTED_SET(Int16)
UNSUPPORTED_SET(UInt16)
UNSUPPORTED_SET(UInt32)
UNSUPPORTED_SET(Int64)
UNSUPPORTED_SET(UInt64)
UNSUPPORTED_SET(String)

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    INSTANCE(instance);
    (void)valueReferences;
    (void)nValueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3SetBinary");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[])
{
    INSTANCE(instance);
    (void)valueReferences;
    (void)nValueReferences;
    (void)values;
    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3SetClock");
}

fmi3Status fmi3GetNumberOfVariableDependencies(
    fmi3Instance instance, fmi3ValueReference valueReference, size_t* nDependencies) /* NOLINT(readability-non-const-parameter) */
{
    INSTANCE(instance);
    (void)valueReference;
    (void)nDependencies;
    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3GetNumberOfVariableDependencies");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], /* NOLINT(readability-non-const-parameter) */
                                       fmi3ValueReference independents[], /* NOLINT(readability-non-const-parameter) */
                                       size_t elementIndicesOfIndependents[], /* NOLINT(readability-non-const-parameter) */
                                       fmi3DependencyKind dependencyKinds[], /* NOLINT(readability-non-const-parameter) */
                                       size_t nDependencies)
{
    INSTANCE(instance);
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3GetVariableDependencies");
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState* FMUState)
{
    INSTANCE(instance);
    return (fmi3Status)atd_fmu_state_get(in->fmu, FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    INSTANCE(instance);
    return (fmi3Status)atd_fmu_state_set(in->fmu, FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState* FMUState)
{
    INSTANCE(instance);
    return (fmi3Status)atd_fmu_state_free(in->fmu, FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState,
                                      size_t* size)
{
    INSTANCE(instance);
    return (fmi3Status)atd_fmu_state_size(in->fmu, FMUState, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size)
{
    INSTANCE(instance);
    return (fmi3Status)atd_fmu_state_serialize(in->fmu, FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState* FMUState)
{
    INSTANCE(instance);
    return (fmi3Status)atd_fmu_state_deserialize(in->fmu, serializedState, size, FMUState);
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance,
                                        const fmi3ValueReference unknowns[], size_t nUnknowns, /* NOLINT(readability-non-const-parameter) */
                                        const fmi3ValueReference knowns[], size_t nKnowns, /* NOLINT(readability-non-const-parameter) */
                                        const fmi3Float64 seed[], size_t nSeed, /* NOLINT(readability-non-const-parameter) */
                                        fmi3Float64 sensitivity[], size_t nSensitivity) /* NOLINT(readability-non-const-parameter) */
{
    INSTANCE(instance);
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3GetDirectionalDerivative");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], /* NOLINT(readability-non-const-parameter) */
                                    size_t nUnknowns, const fmi3ValueReference knowns[], /* NOLINT(readability-non-const-parameter) */
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, /* NOLINT(readability-non-const-parameter) */
                                    fmi3Float64 sensitivity[], size_t nSensitivity) /* NOLINT(readability-non-const-parameter) */
{
    INSTANCE(instance);
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3GetAdjointDerivative");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    INSTANCE(instance);

    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3EnterConfigurationMode");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    INSTANCE(instance);

    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3ExitConfigurationMode");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance,
                                  const fmi3ValueReference valueReferences[], /* NOLINT(readability-non-const-parameter) */
                                  size_t nValueReferences, fmi3Float64 intervals[], /* NOLINT(readability-non-const-parameter) */
                                  fmi3IntervalQualifier qualifiers[]) /* NOLINT(readability-non-const-parameter) */
{
    INSTANCE(instance);
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    (void)qualifiers;
    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3GetIntervalDecimal");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[], /* NOLINT(readability-non-const-parameter) */
                                   size_t nValueReferences, fmi3UInt64 counters[], /* NOLINT(readability-non-const-parameter) */
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) /* NOLINT(readability-non-const-parameter) */
{
    INSTANCE(instance);
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3GetIntervalFraction");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance,
                               const fmi3ValueReference valueReferences[], /* NOLINT(readability-non-const-parameter) */
                               size_t nValueReferences, fmi3Float64 shifts[]) /* NOLINT(readability-non-const-parameter) */
{
    INSTANCE(instance);
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3GetShiftDecimal");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance,
                                const fmi3ValueReference valueReferences[], /* NOLINT(readability-non-const-parameter) */
                                size_t nValueReferences, fmi3UInt64 counters[], /* NOLINT(readability-non-const-parameter) */
                                fmi3UInt64 resolutions[]) /* NOLINT(readability-non-const-parameter) */
{
    INSTANCE(instance);
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3GetShiftFraction");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance,
                                  const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    INSTANCE(instance);
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3SetIntervalDecimal");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    INSTANCE(instance);
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3SetIntervalFraction");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance,
                               const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    INSTANCE(instance);
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3SetShiftDecimal");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance,
                                const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    INSTANCE(instance);
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3SetShiftFraction");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    INSTANCE(instance);

    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3EvaluateDiscreteStates");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance,
                                    const fmi3ValueReference valueReferences[], /* NOLINT(readability-non-const-parameter) */
                                    size_t nValueReferences, const fmi3Int32 orders[], /* NOLINT(readability-non-const-parameter) */
                                    fmi3Float64 values[], size_t nValues) /* NOLINT(readability-non-const-parameter) */
{
    INSTANCE(instance);
    (void)valueReferences;
    (void)nValueReferences;
    (void)orders;
    (void)values;
    (void)nValues;
    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3GetOutputDerivatives");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    INSTANCE(instance);
    (void)clockReference;
    (void)activationTime;
    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3ActivateModelPartition");
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    INSTANCE(instance);

    return (fmi3Status)atd_fmu_unsupported(in->fmu, "fmi3EnterStepMode");
}
