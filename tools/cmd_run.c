/* atdrive run FILE [--out DIR] [--format csv|mat]: run a scenario, write DIR/<scenario>.csv
 * (or .mat), print a summary (final state, mode events, solver counters, energy audit). The
 * output is written to a temporary file and renamed only when the run completed. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/assembly.h"
#include "atdrive/scenario.h"
#include "atdrive/status.h"
#include "cli.h"
#include "io/csv.h"
#include "io/report.h"

/* Discrete-state columns whose changes make the event log. */
static const char *const mode_columns[] = {"stator_held", "flow_mode", "lockup_state",
                                           "turbine_held", "gear", "selector", "fuel_cut"};
#define N_MODE_COLUMNS (sizeof mode_columns / sizeof mode_columns[0])
#define MAX_LOGGED_EVENTS 40

typedef struct run_state {
    atd_csv *csv;
    atd_table *table; /* rows kept for a .mat file, which is written after the run */
    const atd_var *vars;
    size_t ny;
    int mode_index[N_MODE_COLUMNS];
    double pre[N_MODE_COLUMNS];
    long logged, changes;
    int quiet;
} run_state;

static int on_row(void *user, double t, const double *y, size_t ny, atd_row_kind kind)
{
    run_state *s = user;
    (void)ny;
    if (kind == ATD_ROW_PRE_EVENT) {
        for (size_t k = 0; k < N_MODE_COLUMNS; k++) {
            s->pre[k] = s->mode_index[k] >= 0 ? y[s->mode_index[k]] : 0.0;
        }
    } else if (kind == ATD_ROW_POST_EVENT) {
        for (size_t k = 0; k < N_MODE_COLUMNS; k++) {
            if (s->mode_index[k] < 0 || y[s->mode_index[k]] == s->pre[k]) {
                continue;
            }
            s->changes++;
            if (!s->quiet && s->logged < MAX_LOGGED_EVENTS) {
                printf("  event t = %10.6f s  %-13s %g -> %g\n", t, mode_columns[k], s->pre[k],
                       y[s->mode_index[k]]);
                s->logged++;
            }
        }
    }
    if (s->table != NULL) {
        return atd_table_append(s->table, t, y, ny, kind);
    }
    return s->csv ? atd_csv_row(s->csv, y) : 0;
}

static void run_usage(FILE *f)
{
    fprintf(f, "usage: atdrive run FILE [--out DIR] [--format csv|mat] [--fixed-step H]\n"
               "                         [--fixed-events located|grid] [--quiet]\n\n"
               "Runs the scenario FILE and writes DIR/<scenario name>.csv (default DIR: .):\n"
               "one row per output interval plus one before and one after every event. Prints\n"
               "the mode events, the final state, solver counters and the energy audit.\n"
               "--format mat writes DIR/<scenario name>.mat instead (MATLAB v5): one struct\n"
               "named after the scenario, one column vector per output, plus event_kind\n"
               "(0 sample, 1 before an event, 2 after it).\n"
               "--fixed-step H integrates with the fixed-step real-time mode (fourth-order\n"
               "Runge-Kutta, step H seconds) instead of CVODE.\n"
               "--fixed-events located (default) locates state events inside the steps; grid\n"
               "handles them at the end of the step that detects them (up to one step late,\n"
               "a bounded cost per step). Only with --fixed-step.\n");
}

static void print_summary(const atd_scenario *sc, const atd_run_result *r, const atd_var *vars,
                          long changes)
{
    printf("scenario %s: %g s simulated in %.3f ms\n", sc->name, sc->duration_s,
           r->wall_s * 1e3);
    printf("  mode changes: %ld; solver: %ld steps, %ld rhs, %ld jacobians, %ld state events, "
           "%ld time events\n",
           changes, r->stats.steps, r->stats.rhs_evals, r->stats.jac_evals,
           r->stats.state_events, r->stats.time_events);
    static const char *const shown[] = {
        "pump_speed_rad_s", "turbine_speed_rad_s", "engine_speed_rpm", "speed_ratio",
        "torque_ratio", "flow_m3_s", "vehicle_speed_kmh", "gear", "fuel_used_kg",
        "lockup_state", "shaft_efficiency"};
    printf("  final:");
    for (size_t i = 0; i < sizeof shown / sizeof shown[0]; i++) {
        int c = atd_var_find(vars, r->ny, shown[i]);
        if (c >= 0 && c < 64) {
            printf(" %s=%.6g", shown[i], r->final_row[c]);
        }
    }
    printf("\n  energy audit: input %.6g J", r->audit.input_J);
    for (size_t i = 0; i < r->audit.n_terms; i++) {
        printf(", %s %.6g", r->audit.terms[i].name, r->audit.terms[i].value_J);
    }
    double rel = r->audit.input_J != 0.0 ? fabs(r->audit.residual_J / r->audit.input_J) : 0.0;
    printf("\n  energy residual %.3g J (%.2e of the input)\n", r->audit.residual_J, rel);
}

static int run_command(int argc, char **argv, int parse_only)
{
    const char *file = NULL, *outdir = ".";
    int quiet = 0, mat = 0;
    double fixed_step_s = 0.0;
    const char *fixed_events = NULL;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--help") == 0) {
            run_usage(stdout);
            return ATD_EXIT_OK;
        } else if (strcmp(argv[i], "--out") == 0 && i + 1 < argc) {
            outdir = argv[++i];
        } else if (strcmp(argv[i], "--format") == 0 && i + 1 < argc) {
            const char *fmt = argv[++i];
            if (strcmp(fmt, "csv") != 0 && strcmp(fmt, "mat") != 0) {
                fprintf(stderr, "atdrive run: --format %s: allowed csv or mat\n", fmt);
                return ATD_EXIT_USAGE;
            }
            mat = strcmp(fmt, "mat") == 0;
        } else if (strcmp(argv[i], "--fixed-step") == 0) {
            if (atd_cli_number("--fixed-step", i + 1 < argc ? argv[++i] : NULL, 1e-9, 10.0,
                               &fixed_step_s) != 0) {
                return ATD_EXIT_USAGE;
            }
        } else if (strcmp(argv[i], "--fixed-events") == 0) {
            fixed_events = i + 1 < argc ? argv[++i] : "";
            if (strcmp(fixed_events, "located") != 0 && strcmp(fixed_events, "grid") != 0) {
                fprintf(stderr, "atdrive run: --fixed-events '%s': allowed located or grid\n",
                        fixed_events);
                return ATD_EXIT_USAGE;
            }
        } else if (strcmp(argv[i], "--quiet") == 0) {
            quiet = 1;
        } else if (argv[i][0] != '-' && file == NULL) {
            file = argv[i];
        } else {
            fprintf(stderr, "atdrive run: unexpected argument '%s'\n", argv[i]);
            run_usage(stderr);
            return ATD_EXIT_USAGE;
        }
    }
    if (file == NULL) {
        fprintf(stderr, "atdrive run: missing scenario FILE\n");
        run_usage(stderr);
        return ATD_EXIT_USAGE;
    }
    if (fixed_events != NULL && fixed_step_s == 0.0) {
        fprintf(stderr, "atdrive run: --fixed-events needs --fixed-step H\n");
        return ATD_EXIT_USAGE;
    }
    if (parse_only) {
        return ATD_CLI_ARGS_OK;
    }
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        return ATD_EXIT_FAIL;
    }
    atd_scenario *sc = atd_scenario_load(ctx, file);
    if (sc == NULL) {
        atd_cli_report(ctx);
        atd_ctx_destroy(ctx);
        return ATD_EXIT_FAIL;
    }
    if (atd_cli_mkdirs(outdir) != 0) {
        atd_scenario_destroy(sc);
        atd_ctx_destroy(ctx);
        return ATD_EXIT_FAIL;
    }
    char path[4200];
    snprintf(path, sizeof path, "%s/%s.%s", outdir, sc->name, mat ? "mat" : "csv");
    run_state st = {0};
    st.vars = atd_scenario_outputs(sc->kind, &st.ny);
    st.quiet = quiet;
    for (size_t k = 0; k < N_MODE_COLUMNS; k++) {
        st.mode_index[k] = atd_var_find(st.vars, st.ny, mode_columns[k]);
    }
    /* The handler comes before the temporary output file, so that an interrupt can only
     * end the run through its cleanup. */
    atd_cli_install_signal_handlers();
    atd_table table;
    int opened;
    if (mat) {
        opened = atd_table_init(&table, ctx, st.vars, st.ny) == ATD_OK;
        st.table = opened ? &table : NULL;
    } else {
        st.csv = atd_csv_open(ctx, path, st.vars, st.ny);
        opened = st.csv != NULL;
    }
    if (!opened) {
        atd_cli_report(ctx);
        atd_scenario_destroy(sc);
        atd_ctx_destroy(ctx);
        return ATD_EXIT_FAIL;
    }
    sc->solver.cancel = &atd_cli_interrupted;
    sc->solver.fixed_step_s = fixed_step_s;
    sc->solver.fixed_events = fixed_events != NULL && strcmp(fixed_events, "grid") == 0
                                  ? ATD_FIXED_EVENTS_GRID
                                  : ATD_FIXED_EVENTS_LOCATED;
    atd_run_result res;
    int rc = atd_run_scenario(ctx, sc, on_row, &st, &res);
    if (mat) {
        if (rc == ATD_OK) {
            rc = atd_table_save_mat(&table, ctx, path, sc->name);
        }
        atd_table_free(&table);
    } else if (rc == ATD_OK) {
        rc = atd_csv_commit(st.csv);
    } else {
        atd_csv_abort(st.csv);
    }
    if (rc != ATD_OK) {
        atd_cli_report(ctx);
        fprintf(stderr, "atdrive: no output written (%s not created)\n", path);
    } else {
        print_summary(sc, &res, st.vars, st.changes);
        printf("  wrote %s\n", path);
    }
    atd_scenario_destroy(sc);
    atd_ctx_destroy(ctx);
    return rc == ATD_OK ? ATD_EXIT_OK : ATD_EXIT_FAIL;
}

int atd_cmd_run(int argc, char **argv)
{
    return run_command(argc, argv, 0);
}

int atd_cmd_run_parse_only(int argc, char **argv)
{
    return run_command(argc, argv, 1);
}
