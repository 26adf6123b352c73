/* libFuzzer harness: sequences of FMI calls on atdrive's FMUs (src/fmu, compiled in). Each
 * input is a program: its first byte chooses FMI 2.0 or 3.0 and model exchange or
 * co-simulation, then every byte is a call (instantiate, setup and initialization, get and
 * set of any value reference with any value, set time and states, derivatives, indicators,
 * event mode and updates, steps, terminate, reset, free) and the bytes after it its
 * arguments. The calls come in any order with any arguments, the forbidden ones included: the
 * FMU must answer each with a status and never crash, leak or read out of bounds. The FMU's
 * resources are the paper's open-converter rig scenario, written once into a scratch
 * directory. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "atdrive/io.h"
#include "atdrive/status.h"
#include "fmi2Functions.h"
#include "fmi3FunctionTypes.h"
#include "fmu/fmu.h"
#include "model/scenario_blob.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* The FMI 3 functions the harness calls (fmi3.c defines them). */
fmi3InstantiateModelExchangeTYPE fmi3InstantiateModelExchange;
fmi3InstantiateCoSimulationTYPE fmi3InstantiateCoSimulation;
fmi3FreeInstanceTYPE fmi3FreeInstance;
fmi3EnterInitializationModeTYPE fmi3EnterInitializationMode;
fmi3ExitInitializationModeTYPE fmi3ExitInitializationMode;
fmi3EnterEventModeTYPE fmi3EnterEventMode;
fmi3TerminateTYPE fmi3Terminate;
fmi3ResetTYPE fmi3Reset;
fmi3GetFloat64TYPE fmi3GetFloat64;
fmi3SetFloat64TYPE fmi3SetFloat64;
fmi3UpdateDiscreteStatesTYPE fmi3UpdateDiscreteStates;
fmi3EnterContinuousTimeModeTYPE fmi3EnterContinuousTimeMode;
fmi3CompletedIntegratorStepTYPE fmi3CompletedIntegratorStep;
fmi3SetTimeTYPE fmi3SetTime;
fmi3SetContinuousStatesTYPE fmi3SetContinuousStates;
fmi3GetContinuousStateDerivativesTYPE fmi3GetContinuousStateDerivatives;
fmi3GetEventIndicatorsTYPE fmi3GetEventIndicators;
fmi3GetContinuousStatesTYPE fmi3GetContinuousStates;
fmi3DoStepTYPE fmi3DoStep;
fmi3GetFMUStateTYPE fmi3GetFMUState;
fmi3SetFMUStateTYPE fmi3SetFMUState;
fmi3FreeFMUStateTYPE fmi3FreeFMUState;
fmi3SerializedFMUStateSizeTYPE fmi3SerializedFMUStateSize;
fmi3SerializeFMUStateTYPE fmi3SerializeFMUState;
fmi3DeserializeFMUStateTYPE fmi3DeserializeFMUState;

static char resources[256];

static void remove_resources(void)
{
    char path[512];
    snprintf(path, sizeof path, "%s/" ATD_FMU_SCENARIO_FILE, resources);
    unlink(path);
    rmdir(resources);
}

static int make_resources(void)
{
    snprintf(resources, sizeof resources, "/tmp/atd_fuzz_fmi_XXXXXX");
    if (mkdtemp(resources) == NULL) {
        return -1;
    }
    atexit(remove_resources);
    atd_ctx *ctx = atd_ctx_create();
    atd_scenario *s = atd_scenario_load(ctx, ATD_SOURCE_DIR "/scenarios/fig04_rig_open.cfg");
    unsigned char *blob = NULL;
    size_t len = 0;
    int rc = s != NULL ? atd_scenario_blob_write(ctx, s, &blob, &len) : -1;
    if (rc == ATD_OK) {
        char path[512];
        snprintf(path, sizeof path, "%s/" ATD_FMU_SCENARIO_FILE, resources);
        FILE *f = fopen(path, "wb");
        rc = f != NULL && fwrite(blob, 1, len, f) == len ? 0 : -1;
        if (f != NULL && fclose(f) != 0) {
            rc = -1;
        }
    }
    free(blob);
    atd_scenario_destroy(s);
    atd_ctx_destroy(ctx);
    return rc;
}

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                    fmi2String category, fmi2String message, ...)
{
    (void)env;
    (void)name;
    (void)status;
    (void)category;
    (void)message;
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                    fmi3String message)
{
    (void)env;
    (void)status;
    (void)category;
    (void)message;
}

/* The program's reader. */
typedef struct prog {
    const uint8_t *p;
    size_t n;
} prog;

static unsigned byte(prog *r)
{
    if (r->n == 0) {
        return 0;
    }
    r->n--;
    return *r->p++;
}

/* A value: one of a few chosen ones (within and at the edges of the ranges, non-finite), or
 * eight raw bytes. */
static double value(prog *r)
{
    static const double chosen[] = {0.0, 1.0, -1.0, 0.5, 50.0, 100.0, 1e4, -1e4, 1e30,
                                    -1e30, INFINITY, -INFINITY, NAN, 1e-300, 90.0, 1417.0};
    unsigned k = byte(r);
    if (k < 240) {
        return chosen[k % (sizeof chosen / sizeof chosen[0])];
    }
    double v = 0.0;
    uint8_t b[8] = {0};
    for (size_t i = 0; i < 8; i++) {
        b[i] = (uint8_t)byte(r);
    }
    memcpy(&v, b, sizeof v);
    return v;
}

#define NX_MAX 64

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static int ready;
    if (!ready) {
        if (make_resources() != 0) {
            abort();
        }
        ready = 1;
    }
    prog r = {data, size};
    unsigned head = byte(&r);
    int fmi3 = (head & 1) != 0, cs = (head & 2) != 0;
    char uri[300];
    snprintf(uri, sizeof uri, "file://%s", resources);
    fmi2CallbackFunctions cb = {.logger = logger2, .allocateMemory = calloc, .freeMemory = free};
    void *c = NULL;
    void *st = NULL; /* an FMU state */
    double t = 0.0, x[NX_MAX], buf[NX_MAX];
    for (size_t i = 0; i < NX_MAX; i++) {
        x[i] = buf[i] = 0.0;
    }
    for (int calls = 0; calls < 48 && r.n > 0; calls++) {
        unsigned op = byte(&r) % 21;
        unsigned vr = byte(&r) | (byte(&r) << 8);
        size_t n = byte(&r) % 4;
        double v = value(&r);
        fmi2ValueReference vrs[4] = {vr, vr + 1, vr % 64, vr % 300};
        double vals[4] = {v, v, v, v};
        fmi2Boolean b1 = fmi2False, b2 = fmi2False;
        fmi3Boolean c1 = false, c2 = false, c3 = false, c4 = false, c5 = false;
        double f1 = 0.0;
        size_t nx = byte(&r) % 12;
        if (c == NULL && op != 0) {
            continue;
        }
        switch (op) {
        case 0:
            if (c == NULL) {
                c = fmi3 ? (cs ? fmi3InstantiateCoSimulation("f", "", resources, false, true, false,
                                                             false, NULL, 0, NULL, logger3, NULL)
                               : fmi3InstantiateModelExchange("f", "", resources, false, true,
                                                              NULL, logger3))
                         : fmi2Instantiate("f", cs ? fmi2CoSimulation : fmi2ModelExchange, "",
                                           uri, &cb, fmi2False, fmi2True);
            }
            break;
        case 1:
            if (fmi3) {
                (void)fmi3EnterInitializationMode(c, false, 0.0, !isnan(v) ? 0.0 : v, n == 1, 1.0);
            } else {
                (void)fmi2SetupExperiment(c, fmi2False, 0.0, n == 3 ? v : 0.0, n == 1, 1.0);
                (void)fmi2EnterInitializationMode(c);
            }
            break;
        case 2:
            (void)(fmi3 ? (int)fmi3ExitInitializationMode(c) : (int)fmi2ExitInitializationMode(c));
            break;
        case 3:
            (void)(fmi3 ? (int)fmi3GetFloat64(c, vrs, n, buf, n)
                        : (int)fmi2GetReal(c, vrs, n, buf));
            break;
        case 4:
            (void)(fmi3 ? (int)fmi3SetFloat64(c, vrs, n, vals, n)
                        : (int)fmi2SetReal(c, vrs, n, vals));
            break;
        case 5:
            t += !isnan(v) && fabs(v) < 1.0 ? v * 0.01 : 0.001;
            (void)(fmi3 ? (int)fmi3SetTime(c, t) : (int)fmi2SetTime(c, t));
            break;
        case 6:
            (void)(fmi3 ? (int)fmi3GetContinuousStates(c, x, nx)
                        : (int)fmi2GetContinuousStates(c, x, nx));
            break;
        case 7:
            x[vr % NX_MAX] = v;
            (void)(fmi3 ? (int)fmi3SetContinuousStates(c, x, nx)
                        : (int)fmi2SetContinuousStates(c, x, nx));
            break;
        case 8:
            (void)(fmi3 ? (int)fmi3GetContinuousStateDerivatives(c, buf, nx)
                        : (int)fmi2GetDerivatives(c, buf, nx));
            break;
        case 9:
            (void)(fmi3 ? (int)fmi3GetEventIndicators(c, buf, nx)
                        : (int)fmi2GetEventIndicators(c, buf, nx));
            break;
        case 10:
            (void)(fmi3 ? (int)fmi3EnterEventMode(c) : (int)fmi2EnterEventMode(c));
            break;
        case 11:
            if (fmi3) {
                (void)fmi3UpdateDiscreteStates(c, &c1, &c2, &c3, &c4, &c5, &f1);
            } else {
                fmi2EventInfo info;
                (void)fmi2NewDiscreteStates(c, n == 0 ? NULL : &info);
            }
            break;
        case 12:
            (void)(fmi3 ? (int)fmi3EnterContinuousTimeMode(c) : (int)fmi2EnterContinuousTimeMode(c));
            break;
        case 13:
            if (fmi3) {
                (void)fmi3CompletedIntegratorStep(c, true, n == 0 ? NULL : &c1, &c2);
            } else {
                (void)fmi2CompletedIntegratorStep(c, fmi2True, n == 0 ? NULL : &b1, &b2);
            }
            break;
        case 14: {
            double h = !isnan(v) && fabs(v) <= 1.0 ? fabs(v) * 0.02 : 0.001;
            double at = n == 3 ? t + 1.0 : t;
            int s = fmi3 ? (int)fmi3DoStep(c, at, h, true, &c1, &c2, &c3, &f1)
                         : (int)fmi2DoStep(c, at, h, fmi2True);
            if (s == 0) {
                t = at + h;
            }
            break;
        }
        case 15:
            (void)(fmi3 ? (int)fmi3Terminate(c) : (int)fmi2Terminate(c));
            break;
        case 16:
            (void)(fmi3 ? (int)fmi3Reset(c) : (int)fmi2Reset(c));
            t = 0.0;
            break;
        case 17:
            if (fmi3) {
                fmi3FreeInstance(c);
            } else {
                fmi2FreeInstance(c);
            }
            c = NULL;
            t = 0.0;
            break;
        case 18:
            (void)(fmi3 ? (int)fmi3GetFloat64(c, NULL, n, NULL, n)
                        : (int)fmi2GetReal(c, NULL, n, NULL));
            break;
        case 19: {
            /* FMU state: get, set, free, or a serialized round trip, a byte changed in it */
            if (n == 0) {
                (void)(fmi3 ? (int)fmi3GetFMUState(c, &st) : (int)fmi2GetFMUstate(c, &st));
            } else if (n == 1) {
                (void)(fmi3 ? (int)fmi3SetFMUState(c, st) : (int)fmi2SetFMUstate(c, st));
            } else if (n == 2) {
                (void)(fmi3 ? (int)fmi3FreeFMUState(c, &st) : (int)fmi2FreeFMUstate(c, &st));
            } else {
                size_t len = 0;
                int ok = fmi3 ? fmi3SerializedFMUStateSize(c, st, &len) == fmi3OK
                              : fmi2SerializedFMUstateSize(c, st, &len) == fmi2OK;
                unsigned char *ser = ok && len > 0 ? malloc(len) : NULL;
                if (ser != NULL) {
                    ok = fmi3 ? fmi3SerializeFMUState(c, st, ser, len) == fmi3OK
                              : fmi2SerializeFMUstate(c, st, (fmi2Byte *)ser, len) == fmi2OK;
                    if (ok && (vr & 1)) {
                        ser[vr % len] ^= (unsigned char)(1u << (vr % 8));
                    }
                    void *other = NULL;
                    size_t l2 = (vr & 2) ? len - (vr % len) : len;
                    (void)(fmi3 ? (int)fmi3DeserializeFMUState(c, ser, l2, &other)
                                : (int)fmi2DeSerializeFMUstate(c, (const fmi2Byte *)ser, l2, &other));
                    if (other != NULL) {
                        (void)(fmi3 ? (int)fmi3SetFMUState(c, other)
                                    : (int)fmi2SetFMUstate(c, other));
                        (void)(fmi3 ? (int)fmi3FreeFMUState(c, &other)
                                    : (int)fmi2FreeFMUstate(c, &other));
                    }
                    free(ser);
                }
            }
            break;
        }
        default:
            (void)(fmi3 ? (int)fmi3SetFloat64(NULL, vrs, n, vals, n)
                        : (int)fmi2SetReal(NULL, vrs, n, vals));
            break;
        }
    }
    if (c != NULL) {
        if (fmi3) {
            fmi3FreeInstance(c);
        } else {
            fmi2FreeInstance(c);
        }
    }
    free(st); /* a block of the FMU's (fmu.h), freed as FreeFMUstate frees it */
    return 0;
}
