/* Parameters of an assembly by name and by index (atdrive/assembly.h): the entries of the
 * parameter tables of its components, read from and written to the assembly's scenario.
 *
 * The enumeration walks the groups of the assembly's kind, each table's entries and each
 * array's elements, so an index maps to (group, descriptor, element) by the same walk. A set
 * writes the values (file units times the descriptor's scale, as the file reader does) into a
 * copy of the scenario, checks each against its table's range, and builds the assembly anew
 * from the copy with the checks of atd_assembly_create; only when all of that succeeds does
 * the new build replace the old one. */
#include <ctype.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/status.h"
#include "core/names.h"
#include "core/params_internal.h"
#include "model/assembly_internal.h"
#include "model/scenario_internal.h"

/* The component groups of an assembly, in enumeration order: the scenario description's
 * registry (model/scenario_internal.h), so that a new component is settable by name as soon
 * as it is registered. */
typedef atd_component param_group;

static int has_group(atd_scenario_kind kind, const param_group *g)
{
    return g->in_rig || kind == ATD_SCENARIO_DRIVELINE;
}

/* One scalar parameter: its group's name, where the group's struct lies in atd_scenario,
 * its descriptor and element (0 for a scalar). */
typedef struct param_ref {
    const char *group;
    size_t base;
    const atd_param_desc *desc;
    size_t element;
} param_ref;

/* Scalars a descriptor contributes in scenario s: 1, or an array's length. */
static size_t desc_scalars(const atd_scenario *s, const param_group *g, const atd_param_desc *d)
{
    if (d->kind != ATD_PARAM_REAL_ARRAY) {
        return 1;
    }
    int n;
    memcpy(&n, (const unsigned char *)s + g->offset + d->count_offset, sizeof n);
    return n > 0 ? (size_t)n : 0;
}

/* The parameter at index of a scenario s (0 when there is none). */
static int scenario_ref_at(const atd_scenario *s, size_t index, param_ref *ref)
{
    size_t k = 0;
    size_t n_groups = 0;
    const param_group *groups = atd_components(&n_groups);
    for (size_t gi = 0; gi < n_groups; gi++) {
        const param_group *g = &groups[gi];
        if (!has_group(s->kind, g)) {
            continue;
        }
        const atd_param_table *t = g->table();
        for (size_t i = 0; i < t->count; i++) {
            size_t n = desc_scalars(s, g, &t->entries[i]);
            if (index < k + n) {
                *ref = (param_ref){t->group, g->offset, &t->entries[i], index - k};
                return 1;
            }
            k += n;
        }
    }
    return 0;
}

static size_t scenario_param_count(const atd_scenario *s)
{
    size_t k = 0;
    size_t n_groups = 0;
    const param_group *groups = atd_components(&n_groups);
    for (size_t gi = 0; gi < n_groups; gi++) {
        const param_group *g = &groups[gi];
        if (!has_group(s->kind, g)) {
            continue;
        }
        const atd_param_table *t = g->table();
        for (size_t i = 0; i < t->count; i++) {
            k += desc_scalars(s, g, &t->entries[i]);
        }
    }
    return k;
}

/* The assembly's parameters are its scenario copy's (the rig's copy keeps the kind). */
static int ref_at(const atd_assembly *a, size_t index, param_ref *ref)
{
    return scenario_ref_at(a->scenario, index, ref);
}

size_t atd_assembly_param_count(const atd_assembly *a)
{
    return scenario_param_count(a->scenario);
}

static void ref_name(const param_ref *r, char *buf, size_t len)
{
    if (r->desc->kind == ATD_PARAM_REAL_ARRAY) {
        snprintf(buf, len, "%s.%s[%zu]", r->group, r->desc->key, r->element);
    } else {
        snprintf(buf, len, "%s%s%s", r->group, r->group[0] != '\0' ? "." : "", r->desc->key);
    }
}

static const char *kind_name(atd_scenario_kind kind)
{
    return kind == ATD_SCENARIO_RIG ? "rig" : "driveline";
}

static int bad_index(const atd_assembly *a, const char *fn, size_t index)
{
    return atd_ctx_error(a->model.ctx, ATD_ERR_RANGE,
                         "%s: parameter index %zu; the %s has %zu parameters (0 to %zu)", fn,
                         index, kind_name(a->kind), atd_assembly_param_count(a),
                         atd_assembly_param_count(a) - 1);
}

/* The tunable parameters (atdrive/assembly.h): those whose change between two instants of a
 * run leaves the state (x and the modes) valid and sizes nothing. They are what a
 * calibration changes in service: the ECU's thresholds and gains, the shift and lock-up
 * schedule, the lock-up clutch's friction, pressure and ramp, the driver's gains, the
 * vehicle's payload and road load, the loss coefficients. Fixed, with the reason:
 * - what relates the states: the gear ratios, final drive and reverse ratio (the gear's
 *   constraint w_t = G w_w holds the speeds), the tyre radius (the wheel speed and the
 *   vehicle speed), the converter's geometry and design constants (its flow equation);
 * - the inertias (the pump's, turbine's, stator's, fluid's, crank's, wheel's): hardware, and
 *   the kinetic energy of the audit is defined with them;
 * - what sizes the state or decides which states exist: the oil-pump line pressure, the
 *   converter's fluid data, the cylinders (the engine's maps), the lock-up's faces, radius
 *   and piston (hardware);
 * - the engine's air-path and combustion constants and the ambient (their states, the
 *   manifold pressure and fuel film, start from them);
 * - the scenario's own keys (start options, solver settings), which are not parameters.
 * An array entry covers all its elements. The vehicle's mass is the exception among the
 * inertias: a payload that changes; the kinetic energy of the audit then jumps by
 * (m' - m) v^2 / 2, which energy_residual_J shows (docs/fmu.md). */
static const char *const tunable_params[] = {
    "converter.shock_loss_coeff",
    "converter.friction_loss_coeff",
    "lockup.friction_coeff",
    "lockup.apply_pressure_bar",
    "lockup.ramp_time_s",
    "lockup.static_factor",
    "lockup.engage_delay_s",
    "engine.efficiency_scale",
    "engine.fmep_f0_bar",
    "engine.fmep_f1_bar_per_krpm",
    "engine.fmep_f2_bar_per_krpm2",
    "engine.idle_speed_rpm",
    "engine.isc_kp_per_rpm",
    "engine.isc_ki_per_rpm_s",
    "engine.isc_antiwindup_time_s",
    "engine.dashpot_valve",
    "engine.closed_throttle_deg",
    "engine.closed_throttle_hysteresis_deg",
    "engine.fuel_cut_on_rpm",
    "engine.fuel_cut_off_rpm",
    "engine.rev_limit_rpm",
    "engine.rev_resume_rpm",
    "gearbox.efficiencies",
    "gearbox.upshift_speeds_kmh",
    "gearbox.downshift_speeds_kmh",
    "gearbox.upshift_min_engine_speed_rpm",
    "gearbox.min_time_in_gear_s",
    "gearbox.lockup_min_gear",
    "gearbox.kickdown_throttle_deg",
    "gearbox.kickdown_max_engine_speed_rpm",
    "gearbox.lockup_release_on_tipout",
    "gearbox.lockup_tipout_throttle_deg",
    "gearbox.lockup_tipin_throttle_deg",
    "gearbox.limit_downshift_max_engine_speed_rpm",
    "gearbox.reverse_efficiency",
    "vehicle.mass_kg",
    "vehicle.rolling_resistance_coeff",
    "vehicle.drag_coeff",
    "vehicle.frontal_area_m2",
    "vehicle.air_density_kg_m3",
    "driver.preview_s",
    "driver.smoothing_s",
    "driver.mass_factor",
    "driver.kp_N_s_m",
    "driver.ki_N_m",
    "driver.antiwindup_time_s",
    "driver.full_throttle_force_N",
    "driver.full_brake_torque_Nm",
    "driver.dead_band_N",
    "driver.stop_speed_kmh",
    "driver.stop_brake_Nm",
};

const char *const *atd_assembly_tunable_names(size_t *n)
{
    *n = sizeof tunable_params / sizeof tunable_params[0];
    return tunable_params;
}

static int ref_tunable(const param_ref *r)
{
    size_t gl = strlen(r->group);
    for (size_t i = 0; i < sizeof tunable_params / sizeof tunable_params[0]; i++) {
        const char *n = tunable_params[i];
        if (strncmp(n, r->group, gl) == 0 && n[gl] == '.' && strcmp(n + gl + 1, r->desc->key) == 0) {
            return 1;
        }
    }
    return 0;
}

int atd_assembly_param_info(const atd_assembly *a, size_t index, atd_param_info *info)
{
    param_ref r;
    if (!ref_at(a, index, &r)) {
        return bad_index(a, "atd_assembly_param_info", index);
    }
    const atd_param_desc *d = r.desc;
    memset(info, 0, sizeof *info);
    ref_name(&r, info->name, sizeof info->name);
    info->unit = d->unit;
    info->description = d->description;
    info->kind = d->kind == ATD_PARAM_REAL_ARRAY ? ATD_PARAM_REAL : d->kind;
    info->min = d->min;
    info->max = d->max;
    info->min_open = d->min_open;
    info->max_open = d->max_open;
    info->scale = d->scale;
    info->tunable = ref_tunable(&r);
    return ATD_OK;
}

/* ---- names ------------------------------------------------------------------------------ */

/* The parameter name the caller most likely meant, into buf ("" when none is near): one
 * that lacks only its unit suffix ("engine.displacement" for "engine.displacement_m3")
 * first, else the nearest by edit distance when it is a plausible typo. */
static void suggest(const atd_scenario *s, const char *name, char *buf, size_t len)
{
    size_t n = scenario_param_count(s), nlen = strlen(name);
    size_t best_d = SIZE_MAX;
    int prefix = 0;
    buf[0] = '\0';
    for (size_t i = 0; i < n; i++) {
        param_ref r;
        char cand[96];
        if (!scenario_ref_at(s, i, &r)) {
            break;
        }
        ref_name(&r, cand, sizeof cand);
        if (strncmp(cand, name, nlen) == 0 && (cand[nlen] == '_' || cand[nlen] == '[')) {
            if (!prefix || strlen(cand) < strlen(buf)) {
                snprintf(buf, len, "%s", cand);
            }
            prefix = 1;
            continue;
        }
        size_t d = atd_edit_distance(name, cand);
        size_t limit = strlen(cand) / 3 > 2 ? strlen(cand) / 3 : 2;
        if (!prefix && d <= limit && d < best_d) {
            best_d = d;
            snprintf(buf, len, "%s", cand);
        }
    }
}

/* The parameter called name in scenario s into *ref; a message with the nearest name on ctx
 * when there is none. */
static int scenario_ref_named(atd_ctx *ctx, const atd_scenario *s, const char *name,
                              size_t *index, param_ref *ref)
{
    if (name == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "no parameter name");
    }
    size_t n = scenario_param_count(s);
    for (size_t i = 0; i < n; i++) {
        param_ref r;
        char cand[96];
        if (scenario_ref_at(s, i, &r)) {
            ref_name(&r, cand, sizeof cand);
            if (strcmp(cand, name) == 0) {
                *index = i;
                *ref = r;
                return ATD_OK;
            }
        }
    }
    const char *what = kind_name(s->kind);
    char hint[96];
    suggest(s, name, hint, sizeof hint);
    if (hint[0] != '\0') {
        return atd_ctx_error(ctx, ATD_ERR_UNKNOWN_KEY,
                             "unknown parameter '%s' of the %s; did you mean '%s'?", name, what,
                             hint);
    }
    char list[128] = "";
    size_t n_groups = 0, used = 0;
    const param_group *groups = atd_components(&n_groups);
    for (size_t gi = 0; gi < n_groups; gi++) {
        if (has_group(s->kind, &groups[gi]) && used < sizeof list) {
            int w = snprintf(list + used, sizeof list - used, "%s%s", used ? ", " : "",
                             groups[gi].group);
            used += w > 0 ? (size_t)w : 0;
        }
    }
    return atd_ctx_error(ctx, ATD_ERR_UNKNOWN_KEY,
                         "unknown parameter '%s' of the %s: parameters are named group.key as "
                         "in the files (groups: %s), an array element group.key[k]",
                         name, what, list);
}

int atd_assembly_param_index(const atd_assembly *a, const char *name, size_t *index)
{
    param_ref r;
    return scenario_ref_named(a->model.ctx, a->scenario, name, index, &r);
}

/* ---- values ----------------------------------------------------------------------------- */

/* Where the value of r is stored in an atd_scenario: the byte offset. */
static size_t ref_offset(const param_ref *r)
{
    size_t at = r->base + r->desc->offset;
    if (r->desc->kind == ATD_PARAM_REAL_ARRAY) {
        at += r->element * sizeof(double);
    }
    return at;
}

/* The value of r in scenario s, in its unit. */
static double get_value(const param_ref *r, const atd_scenario *s)
{
    const unsigned char *p = (const unsigned char *)s + ref_offset(r);
    if (r->desc->kind == ATD_PARAM_INT || r->desc->kind == ATD_PARAM_BOOL) {
        int iv;
        memcpy(&iv, p, sizeof iv);
        return (double)iv;
    }
    if (r->desc->kind == ATD_PARAM_LONG) {
        long lv;
        memcpy(&lv, p, sizeof lv);
        return (double)lv;
    }
    double v;
    memcpy(&v, p, sizeof v);
    return v / r->desc->scale;
}

int atd_assembly_get_param_at(const atd_assembly *a, size_t index, double *value)
{
    param_ref r;
    if (!ref_at(a, index, &r)) {
        return bad_index(a, "atd_assembly_get_param_at", index);
    }
    *value = get_value(&r, a->scenario);
    return ATD_OK;
}

int atd_assembly_get_param(const atd_assembly *a, const char *name, double *value)
{
    size_t index;
    int rc = atd_assembly_param_index(a, name, &index);
    return rc == ATD_OK ? atd_assembly_get_param_at(a, index, value) : rc;
}

/* Writes value (unit of r) into s after the table's checks. */
static int put_value(atd_ctx *ctx, const param_ref *r, double value, atd_scenario *s)
{
    const atd_param_desc *d = r->desc;
    const char *group = r->group;
    char where[64] = "";
    if (d->kind == ATD_PARAM_REAL_ARRAY) {
        snprintf(where, sizeof where, "element %zu of ", r->element);
    }
    int rc = atd_param_check_value(ctx, group, d, value, where);
    if (rc != ATD_OK) {
        return rc;
    }
    unsigned char *p = (unsigned char *)s + ref_offset(r);
    if (d->kind == ATD_PARAM_INT || d->kind == ATD_PARAM_BOOL || d->kind == ATD_PARAM_LONG) {
        if (value != floor(value)) {
            return atd_ctx_error(ctx, ATD_ERR_TYPE, "%s%s%s = %.9g: expected %s", group,
                                 group[0] != '\0' ? "." : "", d->key, value,
                                 d->kind == ATD_PARAM_BOOL ? "0 or 1" : "an integer");
        }
        if (d->kind == ATD_PARAM_LONG) {
            long lv = (long)value;
            memcpy(p, &lv, sizeof lv);
        } else {
            int iv = (int)value;
            memcpy(p, &iv, sizeof iv);
        }
    } else {
        double v = value * d->scale; /* as the file reader converts */
        memcpy(p, &v, sizeof v);
    }
    return ATD_OK;
}

/* The n values at refs into a copy of the scenario, then the assembly built anew from it. */
static int set_refs(atd_assembly *a, size_t n, const param_ref *refs, const double *values)
{
    atd_ctx *ctx = a->model.ctx;
    int running = a->host->initialized;
    for (size_t i = 0; i < n && running; i++) {
        if (!ref_tunable(&refs[i])) {
            char name[96];
            ref_name(&refs[i], name, sizeof name);
            return atd_ctx_error(ctx, ATD_ERR_INVALID,
                                 "cannot set %s: it is fixed once the model is initialized "
                                 "(only the tunable parameters can change during a run); set "
                                 "it before initialize, or create a new assembly", name);
        }
    }
    atd_scenario *s = malloc(sizeof *s);
    if (s == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory");
    }
    /* A shallow copy: the profiles stay the current build's until the new one copies them. */
    memcpy(s, a->scenario, sizeof *s);
    int rc = ATD_OK;
    for (size_t i = 0; i < n && rc == ATD_OK; i++) {
        rc = put_value(ctx, &refs[i], values[i], s);
    }
    atd_assembly next;
    memset(&next, 0, sizeof next);
    /* Checked as atd_assembly_create checks a scenario: the scenario rules, then the build. */
    if (rc == ATD_OK) {
        rc = atd_scenario_validate(ctx, s);
    }
    if (rc == ATD_OK) {
        rc = atd_assembly_build(ctx, s, &next);
    }
    free(s);
    if (rc != ATD_OK) {
        return rc;
    }
    if (running) {
        /* the discrete state carried into the new build (atd_assembly_state_save) */
        size_t len = atd_assembly_state_size(a);
        unsigned char *st = malloc(len);
        rc = st == NULL ? atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory")
                        : atd_assembly_state_save(a, st, len);
        if (rc == ATD_OK) {
            rc = atd_assembly_state_restore(&next, st, len);
        }
        free(st);
        if (rc != ATD_OK) {
            next.destroy(next.impl);
            return rc;
        }
    }
    *next.host = *a->host;
    a->destroy(a->impl);
    *a = next;
    return ATD_OK;
}

int atd_assembly_set_param_at(atd_assembly *a, size_t index, double value)
{
    param_ref r;
    if (!ref_at(a, index, &r)) {
        return bad_index(a, "atd_assembly_set_param_at", index);
    }
    return set_refs(a, 1, &r, &value);
}

int atd_assembly_set_param(atd_assembly *a, const char *name, double value)
{
    return atd_assembly_set_params(a, 1, &name, &value);
}

int atd_assembly_set_params(atd_assembly *a, size_t n, const char *const *names,
                            const double *values)
{
    if (n == 0) {
        return ATD_OK;
    }
    if (names == NULL || values == NULL) {
        return atd_ctx_error(a->model.ctx, ATD_ERR_INVALID,
                             "atd_assembly_set_params: no names or values");
    }
    param_ref *refs = malloc(n * sizeof *refs);
    if (refs == NULL) {
        return atd_ctx_error(a->model.ctx, ATD_ERR_NOMEM, "out of memory");
    }
    int rc = ATD_OK;
    for (size_t i = 0; i < n && rc == ATD_OK; i++) {
        size_t index;
        rc = scenario_ref_named(a->model.ctx, a->scenario, names[i], &index, &refs[i]);
    }
    if (rc == ATD_OK) {
        rc = set_refs(a, n, refs, values);
    }
    free(refs);
    return rc;
}

/* ---- the same on a scenario ------------------------------------------------------------ */

/* A scenario has, besides its components' parameters, its own scalar keys (the tables of
 * src/model/scenario.c and the solver's): top level ("duration_s"), "solver.rtol", the rig's
 * or the driveline's ("driveline.lockup_enabled", "rig.lockup.speed_ratio"). They are
 * settable on a scenario, not on an assembly (whose enumeration is that of its components, an
 * FMU's value references). */
typedef struct own_section {
    const atd_param_table *(*table)(void);
    size_t base;
    int kind; /* -1: every kind, else the atd_scenario_kind that has it */
} own_section;

static const own_section own_sections[] = {
    {atd_scenario_top_table, 0, -1},
    {atd_scenario_solver_table, offsetof(atd_scenario, solver), -1},
    {atd_scenario_rig_table, offsetof(atd_scenario, rig), ATD_SCENARIO_RIG},
    {atd_scenario_rig_lockup_table, offsetof(atd_scenario, rig), ATD_SCENARIO_RIG},
    {atd_scenario_driveline_table, offsetof(atd_scenario, driveline), ATD_SCENARIO_DRIVELINE},
};

/* The scenario's own key called name into *ref; 0 when it has none of that name. */
static int own_ref_named(const atd_scenario *s, const char *name, param_ref *ref)
{
    for (size_t k = 0; k < sizeof own_sections / sizeof own_sections[0]; k++) {
        const own_section *o = &own_sections[k];
        if (o->kind >= 0 && o->kind != (int)s->kind) {
            continue;
        }
        const atd_param_table *t = o->table();
        size_t glen = strlen(t->group);
        const char *key = name;
        if (glen > 0) {
            if (strncmp(name, t->group, glen) != 0 || name[glen] != '.') {
                continue;
            }
            key = name + glen + 1;
        }
        const atd_param_desc *d = atd_param_find(t, key);
        if (d != NULL && d->kind != ATD_PARAM_REAL_ARRAY) {
            *ref = (param_ref){t->group, o->base, d, 0};
            return 1;
        }
    }
    return 0;
}

/* Any parameter of s called name: a component's, else one of the scenario's own keys. */
static int scenario_any_named(atd_ctx *ctx, const atd_scenario *s, const char *name,
                              param_ref *ref)
{
    if (s == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "no scenario");
    }
    if (name != NULL && own_ref_named(s, name, ref)) {
        return ATD_OK;
    }
    size_t index;
    return scenario_ref_named(ctx, s, name, &index, ref);
}

int atd_scenario_get_param(atd_ctx *ctx, const atd_scenario *s, const char *name,
                           double *value)
{
    param_ref r;
    int rc = scenario_any_named(ctx, s, name, &r);
    if (rc == ATD_OK) {
        *value = get_value(&r, s);
    }
    return rc;
}

int atd_scenario_set_param(atd_ctx *ctx, atd_scenario *s, const char *name, double value)
{
    param_ref r;
    int rc = scenario_any_named(ctx, s, name, &r);
    return rc == ATD_OK ? put_value(ctx, &r, value, s) : rc;
}

/* ---- values written as text ------------------------------------------------------------ */

/* The text of value `text` as the files write it, for messages: quoted, cut at 60 bytes. */
static void shown_text(const char *text, char *buf, size_t len)
{
    snprintf(buf, len, "%.60s%s", text, strlen(text) > 60 ? "..." : "");
}

static int set_choice(atd_ctx *ctx, atd_scenario *s, const atd_choice_key *c, const char *text)
{
    char allowed[160] = "";
    size_t used = 0;
    for (size_t i = 0; i < c->n; i++) {
        if (strcmp(text, c->names[i]) == 0) {
            int v = c->values[i];
            memcpy((unsigned char *)s + c->offset, &v, sizeof v);
            return ATD_OK;
        }
        int w = snprintf(allowed + used, sizeof allowed - used, "%s\"%s\"", i ? ", " : "",
                         c->names[i]);
        used += w > 0 && (size_t)w < sizeof allowed - used ? (size_t)w : 0;
    }
    char shown[80];
    shown_text(text, shown, sizeof shown);
    return atd_ctx_error(ctx, ATD_ERR_RANGE, "%s = \"%s\": not an allowed value; allowed values %s",
                         c->path, shown, allowed);
}

int atd_scenario_set_param_text(atd_ctx *ctx, atd_scenario *s, const char *name,
                                const char *text)
{
    if (s == NULL || name == NULL || text == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "atd_scenario_set_param_text: no %s",
                             s == NULL ? "scenario" : name == NULL ? "name" : "value");
    }
    const atd_choice_key *choice = atd_scenario_choice_key(name);
    if (choice != NULL && s->kind == choice->kind) {
        return set_choice(ctx, s, choice, text);
    }
    if (strcmp(name, "name") == 0) {
        if (!atd_scenario_name_valid(text)) {
            char shown[80];
            shown_text(text, shown, sizeof shown);
            return atd_ctx_error(ctx, ATD_ERR_RANGE, "name = \"%s\": not a valid name; allowed %s",
                                 shown, ATD_SCENARIO_NAME_RULE);
        }
        snprintf(s->name, sizeof s->name, "%s", text);
        return ATD_OK;
    }
    param_ref r;
    int rc = scenario_any_named(ctx, s, name, &r);
    if (rc != ATD_OK) {
        return rc;
    }
    const atd_param_desc *d = r.desc;
    char range[128], shown[80];
    shown_text(text, shown, sizeof shown);
    atd_param_range_text(d, range, sizeof range);
    if (d->kind == ATD_PARAM_BOOL) {
        /* As in the files: true or false, not 1 or 0. */
        if (strcmp(text, "true") != 0 && strcmp(text, "false") != 0) {
            return atd_ctx_error(ctx, ATD_ERR_TYPE, "%s = %s: expected a boolean; allowed true or "
                                 "false", name, shown);
        }
        return put_value(ctx, &r, strcmp(text, "true") == 0 ? 1.0 : 0.0, s);
    }
    char *end = NULL;
    double v = strtod(text, &end);
    if (end == text || *end != '\0' || isspace((unsigned char)text[0])) {
        return atd_ctx_error(ctx, ATD_ERR_TYPE, "%s = %s: expected %s; allowed %s", name,
                             shown, d->kind == ATD_PARAM_REAL || d->kind == ATD_PARAM_REAL_ARRAY
                                        ? "a number" : "an integer", range);
    }
    if ((d->kind == ATD_PARAM_INT || d->kind == ATD_PARAM_LONG) && isfinite(v) && v != floor(v)) {
        return atd_ctx_error(ctx, ATD_ERR_TYPE, "%s = %s: expected an integer; allowed %s", name,
                             shown, range);
    }
    return put_value(ctx, &r, v, s);
}
