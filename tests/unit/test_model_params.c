/* Parameters by name and by index on an assembly (atdrive/assembly.h): the enumeration is
 * complete and consistent, unknown names get a "did you mean", values out of range are
 * refused with the range, a refused set changes nothing, parameters are fixed from
 * initialize on, and a value set here runs bit for bit as the same value in a scenario
 * file. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/assembly.h"
#include "atdrive/batch.h"
#include "atdrive/io.h"
#include "atdrive/scenario.h"
#include "atdrive/solver.h"
#include "atdrive/cycle.h"
#include "atdrive/status.h"
#include "model/assembly_internal.h"
#include "test_util.h"

static atd_scenario *load(atd_ctx *ctx, const char *path)
{
    atd_scenario *s = atd_scenario_load(ctx, path);
    if (s == NULL) {
        fprintf(stderr, "%s\n", atd_ctx_message(ctx));
    }
    return s;
}

static atd_scenario *load_src(atd_ctx *ctx, const char *file)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", ATD_SOURCE_DIR, file);
    return load(ctx, path);
}

/* Every index has a name that maps back to it; names are unique; values are in range. */
static void test_enumeration(atd_ctx *ctx, const char *file, size_t expect_min,
                             const char *const *must_have, size_t n_must)
{
    atd_scenario *s = load_src(ctx, file);
    atd_assembly *a = s != NULL ? atd_assembly_create(ctx, s) : NULL;
    ATD_CHECK(a != NULL);
    if (a == NULL) {
        atd_scenario_destroy(s);
        return;
    }
    size_t n = atd_assembly_param_count(a);
    printf("%s: %zu parameters\n", file, n);
    ATD_CHECK(n >= expect_min);
    int consistent = 1, in_range = 1;
    for (size_t i = 0; i < n; i++) {
        atd_param_info info;
        size_t back = (size_t)-1;
        double v = NAN;
        if (atd_assembly_param_info(a, i, &info) != ATD_OK ||
            atd_assembly_param_index(a, info.name, &back) != ATD_OK || back != i ||
            atd_assembly_get_param_at(a, i, &v) != ATD_OK || info.unit == NULL ||
            info.description == NULL || !(info.scale > 0.0)) {
            consistent = 0;
            fprintf(stderr, "parameter %zu (%s) is not consistent\n", i, info.name);
            continue;
        }
        /* A scaled value comes back through the division by its scale: to round-off. */
        double tol = 1e-12 * fabs(v);
        if (!(v >= info.min - tol && v <= info.max + tol)) {
            in_range = 0;
            fprintf(stderr, "%s = %g outside [%g, %g]\n", info.name, v, info.min, info.max);
        }
    }
    ATD_CHECK(consistent && in_range);
    atd_param_info info;
    ATD_CHECK_STATUS(atd_assembly_param_info(a, n, &info), ATD_ERR_RANGE);
    atd_ctx_clear(ctx);
    for (size_t k = 0; k < n_must; k++) {
        size_t index;
        ATD_CHECK_STATUS(atd_assembly_param_index(a, must_have[k], &index), ATD_OK);
    }
    atd_ctx_clear(ctx);
    atd_assembly_destroy(a);
    atd_scenario_destroy(s);
}

/* Messages: unknown names with the nearest, ranges, integers, fixed after initialize. */
static void test_errors(atd_ctx *ctx)
{
    atd_scenario *s = load_src(ctx, "scenarios/fig11_engine_braking.cfg");
    atd_assembly *a = s != NULL ? atd_assembly_create(ctx, s) : NULL;
    ATD_CHECK(a != NULL);
    if (a == NULL) {
        atd_scenario_destroy(s);
        return;
    }
    double v = 0.0;
    /* The unit suffix forgotten; a typo; a group the rig lacks; an array without index. */
    ATD_CHECK_STATUS(atd_assembly_get_param(a, "engine.displacement", &v), ATD_ERR_UNKNOWN_KEY);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "did you mean 'engine.displacement_L'"));
    atd_ctx_clear(ctx);
    ATD_CHECK_STATUS(atd_assembly_set_param(a, "vehicle.mass_kgg", 1500.0), ATD_ERR_UNKNOWN_KEY);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "did you mean 'vehicle.mass_kg'"));
    atd_ctx_clear(ctx);
    ATD_CHECK_STATUS(atd_assembly_get_param(a, "gearbox.ratios", &v), ATD_ERR_UNKNOWN_KEY);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "did you mean 'gearbox.ratios[0]'"));
    atd_ctx_clear(ctx);
    ATD_CHECK_STATUS(atd_assembly_get_param(a, "gearbox.ratios[4]", &v), ATD_ERR_UNKNOWN_KEY);
    atd_ctx_clear(ctx);
    ATD_CHECK_STATUS(atd_assembly_get_param(a, "zzz", &v), ATD_ERR_UNKNOWN_KEY);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "groups: converter, lockup, engine"));
    atd_ctx_clear(ctx);

    /* Out of range: the range in the message; nothing changes. */
    double mass = 0.0, mass_after = 0.0;
    ATD_CHECK_STATUS(atd_assembly_get_param(a, "vehicle.mass_kg", &mass), ATD_OK);
    ATD_CHECK_STATUS(atd_assembly_set_param(a, "vehicle.mass_kg", -5.0), ATD_ERR_RANGE);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "vehicle.mass_kg = -5") &&
              atd_test_contains(atd_ctx_message(ctx), "allowed (0, 1e+06] kg"));
    atd_ctx_clear(ctx);
    ATD_CHECK_STATUS(atd_assembly_set_param(a, "gearbox.ratios[2]", 60.0), ATD_ERR_RANGE);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "element 2 of gearbox.ratios"));
    atd_ctx_clear(ctx);
    ATD_CHECK_STATUS(atd_assembly_get_param(a, "vehicle.mass_kg", &mass_after), ATD_OK);
    ATD_CHECK(mass_after == mass);
    ATD_CHECK_STATUS(atd_assembly_set_param(a, "lockup.faces", 2.5), ATD_ERR_TYPE);
    atd_ctx_clear(ctx);

    /* A cross-field rule of the component (ratios descending): one element alone breaks it
     * and is refused whole; both together pass. */
    double r0 = 0.0, r1 = 0.0;
    ATD_CHECK_STATUS(atd_assembly_get_param(a, "gearbox.ratios[0]", &r0), ATD_OK);
    ATD_CHECK_STATUS(atd_assembly_get_param(a, "gearbox.ratios[1]", &r1), ATD_OK);
    ATD_CHECK_STATUS(atd_assembly_set_param(a, "gearbox.ratios[1]", r0 + 0.5), ATD_ERR_RANGE);
    printf("refused: %s\n", atd_ctx_message(ctx));
    atd_ctx_clear(ctx);
    ATD_CHECK_STATUS(atd_assembly_get_param(a, "gearbox.ratios[1]", &v), ATD_OK);
    ATD_CHECK(v == r1);
    const char *const names[] = {"gearbox.ratios[0]", "gearbox.ratios[1]"};
    const double values[] = {r0 + 1.0, r0 + 0.5};
    ATD_CHECK_STATUS(atd_assembly_set_params(a, 2, names, values), ATD_OK);
    ATD_CHECK_STATUS(atd_assembly_get_param(a, "gearbox.ratios[1]", &v), ATD_OK);
    ATD_CHECK(v == r0 + 0.5);

    /* Fixed from initialize on, but for the tunable ones (the vehicle's mass). */
    const atd_model *m = atd_assembly_model(a);
    double x[64];
    ATD_CHECK_STATUS(m->ops->initialize(m->self, s->t_start_s, x), ATD_OK);
    ATD_CHECK_STATUS(atd_assembly_set_param(a, "gearbox.final_drive_ratio", 3.5), ATD_ERR_INVALID);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "fixed once the model is initialized"));
    atd_ctx_clear(ctx);
    ATD_CHECK_STATUS(atd_assembly_get_param(a, "vehicle.mass_kg", &v), ATD_OK);
    ATD_CHECK(v == mass);
    ATD_CHECK_STATUS(atd_assembly_set_param(a, "vehicle.mass_kg", 1500.0), ATD_OK);
    ATD_CHECK_STATUS(atd_assembly_get_param(a, "vehicle.mass_kg", &v), ATD_OK);
    ATD_CHECK(v == 1500.0);
    size_t mk = 0;
    atd_param_info mi;
    ATD_CHECK_STATUS(atd_assembly_param_index(a, "vehicle.mass_kg", &mk), ATD_OK);
    ATD_CHECK_STATUS(atd_assembly_param_info(a, mk, &mi), ATD_OK);
    ATD_CHECK(mi.tunable == 1);
    ATD_CHECK_STATUS(atd_assembly_param_index(a, "gearbox.final_drive_ratio", &mk), ATD_OK);
    ATD_CHECK_STATUS(atd_assembly_param_info(a, mk, &mi), ATD_OK);
    ATD_CHECK(mi.tunable == 0);

    /* The rig has no engine. */
    atd_scenario *r = load_src(ctx, "scenarios/fig04_rig_open.cfg");
    atd_assembly *ra = r != NULL ? atd_assembly_create(ctx, r) : NULL;
    ATD_CHECK(ra != NULL);
    if (ra != NULL) {
        ATD_CHECK_STATUS(atd_assembly_set_param(ra, "engine.displacement_L", 2.0),
                         ATD_ERR_UNKNOWN_KEY);
        ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "groups: converter, lockup)"));
        atd_ctx_clear(ctx);
    }
    atd_assembly_destroy(ra);
    atd_scenario_destroy(r);
    atd_assembly_destroy(a);
    atd_scenario_destroy(s);
}

/* ---- set, then run: the same as the value in a scenario file --------------------------- */

typedef struct digest {
    uint64_t h;
    long rows;
} digest;

static int digest_row(void *user, double t, const double *y, size_t ny, atd_row_kind kind)
{
    digest *d = user;
    int k = (int)kind;
    const unsigned char *parts[3] = {(const void *)&t, (const void *)&k, (const void *)y};
    size_t sizes[3] = {sizeof t, sizeof k, ny * sizeof *y};
    for (int p = 0; p < 3; p++) {
        for (size_t i = 0; i < sizes[p]; i++) {
            d->h = (d->h ^ parts[p][i]) * 1099511628211ULL;
        }
    }
    d->rows++;
    return 0;
}

static int run_model(atd_ctx *ctx, atd_assembly *a, const atd_scenario *s, digest *d)
{
    const atd_model *m = atd_assembly_model(a);
    double x[64];
    *d = (digest){.h = 14695981039346656037ULL};
    int rc = m->ops->initialize(m->self, s->t_start_s, x);
    if (rc == ATD_OK) {
        rc = atd_simulate(ctx, m, s->t_start_s, s->t_start_s + s->duration_s,
                          s->output_interval_s, x, &s->solver, digest_row, d, NULL);
    }
    if (rc != ATD_OK) {
        fprintf(stderr, "%s\n", atd_ctx_message(ctx));
    }
    return rc;
}

/* The scenario file with the override groups appended, parameter paths made absolute, in
 * the build tree. */
static atd_scenario *load_with_overrides(atd_ctx *ctx, const char *file, const char *groups)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", ATD_SOURCE_DIR, file);
    char *text = atd_test_read_text(path);
    if (text == NULL) {
        return NULL;
    }
    char out[1024];
    snprintf(out, sizeof out, "%s/test_model_params_override.cfg", ATD_BINARY_DIR);
    FILE *f = fopen(out, "w");
    int ok = f != NULL;
    for (const char *p = text; ok && *p != '\0'; p++) {
        if (strncmp(p, "\"../params/", 11) == 0) {
            ok = fprintf(f, "\"%s/params/", ATD_SOURCE_DIR) > 0;
            p += 10;
        } else {
            ok = fputc(*p, f) != EOF;
        }
    }
    ok = ok && fprintf(f, "\n%s\n", groups) > 0;
    ok = f != NULL && fclose(f) == 0 && ok;
    free(text);
    return ok ? load(ctx, out) : NULL;
}

static void test_set_equals_file(atd_ctx *ctx)
{
    /* Values in units with a scale (L, km/h, bar) and without. */
    static const char *const names[] = {"engine.displacement_L", "gearbox.upshift_speeds_kmh[0]",
                                        "lockup.apply_pressure_bar", "vehicle.mass_kg"};
    static const double values[] = {2.2, 17.3, 3.7, 1530.0};
    static const char *const overrides =
        "engine = { displacement_L = 2.2; };\n"
        "gearbox = { upshift_speeds_kmh = [17.3, 30.0, 50.0]; };\n"
        "lockup = { apply_pressure_bar = 3.7; };\n"
        "vehicle = { mass_kg = 1530.0; };";
    const char *file = "scenarios/fig07_accel_lockup.cfg";
    atd_scenario *s = load_src(ctx, file);
    atd_scenario *sf = load_with_overrides(ctx, file, overrides);
    ATD_CHECK(s != NULL && sf != NULL);
    if (s == NULL || sf == NULL) {
        atd_scenario_destroy(s);
        atd_scenario_destroy(sf);
        return;
    }
    s->duration_s = sf->duration_s = 20.0;
    atd_assembly *a = atd_assembly_create(ctx, s);
    atd_assembly *af = atd_assembly_create(ctx, sf);
    atd_assembly *a0 = atd_assembly_create(ctx, s);
    ATD_CHECK(a != NULL && af != NULL && a0 != NULL);
    if (a != NULL && af != NULL && a0 != NULL) {
        int all_set = 1;
        for (size_t i = 0; i < 4; i++) {
            all_set &= atd_assembly_set_param(a, names[i], values[i]) == ATD_OK;
        }
        ATD_CHECK(all_set);
        double v = 0.0;
        ATD_CHECK_STATUS(atd_assembly_get_param(a, "vehicle.mass_kg", &v), ATD_OK);
        ATD_CHECK(v == 1530.0);
        ATD_CHECK_STATUS(atd_assembly_get_param(a, "engine.displacement_L", &v), ATD_OK);
        ATD_CHECK_CLOSE(v, 2.2, 1e-15, 0.0);
        digest d, df, d0;
        ATD_CHECK_STATUS(run_model(ctx, a, s, &d), ATD_OK);
        ATD_CHECK_STATUS(run_model(ctx, af, sf, &df), ATD_OK);
        ATD_CHECK_STATUS(run_model(ctx, a0, s, &d0), ATD_OK);
        printf("set by name: %ld rows %016llx; from the file: %ld rows %016llx; unchanged: "
               "%ld rows %016llx\n",
               d.rows, (unsigned long long)d.h, df.rows, (unsigned long long)df.h, d0.rows,
               (unsigned long long)d0.h);
        ATD_CHECK(d.rows > 100 && d.rows == df.rows && d.h == df.h);
        ATD_CHECK(d0.h != d.h);
    }
    atd_assembly_destroy(a);
    atd_assembly_destroy(af);
    atd_assembly_destroy(a0);
    atd_scenario_destroy(s);
    atd_scenario_destroy(sf);
}

/* Host inputs set before a parameter survive the rebuild the parameter makes. */
static void test_inputs_kept(atd_ctx *ctx)
{
    atd_scenario *s = load_src(ctx, "scenarios/fig11_engine_braking.cfg");
    atd_assembly *a = s != NULL ? atd_assembly_create(ctx, s) : NULL;
    ATD_CHECK(a != NULL);
    if (a == NULL) {
        atd_scenario_destroy(s);
        return;
    }
    const atd_model *m = atd_assembly_model(a);
    const double u[3] = {33.0, 0.0, 1.0};
    ATD_CHECK_STATUS(m->ops->set_inputs(m->self, 0.0, u), ATD_OK);
    ATD_CHECK_STATUS(atd_assembly_set_param(a, "vehicle.mass_kg", 1600.0), ATD_OK);
    double x[64], y[64];
    ATD_CHECK_STATUS(m->ops->initialize(m->self, s->t_start_s, x), ATD_OK);
    ATD_CHECK_STATUS(m->ops->outputs(m->self, s->t_start_s, x, y), ATD_OK);
    int th = atd_var_find(m->output_vars, m->ny, "throttle_deg");
    ATD_CHECK(th >= 0 && y[th] == 33.0);
    atd_assembly_destroy(a);
    atd_scenario_destroy(s);
}

/* ---- a batch sweep by name ------------------------------------------------------------
 *
 * atd_scenario_set_param in a batch variant gives what atd_assembly_set_param gives. */

static int mass_variant(void *user, size_t i, atd_scenario *s)
{
    (void)user;
    /* The variant's own context is not reachable here: the status fails the variant. */
    atd_ctx *local = atd_ctx_create();
    int rc = local != NULL ? atd_scenario_set_param(local, s, "vehicle.mass_kg",
                                                    1200.0 + 300.0 * (double)i)
                           : ATD_ERR_NOMEM;
    atd_ctx_destroy(local);
    return rc;
}

static void test_batch_sweep(atd_ctx *ctx)
{
    atd_scenario *s = load_src(ctx, "scenarios/fig07_accel_no_lockup.cfg");
    ATD_CHECK(s != NULL);
    if (s == NULL) {
        return;
    }
    s->duration_s = 15.0;
    /* Scenario-level: name, range and get. */
    double v = 0.0;
    ATD_CHECK_STATUS(atd_scenario_set_param(ctx, s, "vehicle.mass_kg", 0.0), ATD_ERR_RANGE);
    atd_ctx_clear(ctx);
    ATD_CHECK_STATUS(atd_scenario_set_param(ctx, s, "vehicle.mas_kg", 1.0), ATD_ERR_UNKNOWN_KEY);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "did you mean 'vehicle.mass_kg'"));
    atd_ctx_clear(ctx);
    ATD_CHECK_STATUS(atd_scenario_set_param(ctx, s, "gearbox.upshift_speeds_kmh[1]", 31.0),
                     ATD_OK);
    ATD_CHECK_STATUS(atd_scenario_get_param(ctx, s, "gearbox.upshift_speeds_kmh[1]", &v), ATD_OK);
    ATD_CHECK_CLOSE(v, 31.0, 1e-15, 0.0);

    atd_batch_result res[3];
    ATD_CHECK_STATUS(atd_run_batch(ctx, s, 3, mass_variant, NULL, 0, res), ATD_OK);
    size_t ny = 0;
    const atd_var *vars = atd_scenario_outputs(s->kind, &ny);
    int speed = atd_var_find(vars, ny, "vehicle_speed_m_s");
    ATD_CHECK(speed >= 0);
    for (size_t i = 0; i < 3 && speed >= 0; i++) {
        /* The same variant through the assembly's setter. */
        atd_assembly *a = atd_assembly_create(ctx, s);
        double last[64] = {0};
        ATD_CHECK(a != NULL);
        if (a == NULL) {
            break;
        }
        ATD_CHECK_STATUS(atd_assembly_set_param(a, "vehicle.mass_kg", 1200.0 + 300.0 * (double)i),
                         ATD_OK);
        const atd_model *m = atd_assembly_model(a);
        double x[64];
        ATD_CHECK_STATUS(m->ops->initialize(m->self, s->t_start_s, x), ATD_OK);
        /* As atd_run_scenario runs without a row callback: the outputs once, at the end. */
        double t1 = s->t_start_s + s->duration_s;
        ATD_CHECK_STATUS(atd_simulate(ctx, m, s->t_start_s, t1, s->output_interval_s, x,
                                      &s->solver, NULL, NULL, NULL),
                         ATD_OK);
        ATD_CHECK_STATUS(m->ops->outputs(m->self, t1, x, last), ATD_OK);
        printf("mass %.0f kg: %.9f m/s after %.0f s (batch), %.9f m/s (assembly)\n",
               1200.0 + 300.0 * (double)i, res[i].run.final_row[speed], s->duration_s,
               last[speed]);
        ATD_CHECK(res[i].status == ATD_OK && res[i].run.final_row[speed] == last[speed]);
        ATD_CHECK(i == 0 || res[i].run.final_row[speed] < res[i - 1].run.final_row[speed]);
        atd_assembly_destroy(a);
    }
    atd_scenario_destroy(s);
}

/* ---- a scenario's own keys and values written as text (--set) --------------------------- */

static void test_text_values(atd_ctx *ctx)
{
    atd_scenario *s = load_src(ctx, "scenarios/fig07_accel_lockup.cfg");
    ATD_CHECK(s != NULL);
    if (s == NULL) {
        return;
    }
    double v = -1.0;
    /* The scenario's own keys: a boolean, a real in a converted unit, a solver long. */
    ATD_CHECK_STATUS(atd_scenario_get_param(ctx, s, "driveline.lockup_enabled", &v), ATD_OK);
    ATD_CHECK(v == 1.0);
    ATD_CHECK_STATUS(atd_scenario_set_param_text(ctx, s, "driveline.lockup_enabled", "false"),
                     ATD_OK);
    ATD_CHECK(s->driveline.lockup_enabled == 0);
    ATD_CHECK_STATUS(atd_scenario_set_param_text(ctx, s, "driveline.lockup_enabled", "1"),
                     ATD_ERR_TYPE);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "true or false"));
    atd_ctx_clear(ctx);
    ATD_CHECK(s->driveline.lockup_enabled == 0);
    ATD_CHECK_STATUS(atd_scenario_set_param_text(ctx, s, "solver.max_num_steps", "5000"), ATD_OK);
    ATD_CHECK(s->solver.max_num_steps == 5000);
    ATD_CHECK_STATUS(atd_scenario_set_param_text(ctx, s, "duration_s", "12.5"), ATD_OK);
    ATD_CHECK(s->duration_s == 12.5);
    ATD_CHECK_STATUS(atd_scenario_set_param_text(ctx, s, "duration_s", "0"), ATD_ERR_RANGE);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "duration_s = 0: out of range; allowed (0,"));
    atd_ctx_clear(ctx);
    /* A rig key does not exist in a driveline. */
    ATD_CHECK_STATUS(atd_scenario_set_param_text(ctx, s, "rig.turbine_load_Nm", "-5"),
                     ATD_ERR_UNKNOWN_KEY);
    atd_ctx_clear(ctx);
    /* Components: the file's unit and conversion, integers, non-finite values. */
    ATD_CHECK_STATUS(atd_scenario_set_param_text(ctx, s, "converter.stator_exit_angle_deg", "62"),
                     ATD_OK);
    ATD_CHECK(s->converter.stator_exit_angle_rad == 62.0 * (3.14159265358979323846 / 180.0));
    ATD_CHECK_STATUS(atd_scenario_set_param_text(ctx, s, "gearbox.lockup_min_gear", "2"), ATD_OK);
    ATD_CHECK(s->gearbox.lockup_min_gear == 2);
    ATD_CHECK_STATUS(atd_scenario_set_param_text(ctx, s, "gearbox.lockup_min_gear", "2.5"),
                     ATD_ERR_TYPE);
    atd_ctx_clear(ctx);
    ATD_CHECK_STATUS(atd_scenario_set_param_text(ctx, s, "vehicle.mass_kg", "inf"),
                     ATD_ERR_NONFINITE);
    atd_ctx_clear(ctx);
    ATD_CHECK_STATUS(atd_scenario_set_param_text(ctx, s, "vehicle.mass_kg", "12abc"),
                     ATD_ERR_TYPE);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "vehicle.mass_kg = 12abc: expected a number"));
    atd_ctx_clear(ctx);
    /* Names. */
    ATD_CHECK_STATUS(atd_scenario_set_param_text(ctx, s, "driveline.start", "rolling"),
                     ATD_ERR_RANGE);
    ATD_CHECK(atd_test_contains(atd_ctx_message(ctx), "\"idle_drive\", \"rolling_neutral\""));
    atd_ctx_clear(ctx);
    ATD_CHECK_STATUS(atd_scenario_set_param_text(ctx, s, "name", "variant_7"), ATD_OK);
    ATD_CHECK(strcmp(s->name, "variant_7") == 0);
    ATD_CHECK_STATUS(atd_scenario_set_param_text(ctx, s, "name", "a/b"), ATD_ERR_RANGE);
    atd_ctx_clear(ctx);
    ATD_CHECK_STATUS(atd_scenario_validate(ctx, s), ATD_OK);
    atd_scenario_destroy(s);

    atd_scenario *r = load_src(ctx, "scenarios/fig04_rig_lockup.cfg");
    ATD_CHECK(r != NULL);
    if (r != NULL) {
        ATD_CHECK_STATUS(atd_scenario_set_param_text(ctx, r, "rig.lockup.speed_ratio", "0.8"),
                         ATD_OK);
        ATD_CHECK(r->rig.lockup_speed_ratio == 0.8);
        ATD_CHECK_STATUS(atd_scenario_set_param_text(ctx, r, "rig.turbine_brake", "false"),
                         ATD_OK);
        ATD_CHECK(r->rig.turbine_brake == 0);
        ATD_CHECK_STATUS(atd_scenario_set_param_text(ctx, r, "rig.lockup.trigger", "never"),
                         ATD_OK);
        ATD_CHECK(r->rig.lockup_trigger == ATD_LOCKUP_NEVER);
        ATD_CHECK_STATUS(atd_scenario_set_param_text(ctx, r, "driveline.lockup_enabled", "true"),
                         ATD_ERR_UNKNOWN_KEY);
        atd_ctx_clear(ctx);
        atd_scenario_destroy(r);
    }
}

/* Every name of the tunable list is a parameter of a driveline with a driver (a misspelt
 * name would make a parameter silently fixed), marked tunable; the ratios are not. */
static void test_tunable_names(atd_ctx *ctx)
{
    atd_scenario *s = atd_scenario_create(ctx, ATD_SCENARIO_DRIVELINE);
    atd_cycle *c = atd_cycle_create(ctx, "ramp", 3, 0);
    ATD_CHECK(s != NULL && c != NULL);
    atd_assembly *a = NULL;
    if (s != NULL && c != NULL) {
        static const double t[] = {0.0, 10.0, 20.0}, v[] = {0.0, 10.0, 0.0};
        memcpy(c->t_s, t, sizeof t);
        memcpy(c->v_m_s, v, sizeof v);
        ATD_CHECK_STATUS(atd_cycle_apply(ctx, c, s), ATD_OK);
        a = atd_assembly_create(ctx, s);
    }
    ATD_CHECK(a != NULL);
    size_t n = 0, index = 0;
    const char *const *names = atd_assembly_tunable_names(&n);
    ATD_CHECK(n > 40);
    for (size_t i = 0; a != NULL && i < n; i++) {
        char name[128];
        snprintf(name, sizeof name, "%s", names[i]);
        int rc = atd_assembly_param_index(a, name, &index);
        if (rc != ATD_OK) { /* an array: its first element */
            snprintf(name, sizeof name, "%s[0]", names[i]);
            rc = atd_assembly_param_index(a, name, &index);
        }
        atd_param_info info;
        int ok = rc == ATD_OK && atd_assembly_param_info(a, index, &info) == ATD_OK &&
                 info.tunable;
        if (!ok) {
            fprintf(stderr, "tunable name %s: not a tunable parameter\n", names[i]);
        }
        ATD_CHECK(ok);
    }
    atd_param_info info;
    if (a != NULL && atd_assembly_param_index(a, "gearbox.ratios[0]", &index) == ATD_OK &&
        atd_assembly_param_info(a, index, &info) == ATD_OK) {
        ATD_CHECK(!info.tunable);
    } else {
        ATD_CHECK(0);
    }
    atd_assembly_destroy(a);
    atd_cycle_destroy(c);
    atd_scenario_destroy(s);
}

int main(void)
{
    atd_ctx *ctx = atd_ctx_create();
    static const char *const rig_names[] = {"converter.pump_exit_angle_deg", "lockup.faces"};
    static const char *const dl_names[] = {"engine.displacement_L", "gearbox.ratios[3]",
                                           "vehicle.mass_kg", "gearbox.lockup_min_gear"};
    test_enumeration(ctx, "scenarios/fig04_rig_open.cfg", 20, rig_names, 2);
    test_enumeration(ctx, "scenarios/fig11_engine_braking.cfg", 60, dl_names, 4);
    test_errors(ctx);
    test_set_equals_file(ctx);
    test_inputs_kept(ctx);
    test_batch_sweep(ctx);
    test_text_values(ctx);
    test_tunable_names(ctx);
    atd_ctx_destroy(ctx);
    ATD_TEST_END();
}
