/* libFuzzer harness: cycle files. Each input is loaded as a cycle file twice, as a header-
 * line table (input.cfg) and as a list of speeds named by its unit (input_kmh.txt), with a
 * phase table beside the second made of the same bytes; a cycle that loads is validated,
 * sampled and measured against itself (the EPA band, SAE J2951) and applied to a scenario.
 * The first is also loaded as a converter table and evaluated. Any crash, leak or sanitizer
 * report is a finding. */
#define _POSIX_C_SOURCE 200809L

#include <stdlib.h>

#include "atdrive/cycle.h"
#include "atdrive/io.h"
#include "atdrive/scenario.h"
#include "atdrive/status.h"
#include "fuzz_util.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static fuzz_dir dir;

/* Writes data[size] to path; exits on failure. */
static void write_file(const char *path, const uint8_t *data, size_t size)
{
    FILE *f = fopen(path, "wb");
    if (f == NULL || fwrite(data, 1, size, f) != size || fclose(f) != 0) {
        perror("fuzz: writing a cycle file");
        exit(2);
    }
}

static void exercise(atd_ctx *ctx, const char *path)
{
    atd_cycle *c = atd_cycle_load(ctx, path);
    if (c == NULL) {
        return;
    }
    (void)atd_cycle_validate(ctx, c);
    double t0 = c->t_s[0], t1 = c->t_s[c->n - 1];
    (void)atd_cycle_speed(c, 0.5 * (t0 + t1));
    (void)atd_cycle_distance(c, t1);
    /* The trace against itself over its first 100 s at most. */
    size_t n = c->n < 1000 ? c->n : 1000;
    if (c->t_s[n - 1] - t0 <= 100.0) {
        atd_vehicle_params vp;
        atd_vehicle_params_default(&vp);
        atd_trace_quality q;
        (void)atd_trace_quality_compute(ctx, c, &vp, c->t_s, c->v_m_s, n, t0, c->t_s[n - 1],
                                        &q);
    }
    atd_scenario *s = atd_scenario_create(ctx, ATD_SCENARIO_DRIVELINE);
    if (s != NULL && atd_cycle_apply(ctx, c, s) == ATD_OK) {
        (void)atd_scenario_validate(ctx, s);
    }
    atd_scenario_destroy(s);
    atd_cycle_destroy(c);
}

/* The same bytes as a converter table (a CSV with units in its header, like a cycle file);
 * one that loads is evaluated across and beyond its speed ratios. */
static void exercise_table(atd_ctx *ctx, const char *path)
{
    static atd_converter_table t;
    if (atd_converter_table_load(ctx, path, &t) != ATD_OK) {
        return;
    }
    for (int k = -20; k <= 120; k++) {
        double tp, tt;
        atd_converter_table_eval(&t, 100.0, (double)k, &tp, &tt);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static char list[160], phases[160];
    if (dir.root[0] == '\0') {
        fuzz_dir_init(&dir);
        snprintf(list, sizeof list, "%s/scen/input_kmh.txt", dir.root);
        snprintf(phases, sizeof phases, "%s/scen/input_kmh.phases.csv", dir.root);
    }
    fuzz_write_input(&dir, data, size);
    write_file(list, data, size);
    write_file(phases, data, size);
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        return 0;
    }
    exercise(ctx, dir.input);
    exercise(ctx, list);
    exercise_table(ctx, dir.input);
    atd_ctx_destroy(ctx);
    unlink(list);
    unlink(phases);
    return 0;
}
