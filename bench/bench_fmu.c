/* atdrive-bench-fmu: the cost of one co-simulation communication step of an FMU against the
 * native fixed-step mode, in one process.
 *
 *   atdrive-bench-fmu [--scenario NAME] [--step S] [--seconds T] [--repeat N]
 *
 * For the scenario (default fig11_engine_braking, from the source tree) it times, over the
 * first T simulated seconds (default 10) in communication steps of S (default 1e-3 s):
 *  1. the native fixed-step handle (atd_fixed_step, RK4 with step S, events located): the
 *     baseline, one call per tick;
 *  2. the FMU's co-simulation step (src/fmu, compiled in; the FMI 2 and 3 entry points add one
 *     call around it) with the fixed-step mode of `atdrive fmu --fixed-step S`;
 *  3. the same with CVODE, the scenario's solver (each step a new solver run);
 * and prints the median over N repetitions (default 5) of the time per communication step and
 * its ratio to the baseline. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "atdrive/assembly.h"
#include "atdrive/io.h"
#include "atdrive/solver.h"
#include "atdrive/status.h"
#include "fmu/fmu.h"
#include "model/scenario_blob.h"
#include "bench_util.h"

static int write_resources(atd_ctx *ctx, const atd_scenario *s, const char *dir)
{
    unsigned char *blob = NULL;
    size_t len = 0;
    if (atd_scenario_blob_write(ctx, s, &blob, &len) != ATD_OK) {
        return -1;
    }
    char path[512];
    snprintf(path, sizeof path, "%s/" ATD_FMU_SCENARIO_FILE, dir);
    FILE *f = fopen(path, "wb");
    int rc = f != NULL && fwrite(blob, 1, len, f) == len ? 0 : -1;
    if (f != NULL && fclose(f) != 0) {
        rc = -1;
    }
    free(blob);
    return rc;
}

static void remove_resources(const char *dir)
{
    char path[512];
    snprintf(path, sizeof path, "%s/" ATD_FMU_SCENARIO_FILE, dir);
    unlink(path);
    rmdir(dir);
}

static void on_log(void *user, atd_fmu_status status, const char *category, const char *msg)
{
    (void)user;
    (void)status;
    (void)category;
    fprintf(stderr, "fmu: %s\n", msg);
}

/* Seconds for n steps of the native fixed-step handle. */
static double native(atd_ctx *ctx, const atd_scenario *s, double h, long n)
{
    atd_assembly *a = atd_assembly_create(ctx, s);
    const atd_model *m = a != NULL ? atd_assembly_model(a) : NULL;
    double x[64];
    atd_solver_opts o = s->solver;
    o.fixed.step_s = h;
    atd_fixed *f = NULL;
    if (m == NULL || m->ops->initialize(m->self, s->t_start_s, x) != 0 ||
        (f = atd_fixed_create(ctx, m, &o)) == NULL ||
        atd_fixed_start(f, s->t_start_s, INFINITY, h, x, NULL, NULL) != ATD_OK) {
        atd_fixed_destroy(f);
        atd_assembly_destroy(a);
        return NAN;
    }
    double t0 = now_s();
    for (long k = 0; k < n; k++) {
        if (atd_fixed_step(f) != ATD_OK) {
            break;
        }
    }
    double dt = now_s() - t0;
    atd_fixed_destroy(f);
    atd_assembly_destroy(a);
    return dt;
}

/* Seconds for n co-simulation steps of the FMU whose resources are in dir. */
static double cosim(const char *dir, const atd_scenario *s, double h, long n)
{
    atd_fmu *f = atd_fmu_create("bench", dir, 1, on_log, NULL, 0);
    if (f == NULL || atd_fmu_enter_init(f, s->t_start_s, 0, 0.0) != ATD_FMU_OK ||
        atd_fmu_exit_init(f) != ATD_FMU_OK) {
        atd_fmu_destroy(f);
        return NAN;
    }
    double t0 = now_s();
    for (long k = 0; k < n; k++) {
        if (atd_fmu_do_step(f, atd_fmu_time(f), h) != ATD_FMU_OK) {
            atd_fmu_destroy(f);
            return NAN;
        }
    }
    double dt = now_s() - t0;
    atd_fmu_destroy(f);
    return dt;
}

int main(int argc, char **argv)
{
    const char *name = "fig11_engine_braking";
    double h = 1e-3, seconds = 10.0;
    int repeat = 5;
    for (int i = 1; i + 1 < argc; i += 2) {
        if (strcmp(argv[i], "--scenario") == 0) {
            name = argv[i + 1];
        } else if (strcmp(argv[i], "--step") == 0) {
            h = atof(argv[i + 1]);
        } else if (strcmp(argv[i], "--seconds") == 0) {
            seconds = atof(argv[i + 1]);
        } else if (strcmp(argv[i], "--repeat") == 0) {
            repeat = atoi(argv[i + 1]);
        }
    }
    if (!(h > 0.0) || !(seconds > 0.0) || repeat < 1 || repeat > 100) {
        fprintf(stderr, "usage: atdrive-bench-fmu [--scenario NAME] [--step S] [--seconds T] "
                        "[--repeat N]\n");
        return 2;
    }
    atd_ctx *ctx = atd_ctx_create();
    char path[1024];
    snprintf(path, sizeof path, "%s/scenarios/%s.cfg", ATD_SOURCE_DIR, name);
    atd_scenario *s = atd_scenario_load(ctx, path);
    if (s == NULL) {
        fprintf(stderr, "%s\n", atd_ctx_message(ctx));
        return 1;
    }
    seconds = fmin(seconds, s->duration_s);
    long n = (long)floor(seconds / h + 0.5);
    char dir_fixed[] = "/tmp/atd_bench_fmu_XXXXXX", dir_cvode[] = "/tmp/atd_bench_fmu_XXXXXX";
    if (mkdtemp(dir_fixed) == NULL || mkdtemp(dir_cvode) == NULL) {
        return 1;
    }
    int rc = write_resources(ctx, s, dir_cvode);
    s->solver.method = ATD_SOLVER_FIXED_STEP;
    s->solver.fixed.step_s = h;
    rc = rc == 0 ? write_resources(ctx, s, dir_fixed) : rc;
    s->solver.method = ATD_SOLVER_CVODE;
    if (rc != 0) {
        fprintf(stderr, "cannot write the FMU's resources\n");
        return 1;
    }
    double t_native[100], t_fixed[100], t_cvode[100];
    for (int r = 0; r < repeat; r++) {
        t_native[r] = native(ctx, s, h, n);
        t_fixed[r] = cosim(dir_fixed, s, h, n);
        t_cvode[r] = cosim(dir_cvode, s, h, n);
    }
    double base = median(t_native, (size_t)repeat) / (double)n;
    double fx = median(t_fixed, (size_t)repeat) / (double)n;
    double cv = median(t_cvode, (size_t)repeat) / (double)n;
    printf("%s, %ld communication steps of %g s, median of %d\n", name, n, h, repeat);
    printf("%-44s %10.2f us/step %7.2fx\n", "native fixed step (atd_fixed_step, baseline)",
           1e6 * base, 1.0);
    printf("%-44s %10.2f us/step %7.2fx\n", "FMU co-simulation, fixed step", 1e6 * fx, fx / base);
    printf("%-44s %10.2f us/step %7.2fx\n", "FMU co-simulation, CVODE", 1e6 * cv, cv / base);
    remove_resources(dir_fixed);
    remove_resources(dir_cvode);
    atd_scenario_destroy(s);
    atd_ctx_destroy(ctx);
    return isfinite(base) && isfinite(fx) && isfinite(cv) ? 0 : 1;
}
