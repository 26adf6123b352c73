/* atdrive cycle NAME|FILE [--vehicle FILE] [--params FILE] [--out DIR] [--interval S]
 * [--fixed-step H] [--fixed-events located|grid] [--cycles DIR] [--quiet]: drive a cycle with
 * the driver model (docs/model-driver.md) and the paper's car (its shift schedule, lock-up in
 * gears 3 and 4) or the parameter files given; write DIR/<cycle>.csv (the time series),
 * DIR/<cycle>_summary.json and DIR/<cycle>_summary.csv (one row), and print the summary
 * (docs/file-formats.md section 10). Every file is written whole or not at all; a run that
 * fails leaves none of them. */
#define _XOPEN_SOURCE 700 /* realpath, clock_gettime */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "atdrive/assembly.h"
#include "atdrive/backward.h"
#include "atdrive/cycle.h"
#include "atdrive/io.h"
#include "atdrive/scenario.h"
#include "atdrive/status.h"
#include "cli.h"
#include "cli_set.h"
#include "cli_output.h"
#include "cycle_summary.h"
#include "writers/csv.h"
#ifndef ATD_CLI_LIGHT
#include "cycle_figures.h"
#endif
#include "writers/outfile.h"

#ifndef ATD_CYCLE_DIR
#define ATD_CYCLE_DIR "cycles"
#endif
/* The installed cycle folder relative to the folder of the executable this file is built
 * into (bin/atdrive or libexec/atdrive/atdrive-full). */
#ifdef ATD_CLI_LIGHT
#ifdef ATD_CYCLE_DIR_FROM_LIGHT
#define ATD_CYCLE_DIR_FROM_EXE ATD_CYCLE_DIR_FROM_LIGHT
#endif
#elif defined(ATD_CYCLE_DIR_FROM_FULL)
#define ATD_CYCLE_DIR_FROM_EXE ATD_CYCLE_DIR_FROM_FULL
#endif
#ifndef ATD_CYCLE_DIR_FROM_EXE
#define ATD_CYCLE_DIR_FROM_EXE "../share/atdrive/cycles"
#endif

#define MAX_PARAM_FILES 16
#define PATH_LEN 4200

static void cycle_usage(FILE *f)
{
    fprintf(f,
            "usage: atdrive cycle NAME|FILE [--vehicle FILE] [--params FILE] [--out DIR]\n"
            "                     [--interval S] [--fixed-step H] [--fixed-events located|grid]\n"
            "                     [--cycles DIR] [--backward [--step S]] [--figures]\n"
            "                     [--coast-neutral KMH] [--set KEY=VALUE]... [--quiet]\n\n"
            "Drives a cycle with the driver model: NAME is one of the shipped cycles (udds,\n"
            "hwfet, us06, wltc (wltc_3b), nedc; epa: udds and hwfet and their 55/45\n"
            "combination into DIR/epa_combined_summary.json), found in --cycles DIR (default: the installed\n"
            "cycles, else %s), or FILE a cycle file (docs/file-formats.md\n"
            "section 9). Without parameter files the car is the paper's, with its shift\n"
            "schedule and lock-up in gears 3 and 4, and the driver has the defaults of\n"
            "params/driver.cfg. --vehicle FILE and --params FILE (both may\n"
            "be repeated, applied in order) load every parameter group a file holds (vehicle,\n"
            "gearbox, engine, converter, lockup, driver).\n"
            "Writes DIR/<cycle>.csv (every output, a row every --interval S, default 0.1 s,\n"
            "and before and after every event), DIR/<cycle>_summary.json and\n"
            "DIR/<cycle>_summary.csv (default DIR: .) and prints the summary: distance, fuel,\n"
            "L/100 km, mpg, g CO2/km per phase, time in each gear and in lock-up, shifts, the\n"
            "energy audit and how the trace was followed (time outside the EPA band, SAE J2951).\n"
            "--fixed-step H and --fixed-events as for atdrive run.\n"
            "--coast-neutral KMH: coasting in neutral instead of engine braking in gear: the\n"
            "selector goes to N over every interval of the trace that decelerates from KMH\n"
            "km/h or more, and back to D (forward only; docs/studies.md section 2).\n"
            "--backward: the quasi-static backward-facing mode instead (docs/cycle.md): the\n"
            "wheel torque from the trace, gear and lock-up from the same schedules, the\n"
            "converter and the engine at their steady states; no driver. Writes\n"
            "DIR/<cycle>_backward.csv (one row a step), DIR/<cycle>_backward_summary.json and\n"
            "DIR/<cycle>_backward_summary.csv. --step S: steps of at most S s (default 0: the\n"
            "trace's own intervals).\n"
            "--figures: also DIR/<cycle>_speed, _gear, _pedals, _engine_map, _fuel and\n"
            "_losses (.png and .svg) and DIR/<cycle>_report.html, the forward run beside the\n"
            "backward one (run by atdrive-full, with PLplot).\n"
            ATD_CLI_SET_HELP,
            ATD_CYCLE_DIR);
}

static int is_file(const char *p)
{
    struct stat st;
    return stat(p, &st) == 0 && S_ISREG(st.st_mode);
}

static int is_dir(const char *p)
{
    struct stat st;
    return stat(p, &st) == 0 && S_ISDIR(st.st_mode);
}

/* The shipped cycles: the installed folder beside this executable (/proc/self/exe, then
 * ATD_CYCLE_DIR_FROM_EXE) when it exists, else the source tree's the build was made from. */
static void default_cycle_dir(char *out, size_t len)
{
    char exe[PATH_LEN];
    ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    char *slash = n > 0 && (size_t)n < sizeof exe - 1 ? (exe[n] = '\0', strrchr(exe, '/')) : NULL;
    if (slash != NULL) {
        *slash = '\0';
        int w = snprintf(out, len, "%s/%s", exe, ATD_CYCLE_DIR_FROM_EXE);
        if (w > 0 && (size_t)w < len && is_dir(out)) {
            /* Named without the "../" of the relative part, as the user knows the folder. */
            char *real = realpath(out, NULL);
            if (real != NULL && strlen(real) < len) {
                snprintf(out, len, "%s", real);
            }
            free(real);
            return;
        }
    }
    snprintf(out, len, "%s", ATD_CYCLE_DIR);
}

/* The file of a cycle name or path: a path as it is; a name from the cycle folder, as
 * NAME.csv or NAME_kmh.txt (wltc stands for wltc_3b). */
static int resolve_cycle(const char *arg, const char *dir, char *path, size_t len)
{
    if (strchr(arg, '/') != NULL || is_file(arg)) {
        snprintf(path, len, "%s", arg);
        return 0;
    }
    const char *name = strcmp(arg, "wltc") == 0 ? "wltc_3b" : arg;
    static const char *const suffixes[] = {".csv", "_kmh.txt", ".txt"};
    for (size_t i = 0; i < sizeof suffixes / sizeof suffixes[0]; i++) {
        snprintf(path, len, "%s/%s%s", dir, name, suffixes[i]);
        if (is_file(path)) {
            return 0;
        }
    }
    atd_cli_line(stderr, "atdrive cycle: no cycle '%s': not a file, and not in %s as %s.csv or "
                 "%s_kmh.txt (shipped: udds, hwfet, us06, wltc, nedc)", arg, dir, name, name);
    return -1;
}

/* The time series, streamed to its CSV as the run goes. */
typedef struct series {
    atd_csv *csv;
    void *figs; /* the rows kept for the figures (cycle_figures.h), or NULL */
    int failed;
} series;

static int on_row(void *user, double t, const double *y, size_t ny, atd_row_kind kind)
{
    series *s = user;
    (void)t;
    (void)ny;
    (void)kind;
    if (atd_csv_row(s->csv, y) != ATD_OK) {
        s->failed = 1;
        return -1;
    }
#ifndef ATD_CLI_LIGHT
    if (s->figs != NULL && cycle_figs_row(s->figs, t, y, ny, kind) != 0) {
        s->failed = 1;
        return -1;
    }
#endif
    return 0;
}

/* The shared part of the forward summary. */
static cycle_summary forward_summary(const atd_cycle *cy, const atd_cycle_result *r)
{
    return (cycle_summary){.cycle = cy->name, .n_spans = r->n_spans, .span = r->span,
                           .n_gears = r->n_gears, .time_in_gear_s = r->time_in_gear_s,
                           .time_locked_s = r->time_locked_s,
                           .time_slipping_s = r->time_slipping_s,
                           .time_fuel_cut_s = r->time_fuel_cut_s, .shifts = r->shifts,
                           .lockups = r->lockups, .fuel_density_kg_L = r->fuel_density_kg_L};
}

/* The energy audit as named values: the engine's work, the terms, the residual (named
 * `residual` in the JSON group, `energy_residual_J` in the CSV row). Returns the count. */
static size_t audit_values(const atd_cycle_result *r, const char *residual_name,
                           summary_value *v)
{
    size_t n = 0;
    v[n++] = (summary_value){"engine_work_J", r->run.audit.input_J};
    for (size_t i = 0; i < r->run.audit.n_terms; i++) {
        v[n++] = (summary_value){r->run.audit.terms[i].name, r->run.audit.terms[i].value_J};
    }
    v[n++] = (summary_value){residual_name, r->run.audit.residual_J};
    return n;
}

/* The summary as JSON into f. */
static void write_json(FILE *f, const atd_cycle *cy, const atd_scenario *sc,
                       const atd_cycle_result *r)
{
    cycle_summary s = forward_summary(cy, r);
    const summary_value head[] = {{"duration_s", sc->duration_s}};
    summary_json_open(f, &s, head, 1, NULL, 0);
    summary_value audit[ATD_AUDIT_MAX_TERMS + 2];
    summary_json_group(f, "energy_audit_J", audit, audit_values(r, "residual_J", audit), 0);
    fprintf(f, "  \"solver\": {\"steps\": %ld, \"state_events\": %ld, \"time_events\": %ld, "
               "\"rows\": %zu, \"wall_s\": %.6g}\n}\n",
            r->run.stats.steps, r->run.stats.state_events, r->run.stats.time_events, r->rows,
            r->run.wall_s);
}

/* The summary as a CSV header and one row into f: the whole cycle's values, then each
 * phase's prefixed by its name, then gears, lock-up, fuel cut, shifts and the audit. */
static void write_summary_csv(FILE *f, const atd_cycle *cy, const atd_cycle_result *r)
{
    cycle_summary s = forward_summary(cy, r);
    summary_value audit[ATD_AUDIT_MAX_TERMS + 2];
    summary_csv(f, &s, audit, audit_values(r, "energy_residual_J", audit));
}

static void print_summary(const atd_cycle *cy, const atd_scenario *sc,
                          const atd_cycle_result *r)
{
    atd_cli_line(stdout, "cycle %s: %g s simulated in %.1f ms (%ld steps, %ld state events, "
                 "%zu rows)", cy->name, sc->duration_s, r->run.wall_s * 1e3, r->run.stats.steps,
                 r->run.stats.state_events, r->rows);
    printf("  fuel: density %.4g kg/L, carbon fraction %.4g (CO2 %.4g kg/L)\n",
           r->fuel_density_kg_L, ATD_CYCLE_CARBON_FRACTION,
           r->fuel_density_kg_L * ATD_CYCLE_CARBON_FRACTION * ATD_CYCLE_CO2_PER_C);
    printf("  %-12s %9s %9s %8s %9s %7s %7s %8s %9s %8s %7s %7s %7s\n", "span", "km", "fuel g",
           "L", "L/100km", "mpg", "km/L", "gCO2/km", "outside s", "RMS km/h", "ER %", "DR %",
           "IWR %");
    for (size_t k = 0; k < r->n_spans; k++) {
        const atd_cycle_span *sp = &r->span[k];
        const atd_trace_quality *q = &sp->quality;
        atd_cli_line(stdout, "  %-12s %9.3f %9.1f %8.3f %9.3f %7.2f %7.2f %8.1f %9.1f %8.3f "
                     "%7.2f %7.2f %7.2f", sp->name, sp->distance_m / 1000.0, sp->fuel_kg * 1e3,
                     sp->fuel_L, sp->l_per_100km, sp->mpg_us, sp->km_per_L, sp->co2_g_km,
                     q->time_outside_s, 3.6 * q->rmsse_m_s, q->er_pct, q->dr_pct, q->iwr_pct);
    }
    const atd_trace_quality *q = &r->span[0].quality;
    printf("  SAE J2951: ER %.2f %%, DR %.2f %%, EER %.2f %%, ASCR %.2f %%, IWR %.2f %%, "
           "RMSSE %.3f km/h; EPA band: %.1f s outside (worst %.2f km/h beyond)\n",
           q->er_pct, q->dr_pct, q->eer_pct, q->ascr_pct, q->iwr_pct, 3.6 * q->rmsse_m_s,
           q->time_outside_s, 3.6 * q->max_outside_m_s);
    printf("  time in gear: N: %.1f s", r->time_in_gear_s[0]);
    for (int g = 1; g <= r->n_gears; g++) {
        printf(", %d: %.1f s", g, r->time_in_gear_s[g]);
    }
    printf("; lock-up locked %.1f s, slipping %.1f s; %ld shifts, %ld lock-ups; fuel cut "
           "%.1f s\n", r->time_locked_s, r->time_slipping_s, r->shifts, r->lockups,
           r->time_fuel_cut_s);
    printf("  energy audit: engine work %.6g J", r->run.audit.input_J);
    for (size_t i = 0; i < r->run.audit.n_terms; i++) {
        printf(", %s %.6g", r->run.audit.terms[i].name, r->run.audit.terms[i].value_J);
    }
    printf("; residual %.3g J\n", r->run.audit.residual_J);
}

/* Writes one summary file through the atomic writer. */
static int write_summary_file(atd_ctx *ctx, const char *path, int json, const atd_cycle *cy,
                              const atd_scenario *sc, const atd_cycle_result *r)
{
    atd_outfile o;
    int rc = atd_out_open(ctx, &o, path);
    if (rc != ATD_OK) {
        return rc;
    }
    if (json) {
        write_json(o.f, cy, sc, r);
    } else {
        write_summary_csv(o.f, cy, r);
    }
    if (ferror(o.f)) {
        atd_out_discard(&o);
        return atd_ctx_error(ctx, ATD_ERR_IO, "cannot write '%s'", path);
    }
    return atd_out_commit(ctx, &o);
}

typedef struct cycle_args {
    const char *cycle, *outdir, *cycles_dir, *fixed_events;
    const char *param_files[MAX_PARAM_FILES];
    int n_param_files, quiet, backward, figures;
    atd_cli_sets sets;
    double interval_s, fixed_step_s, step_s;
    double coast_kmh; /* --coast-neutral; < 0: off */
} cycle_args;

/* 0, or the exit status of a bad usage or --help (-1 - status). */
static int parse_args(int argc, char **argv, cycle_args *a)
{
    *a = (cycle_args){.outdir = ".", .cycles_dir = NULL, .interval_s = 0.1, .coast_kmh = -1.0};
    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i];
        const char *val = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0) {
            cycle_usage(stdout);
            return ATD_EXIT_OK;
        }
        int took = atd_cli_sets_take(&a->sets, "atdrive cycle", argc, argv, &i);
        if (took != 0) {
            if (took < 0) {
                return ATD_EXIT_USAGE;
            }
            continue;
        }
        int takes = strcmp(arg, "--vehicle") == 0 || strcmp(arg, "--params") == 0 ||
                    strcmp(arg, "--out") == 0 || strcmp(arg, "--cycles") == 0 ||
                    strcmp(arg, "--interval") == 0 || strcmp(arg, "--fixed-step") == 0 ||
                    strcmp(arg, "--fixed-events") == 0 || strcmp(arg, "--step") == 0 ||
                    strcmp(arg, "--coast-neutral") == 0;
        if (takes && val == NULL) {
            atd_cli_line(stderr, "atdrive cycle: %s needs a value", arg);
            return ATD_EXIT_USAGE;
        }
        if (strcmp(arg, "--vehicle") == 0 || strcmp(arg, "--params") == 0) {
            if (a->n_param_files == MAX_PARAM_FILES) {
                atd_cli_line(stderr, "atdrive cycle: more than %d parameter files",
                             MAX_PARAM_FILES);
                return ATD_EXIT_USAGE;
            }
            a->param_files[a->n_param_files++] = val;
            i++;
        } else if (strcmp(arg, "--out") == 0) {
            a->outdir = argv[++i];
        } else if (strcmp(arg, "--cycles") == 0) {
            a->cycles_dir = argv[++i];
        } else if (strcmp(arg, "--interval") == 0) {
            if (atd_cli_number("--interval", argv[++i], 1e-4, 100.0, &a->interval_s) != 0) {
                return ATD_EXIT_USAGE;
            }
        } else if (strcmp(arg, "--fixed-step") == 0) {
            if (atd_cli_number("--fixed-step", argv[++i], 1e-9, 10.0, &a->fixed_step_s) != 0) {
                return ATD_EXIT_USAGE;
            }
        } else if (strcmp(arg, "--fixed-events") == 0) {
            a->fixed_events = argv[++i];
            if (strcmp(a->fixed_events, "located") != 0 && strcmp(a->fixed_events, "grid") != 0) {
                atd_cli_line(stderr, "atdrive cycle: --fixed-events '%s': allowed located or "
                             "grid", a->fixed_events);
                return ATD_EXIT_USAGE;
            }
        } else if (strcmp(arg, "--coast-neutral") == 0) {
            if (atd_cli_number("--coast-neutral", argv[++i], 0.0, 360.0, &a->coast_kmh) != 0) {
                return ATD_EXIT_USAGE;
            }
        } else if (strcmp(arg, "--quiet") == 0) {
            a->quiet = 1;
        } else if (strcmp(arg, "--figures") == 0) {
            a->figures = 1;
        } else if (strcmp(arg, "--backward") == 0) {
            a->backward = 1;
        } else if (strcmp(arg, "--step") == 0) {
            if (atd_cli_number("--step", argv[++i], 0.0, ATD_CYCLE_MAX_GAP_S, &a->step_s) !=
                0) {
                return ATD_EXIT_USAGE;
            }
        } else if (arg[0] != '-' && a->cycle == NULL) {
            a->cycle = arg;
        } else {
            atd_cli_line(stderr, "atdrive cycle: unexpected argument '%s'", arg);
            cycle_usage(stderr);
            return ATD_EXIT_USAGE;
        }
    }
    if (a->cycle == NULL) {
        fprintf(stderr, "atdrive cycle: missing cycle NAME or FILE\n");
        cycle_usage(stderr);
        return ATD_EXIT_USAGE;
    }
    if (a->figures && a->backward) {
        fprintf(stderr, "atdrive cycle: --figures draws the forward run with the backward run "
                        "beside it: leave out --backward\n");
        return ATD_EXIT_USAGE;
    }
    if (a->coast_kmh >= 0.0 && a->backward) {
        fprintf(stderr, "atdrive cycle: --coast-neutral is for the forward run, not "
                        "--backward (the backward mode has no neutral: its gear comes from the "
                        "shift schedule)\n");
        return ATD_EXIT_USAGE;
    }
    if (a->step_s > 0.0 && !a->backward) {
        fprintf(stderr, "atdrive cycle: --step needs --backward\n");
        return ATD_EXIT_USAGE;
    }
    if (a->backward && a->fixed_step_s > 0.0) {
        fprintf(stderr, "atdrive cycle: --fixed-step is for the forward run, not --backward\n");
        return ATD_EXIT_USAGE;
    }
    if (a->fixed_events != NULL && a->fixed_step_s == 0.0) {
        fprintf(stderr, "atdrive cycle: --fixed-events needs --fixed-step H\n");
        return ATD_EXIT_USAGE;
    }
    return -1;
}

/* The scenario: the paper's car (the defaults), the parameter files, the cycle. */
static atd_scenario *build_scenario(atd_ctx *ctx, const cycle_args *a, const atd_cycle *cy,
                                    int *reported)
{
    atd_scenario *sc = atd_scenario_create(ctx, ATD_SCENARIO_DRIVELINE);
    if (sc == NULL) {
        return NULL;
    }
    int rc = ATD_OK;
    for (int k = 0; k < a->n_param_files && rc == ATD_OK; k++) {
        rc = atd_params_load_all(ctx, a->param_files[k], sc);
    }
    if (rc == ATD_OK) {
        rc = atd_cycle_apply(ctx, cy, sc);
    }
    if (rc == ATD_OK) {
        snprintf(sc->name, sizeof sc->name, "%s", cy->name);
        sc->output_interval_s = a->interval_s;
        if (a->fixed_step_s > 0.0) {
            sc->solver.method = ATD_SOLVER_FIXED_STEP;
            sc->solver.fixed.step_s = a->fixed_step_s;
        }
        sc->solver.fixed.events = a->fixed_events != NULL && strcmp(a->fixed_events, "grid") == 0
                                      ? ATD_FIXED_EVENTS_GRID
                                      : ATD_FIXED_EVENTS_LOCATED;
        sc->solver.cancel = &atd_cli_interrupted;
        rc = atd_scenario_validate(ctx, sc);
    }
    if (rc == ATD_OK && atd_cli_sets_apply(ctx, "atdrive cycle", &a->sets, NULL, sc) != ATD_OK) {
        *reported = 1;
        rc = ATD_ERR_INVALID;
    }
    /* The coasting selector from the car as --set left it. */
    if (rc == ATD_OK && a->coast_kmh >= 0.0) {
        rc = atd_cycle_coast_selector(ctx, cy, sc, a->coast_kmh / 3.6, &sc->driveline.selector);
        if (rc == ATD_OK) {
            rc = atd_scenario_validate(ctx, sc);
        }
    }
    if (rc != ATD_OK) {
        atd_scenario_destroy(sc);
        return NULL;
    }
    return sc;
}

/* ---- the backward mode ------------------------------------------------------------------ */

/* The backward mode's energies as named values (atd_backward_energy); the accessories and
 * the oil pump only when they are not zero (as the forward audit's terms). Returns the
 * count, at most N_BW_ENERGY. */
#define N_BW_ENERGY 13
static size_t bw_energy_values(const atd_backward_energy *e, summary_value *v)
{
    const summary_value vals[] = {
        {"wheel_J", e->wheel_J},         {"kinetic_J", e->kinetic_J},
        {"rolling_J", e->rolling_J},     {"aero_J", e->aero_J},
        {"potential_J", e->potential_J}, {"engine_J", e->engine_J},
        {"gearbox_loss_J", e->gearbox_J}, {"converter_loss_J", e->converter_J},
        {"brake_J", e->brake_J},         {"shaft_kinetic_J", e->shaft_kinetic_J}};
    size_t n = sizeof vals / sizeof vals[0];
    memcpy(v, vals, sizeof vals);
    if (e->accessory_J != 0.0) {
        v[n++] = (summary_value){"accessory_work_J", e->accessory_J};
    }
    if (e->oil_pump_J != 0.0) {
        v[n++] = (summary_value){"oil_pump_loss_J", e->oil_pump_J};
    }
    v[n++] = (summary_value){"residual_J", e->residual_J};
    return n;
}

static cycle_summary bw_summary(const atd_cycle *cy, const atd_backward_result *r)
{
    return (cycle_summary){.cycle = cy->name, .mode = "backward", .n_spans = r->n_spans,
                           .span = r->span, .n_gears = r->n_gears,
                           .time_in_gear_s = r->time_in_gear_s,
                           .time_locked_s = r->time_locked_s,
                           .time_slipping_s = r->time_slipping_s,
                           .time_fuel_cut_s = r->time_fuel_cut_s, .shifts = r->shifts,
                           .lockups = r->lockups, .fuel_density_kg_L = r->fuel_density_kg_L};
}

static void bw_write_json(FILE *f, const atd_cycle *cy, const atd_backward_result *r,
                          double step_s, double wall_s)
{
    cycle_summary s = bw_summary(cy, r);
    const summary_value head[] = {{"step_s", step_s}};
    const summary_value extra[] = {{"time_full_load_s", r->time_full_load_s}};
    summary_json_open(f, &s, head, 1, extra, 1);
    summary_value e[N_BW_ENERGY];
    summary_json_group(f, "energy_J", e, bw_energy_values(&r->energy, e), 0);
    fprintf(f, "  \"steps\": %zu,\n  \"wall_s\": %.6g\n}\n", r->steps, wall_s);
}

/* The CSV row: the shared columns, time_full_load_s, the energies. */
static void bw_write_summary_csv(FILE *f, const atd_cycle *cy, const atd_backward_result *r)
{
    cycle_summary s = bw_summary(cy, r);
    summary_value extra[1 + N_BW_ENERGY];
    extra[0] = (summary_value){"time_full_load_s", r->time_full_load_s};
    summary_csv(f, &s, extra, 1 + bw_energy_values(&r->energy, extra + 1));
}

static int bw_row(void *user, const atd_backward_row *w)
{
    FILE *f = user;
    fprintf(f, "%.10g,%.10g,%.10g,%.10g,%d,%d,%d,%.10g,%.10g,%.10g,%.10g,%.10g\n", w->t0_s,
            w->t1_s, w->speed_m_s, w->wheel_torque_Nm, w->gear, w->lockup, w->fuel_cut,
            w->engine_speed_rad_s, w->engine_torque_Nm, w->fuel_rate_kg_s, w->fuel_kg,
            w->brake_J);
    return ferror(f) ? -1 : 0;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void bw_print(const atd_cycle *cy, const atd_backward_result *r, double map_s,
                     double run_s)
{
    atd_cli_line(stdout, "cycle %s backward: %zu steps in %.3f ms (the steady maps in %.1f ms)",
                 cy->name, r->steps, run_s * 1e3, map_s * 1e3);
    printf("  %-12s %9s %9s %8s %9s %7s %7s %8s\n", "span", "km", "fuel g", "L", "L/100km",
           "mpg", "km/L", "gCO2/km");
    for (size_t k = 0; k < r->n_spans; k++) {
        const atd_cycle_span *sp = &r->span[k];
        atd_cli_line(stdout, "  %-12s %9.3f %9.1f %8.3f %9.3f %7.2f %7.2f %8.1f", sp->name,
                     sp->distance_m / 1000.0, sp->fuel_kg * 1e3, sp->fuel_L, sp->l_per_100km,
                     sp->mpg_us, sp->km_per_L, sp->co2_g_km);
    }
    printf("  time in gear: N: %.1f s", r->time_in_gear_s[0]);
    for (int g = 1; g <= r->n_gears; g++) {
        printf(", %d: %.1f s", g, r->time_in_gear_s[g]);
    }
    printf("; lock-up locked %.1f s, slipping %.1f s; %ld shifts, %ld lock-ups; fuel cut "
           "%.1f s; beyond full load %.1f s\n", r->time_locked_s, r->time_slipping_s,
           r->shifts, r->lockups, r->time_fuel_cut_s, r->time_full_load_s);
    const atd_backward_energy *e = &r->energy;
    printf("  energy: engine %.6g J, wheels %.6g J (kinetic %.6g, rolling %.6g, aero %.6g, "
           "potential %.6g), gearbox %.6g, converter %.6g, brake %.6g, shafts %.6g, residual "
           "%.3g\n",
           e->engine_J, e->wheel_J, e->kinetic_J, e->rolling_J, e->aero_J, e->potential_J,
           e->gearbox_J, e->converter_J, e->brake_J, e->shaft_kinetic_J, e->residual_J);
    printf("  (trace-following measures: zero, the backward mode follows the trace by "
           "construction)\n");
}

/* The backward run of cycle cy with scenario sc: its three files, written whole or not at
 * all. The exit status. */
static int run_backward(atd_ctx *ctx, const cycle_args *a, const atd_cycle *cy,
                        const atd_scenario *sc, const char *path, atd_cycle_span *whole)
{
    char csv_path[PATH_LEN], json_path[PATH_LEN], row_path[PATH_LEN];
    snprintf(csv_path, sizeof csv_path, "%s/%s_backward.csv", a->outdir, cy->name);
    snprintf(json_path, sizeof json_path, "%s/%s_backward_summary.json", a->outdir, cy->name);
    snprintf(row_path, sizeof row_path, "%s/%s_backward_summary.csv", a->outdir, cy->name);
    double t0 = now_s();
    atd_backward_map *map = atd_backward_map_create(ctx, sc);
    double t1 = now_s();
    atd_backward_result *res = calloc(1, sizeof *res);
    int rc = map == NULL ? atd_ctx_status(ctx)
             : res == NULL ? atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory")
                           : ATD_OK;
    double run_s = 0.0;
    if (rc == ATD_OK) {
        /* Timed alone, without the file. */
        rc = atd_backward_run(ctx, map, cy, sc, a->step_s, NULL, NULL, res);
        run_s = now_s() - t1;
    }
    if (rc == ATD_OK && atd_cli_mkdirs(a->outdir) != 0) {
        rc = ATD_ERR_IO;
    }
    atd_outfile ser = {0}, js = {0}, row = {0};
    int open_series = 0, open_js = 0, open_row = 0;
    if (rc == ATD_OK) {
        rc = atd_out_open(ctx, &ser, csv_path);
        open_series = rc == ATD_OK;
    }
    if (rc == ATD_OK) {
        fprintf(ser.f, "t0_s,t1_s,speed_m_s,wheel_torque_Nm,gear,lockup_state,fuel_cut,"
                          "engine_speed_rad_s,engine_torque_Nm,fuel_rate_kg_s,fuel_used_kg,"
                          "brake_J\n");
        rc = atd_backward_run(ctx, map, cy, sc, a->step_s, bw_row, ser.f, res);
        if (rc == ATD_OK && ferror(ser.f)) {
            rc = atd_ctx_error(ctx, ATD_ERR_IO, "cannot write '%s'", csv_path);
        }
    }
    if (rc == ATD_OK) {
        rc = atd_out_open(ctx, &js, json_path);
        open_js = rc == ATD_OK;
    }
    if (rc == ATD_OK) {
        bw_write_json(js.f, cy, res, a->step_s, run_s);
        rc = ferror(js.f) ? atd_ctx_error(ctx, ATD_ERR_IO, "cannot write '%s'", json_path)
                          : ATD_OK;
    }
    if (rc == ATD_OK) {
        rc = atd_out_open(ctx, &row, row_path);
        open_row = rc == ATD_OK;
    }
    if (rc == ATD_OK) {
        bw_write_summary_csv(row.f, cy, res);
        rc = ferror(row.f) ? atd_ctx_error(ctx, ATD_ERR_IO, "cannot write '%s'", row_path)
                           : ATD_OK;
    }
    /* All three written: commit them in turn. */
    if (rc == ATD_OK) {
        open_series = 0;
        rc = atd_out_commit(ctx, &ser);
    }
    if (rc == ATD_OK) {
        open_js = 0;
        rc = atd_out_commit(ctx, &js);
    }
    if (rc == ATD_OK) {
        open_row = 0;
        rc = atd_out_commit(ctx, &row);
    }
    if (open_series) {
        atd_out_discard(&ser);
    }
    if (open_js) {
        atd_out_discard(&js);
    }
    if (open_row) {
        atd_out_discard(&row);
    }
    int status = ATD_EXIT_OK;
    if (rc != ATD_OK) {
        if (!open_js && !open_row && res != NULL && res->n_spans > 0) {
            /* A commit that failed after an earlier one: none of the three is left. */
            (void)unlink(csv_path);
            (void)unlink(json_path);
        }
        atd_cli_report(ctx);
        atd_cli_line(stderr, "atdrive: no output written for cycle %s", cy->name);
        status = ATD_EXIT_FAIL;
    } else {
        if (!a->quiet) {
            bw_print(cy, res, t1 - t0, run_s);
        }
        atd_cli_line(stdout, "  read %s; wrote %s (%zu rows), %s, %s", path, csv_path,
                     res->steps, json_path, row_path);
        *whole = res->span[0];
    }
    free(res);
    atd_backward_map_destroy(map);
    return status;
}

/* Runs one cycle (a name or a file) with the arguments a; the whole cycle's results into
 * *whole. The exit status. */
static int run_one(const cycle_args *a, const char *cycle, atd_cycle_span *whole)
{
    char path[PATH_LEN];
    if (resolve_cycle(cycle, a->cycles_dir, path, sizeof path) != 0) {
        return ATD_EXIT_FAIL;
    }
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        return ATD_EXIT_FAIL;
    }
    atd_cycle *cy = atd_cycle_load(ctx, path);
    int reported = 0;
    atd_scenario *sc = cy != NULL ? build_scenario(ctx, a, cy, &reported) : NULL;
    if (sc == NULL) {
        if (!reported) {
            atd_cli_report(ctx);
        }
        atd_cycle_destroy(cy);
        atd_ctx_destroy(ctx);
        return ATD_EXIT_FAIL;
    }
    if (a->backward) {
        int st = run_backward(ctx, a, cy, sc, path, whole);
        atd_scenario_destroy(sc);
        atd_cycle_destroy(cy);
        atd_ctx_destroy(ctx);
        return st;
    }
    char csv_path[PATH_LEN], json_path[PATH_LEN], row_path[PATH_LEN];
    snprintf(csv_path, sizeof csv_path, "%s/%s.csv", a->outdir, cy->name);
    snprintf(json_path, sizeof json_path, "%s/%s_summary.json", a->outdir, cy->name);
    snprintf(row_path, sizeof row_path, "%s/%s_summary.csv", a->outdir, cy->name);
    size_t ny = 0;
    const atd_var *vars = atd_scenario_outputs_of(sc, &ny);
    series se = {0};
    int status = -1;
    atd_cycle_result *res = calloc(1, sizeof *res);
    int rc = res != NULL ? ATD_OK : atd_ctx_error(ctx, ATD_ERR_NOMEM, "out of memory");
    if (rc == ATD_OK && atd_cli_mkdirs(a->outdir) != 0) {
        rc = ATD_ERR_IO;
    }
    if (rc == ATD_OK) {
        se.csv = atd_csv_open(ctx, csv_path, vars, ny);
        rc = se.csv != NULL ? ATD_OK : atd_ctx_status(ctx);
    }
#ifndef ATD_CLI_LIGHT
    cycle_figs *figs = NULL;
    if (rc == ATD_OK && a->figures) {
        figs = cycle_figs_create(ctx, sc);
        se.figs = figs;
        rc = figs != NULL ? ATD_OK : atd_ctx_status(ctx);
    }
#else
    if (rc == ATD_OK && a->figures) {
        rc = atd_ctx_error(ctx, ATD_ERR_INVALID, "--figures needs atdrive-full");
    }
#endif
    if (rc == ATD_OK) {
        atd_cli_install_signal_handlers();
        rc = atd_cycle_run(ctx, cy, sc, on_row, &se, res);
        if (rc == ATD_ERR_INTERRUPTED || atd_cli_interrupted) {
            status = atd_cli_signal_status();
        }
    }
    if (rc == ATD_OK) {
        rc = write_summary_file(ctx, json_path, 1, cy, sc, res);
    }
    if (rc == ATD_OK) {
        rc = write_summary_file(ctx, row_path, 0, cy, sc, res);
    }
    if (rc == ATD_OK) {
        rc = atd_csv_commit(se.csv);
        se.csv = NULL;
    }
    int n_figs = 0;
#ifndef ATD_CLI_LIGHT
    if (rc == ATD_OK && figs != NULL) {
        /* After the data, which the report links; a failure takes the data back too. */
        const char *slash = strrchr(csv_path, '/');
        rc = cycle_figs_write(figs, a->outdir, cy, sc, res, slash != NULL ? slash + 1 : csv_path,
                              &n_figs);
        if (rc != ATD_OK) {
            (void)unlink(csv_path);
        }
    }
    cycle_figs_destroy(figs);
#endif
    if (rc != ATD_OK) {
        atd_csv_abort(se.csv);
        if (res != NULL && res->n_spans > 0) {
            (void)unlink(json_path);
            (void)unlink(row_path);
        }
        if (status < 0) {
            atd_cli_report(ctx);
            atd_cli_line(stderr, "atdrive: no output written for cycle %s", cy->name);
            status = ATD_EXIT_FAIL;
        }
    } else {
        if (!a->quiet) {
            print_summary(cy, sc, res);
        }
        atd_cli_line(stdout, "  read %s; wrote %s (%zu rows), %s, %s", path, csv_path,
                     res->rows, json_path, row_path);
        if (n_figs > 0) {
            atd_cli_line(stdout, "  wrote %d figure files and %s/%s_report.html", n_figs - 1,
                         a->outdir, cy->name);
        }
        *whole = res->span[0];
        status = ATD_EXIT_OK;
    }
    free(res);
    atd_scenario_destroy(sc);
    atd_cycle_destroy(cy);
    atd_ctx_destroy(ctx);
    return status;
}

/* The EPA combination of city (UDDS) and highway (HWFET) fuel economy: 55 % and 45 % of the
 * distance, so the fuel per distance is the weighted mean (and the mpg the weighted harmonic
 * mean). FTP-75 is UDDS followed by its first 505 s again after a 10 min soak, weighted 0.43
 * (bags 1 and 2, cold start) and 0.57 (bags 3 and 2, hot start); with the hot engine of this
 * model bag 3 is bag 1, and FTP-75 per distance is UDDS. */
static int run_epa(const cycle_args *a)
{
    atd_cycle_span city = {0}, hwy = {0};
    int status = run_one(a, "udds", &city);
    if (status == ATD_EXIT_OK) {
        status = run_one(a, "hwfet", &hwy);
    }
    if (status != ATD_EXIT_OK) {
        return status;
    }
    double l100 = 0.55 * city.l_per_100km + 0.45 * hwy.l_per_100km;
    double co2 = 0.55 * city.co2_g_km + 0.45 * hwy.co2_g_km;
    /* 100 km per L/100 km in km/L; 235.215 = 100 km/L in mi/US gal. */
    double mpg = 100.0 / l100 / 1.609344 * 3.785411784;
    char path[PATH_LEN];
    snprintf(path, sizeof path, "%s/epa_combined%s_summary.json", a->outdir,
             a->backward ? "_backward" : "");
    const summary_value keys[] = {
        {"ftp75_hot_l_per_100km", city.l_per_100km}, {"udds_l_per_100km", city.l_per_100km},
        {"hwfet_l_per_100km", hwy.l_per_100km},      {"combined_l_per_100km", l100},
        {"combined_mpg_us", mpg},                    {"combined_km_per_L", 100.0 / l100},
        {"combined_co2_g_km", co2},                  {"city_share", 0.55}};
    char *text = NULL;
    size_t n = 0;
    FILE *mem = open_memstream(&text, &n);
    if (mem != NULL) {
        fputs("{\n", mem);
        for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++) {
            fprintf(mem, "%s  \"%s\": ", i ? ",\n" : "", keys[i].name);
            summary_json_number(mem, keys[i].value);
        }
        fputs("\n}\n", mem);
    }
    int written = mem != NULL && !ferror(mem);
    if (mem != NULL && fclose(mem) != 0) {
        written = 0;
    }
    atd_ctx *ctx = atd_ctx_create();
    int rc = ctx != NULL && written ? atd_out_write(ctx, path, text, n) : ATD_ERR_NOMEM;
    free(text);
    if (rc != ATD_OK) {
        atd_cli_report(ctx);
        atd_ctx_destroy(ctx);
        return ATD_EXIT_FAIL;
    }
    atd_ctx_destroy(ctx);
    atd_cli_line(stdout, "EPA combined%s (55 %% UDDS, 45 %% HWFET by distance): %.3f L/100 km, "
                 "%.2f mpg, %.2f km/L, %.1f g CO2/km; FTP-75 with a hot engine (bag 3 = bag 1) "
                 "= UDDS: %.3f L/100 km", a->backward ? ", backward" : "", l100, mpg, 100.0 / l100,
                 co2, city.l_per_100km);
    atd_cli_line(stdout, "  wrote %s", path);
    return ATD_EXIT_OK;
}

int atd_cmd_cycle(int argc, char **argv)
{
    cycle_args a;
    int status = parse_args(argc, argv, &a);
    if (status >= 0) {
        return status;
    }
    char dir[PATH_LEN / 2];
    if (a.cycles_dir == NULL) {
        default_cycle_dir(dir, sizeof dir);
        a.cycles_dir = dir;
    }
    if (strcmp(a.cycle, "epa") == 0) {
        return run_epa(&a);
    }
    atd_cycle_span whole;
    return run_one(&a, a.cycle, &whole);
}
