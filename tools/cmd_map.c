/* atdrive map: the converter's steady-state characteristic, solved from the steady equations
 * with the stator one-way-clutch logic (not by running transients), as CSV on standard output
 * or in a file, or as a MAT file. The columns are those of tools/converter_map.h. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/converter.h"
#include "atdrive/io.h"
#include "atdrive/model.h"
#include "atdrive/scenario.h"
#include "atdrive/status.h"
#include "cli.h"
#include "cli_set.h"
#include "cli_output.h"
#include "converter_export.h"
#include "converter_map.h"
#include "writers/csv.h"
#include "writers/fmtdouble.h"
#include "writers/matfile.h"
#include "writers/outfile.h"
#include "writers/report.h"

static int stdout_error(atd_ctx *ctx)
{
    return atd_ctx_error(ctx, ATD_ERR_IO, "map: cannot write the table to standard output: %s",
                         strerror(errno));
}

static void map_usage(FILE *f)
{
    fprintf(f, "usage: atdrive map [--params FILE] [--pump-speed-rpm N] [--sr-min A] [--sr-max B]\n"
               "                   [--sr-step C] [--out FILE] [--format csv|mat]\n"
               "                   [--export vecto|simscape|modelica|csv|json]\n"
               "                   [--set converter.KEY=VALUE]...\n\n"
               "Steady-state converter characteristic (TR, K, efficiency, speeds, torques, flow,\n"
               "stator) over the speed ratio, from the steady equations with the stator\n"
               "one-way-clutch logic. Defaults: Honda CR-V converter, 2000 rpm, SR 0 to 2 in\n"
               "steps of 0.01, CSV on stdout. --params takes a parameter file with a `converter`\n"
               "group. --format mat writes FILE (--out required) as a MATLAB v5 file holding\n"
               "the struct converter_map, one column vector per column.\n\n"
               "Torques as in `atdrive run`: pump_torque_Nm is the pump shaft's torque into the\n"
               "converter, turbine_torque_Nm the torque delivered to the turbine (both > 0 in\n"
               "forward drive), torque_ratio their quotient. Where a quantity is undefined (TR,\n"
               "K and efficiency in the zero-flow dead band, where no torque is transmitted;\n"
               "the speed of a free stator there) the row is still written, with an empty CSV\n"
               "cell (NaN in the MAT file); no cell is ever inf. At SR = 0 the efficiency is 0.\n"
               "Columns: docs/file-formats.md section 8.\n\n"
               "--export writes the characteristic for another tool instead of the table (to\n"
               "FILE, or standard output): vecto (.vtcc: speed ratio, torque ratio, input\n"
               "torque at 1000 rpm, overrun rows negative; needs --sr-max above 1), simscape\n"
               "(a MATLAB script of the Torque Converter block's two-mode vectors; with\n"
               "--format mat a MAT file with the structs tc_drive and tc_coast), modelica (a\n"
               "CombiTable text file), csv, json. What each format gets where a quantity is\n"
               "undefined, and the documentation each follows: docs/file-formats.md section 8a.\n"
               "--set converter.KEY=VALUE sets a converter parameter over the defaults or the\n"
               "--params file (repeatable), checked as in a file.\n");
}

/* One row on standard output, each number as the CSV file writes it (the shortest text that
 * reads back exactly; an undefined value as an empty cell);
 * ATD_ERR_IO with the reason on ctx when the write fails, so that a table that did not arrive
 * (a full disk, a closed pipe) is not reported as made. */
static int print_row(atd_ctx *ctx, const double *y)
{
    for (size_t i = 0; i < ATD_MAP_NCOLS; i++) {
        char num[ATD_FMT_DOUBLE_MAX + 1];
        num[0] = '\0';
        if (!isnan(y[i])) {
            atd_fmt_double(y[i], num);
        }
        if (printf(i ? ",%s" : "%s", num) < 0) {
            return stdout_error(ctx);
        }
    }
    return putchar('\n') == EOF ? stdout_error(ctx) : ATD_OK;
}

/* The rows kept for a MAT file written as the struct converter_map. Not in the light
 * atdrive (ATD_CLI_LIGHT), which hands `map --format mat` to atdrive-full before the command
 * starts (tools/atdrive.c). */
static int save_mat(atd_ctx *ctx, const atd_table *t, const char *path)
{
#ifdef ATD_CLI_LIGHT
    (void)t;
    (void)path;
    return atd_ctx_error(ctx, ATD_ERR_INVALID, "internal error: MAT files are written by "
                         "atdrive-full, to which atdrive hands such a command before it starts");
#else
    const char *names[ATD_MAP_NCOLS];
    for (size_t c = 0; c < ATD_MAP_NCOLS; c++) {
        names[c] = atd_map_columns[c].name;
    }
    atd_mat *m = atd_mat_open(ctx, path);
    if (m == NULL) {
        return atd_ctx_status(ctx);
    }
    int rc = atd_mat_add_struct(m, "converter_map", ATD_MAP_NCOLS, names, t->col, t->nrows);
    if (rc != ATD_OK) {
        atd_mat_abort(m);
        return rc;
    }
    return atd_mat_commit(m);
#endif
}

/* The Simscape vectors as the MAT file's structs tc_drive and tc_coast (atdrive-full). */
static int save_simscape_mat(atd_ctx *ctx, const atd_export_point *pts, size_t n,
                             const char *path)
{
#ifdef ATD_CLI_LIGHT
    (void)pts;
    (void)n;
    (void)path;
    return atd_ctx_error(ctx, ATD_ERR_INVALID, "internal error: MAT files are written by "
                         "atdrive-full, to which atdrive hands such a command before it starts");
#else
    double *buf = malloc(6 * n * sizeof *buf);
    if (buf == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "map --export simscape: out of memory");
    }
    atd_simscape_vectors v = {buf, buf + n, buf + 2 * n, buf + 3 * n, buf + 4 * n, buf + 5 * n,
                              0, 0};
    int rc = atd_export_simscape_vectors(ctx, pts, n, &v);
    static const char *const fields[3] = {"speed_ratio", "torque_ratio", "capacity_factor"};
    atd_mat *m = NULL;
    if (rc == ATD_OK) {
        m = atd_mat_open(ctx, path);
        rc = m == NULL ? atd_ctx_status(ctx) : ATD_OK;
    }
    if (rc == ATD_OK) {
        double *cols[3] = {v.drive_sr, v.drive_tr, v.drive_kstar};
        rc = atd_mat_add_struct(m, "tc_drive", 3, fields, cols, v.nd);
    }
    if (rc == ATD_OK && v.nc > 0) {
        double *cols[3] = {v.coast_sr, v.coast_tr, v.coast_kstar};
        rc = atd_mat_add_struct(m, "tc_coast", 3, fields, cols, v.nc);
    }
    if (rc == ATD_OK) {
        rc = atd_mat_commit(m);
    } else {
        atd_mat_abort(m);
    }
    free(buf);
    return rc;
#endif
}

/* --export: the characteristic on the map's grid in the format efmt, to out or stdout. */
static int export_map(atd_ctx *ctx, const atd_converter *tc, const char *params, double rpm,
                      double sr_min, double npoints, double sr_step, atd_export_format efmt,
                      int mat, const char *out)
{
    size_t n = (size_t)npoints;
    double *sr = malloc(n * sizeof *sr);
    atd_export_point *pts = malloc(n * sizeof *pts);
    int rc = sr && pts ? ATD_OK : atd_ctx_error(ctx, ATD_ERR_NOMEM, "map: out of memory");
    for (size_t k = 0; k < n && rc == ATD_OK; k++) {
        /* Rounded to 1e-9 (the step is at least 1e-6): 0.3, not 0.30000000000000004, and
         * the grid's 0 and 1 exactly, which the Simscape vectors need. */
        sr[k] = round((sr_min + (double)k * sr_step) * 1e9) / 1e9;
    }
    if (rc == ATD_OK) {
        rc = atd_export_points(ctx, tc, rpm * 3.14159265358979323846 / 30.0, sr, n, pts);
    }
    const char *source = params ? params : "the built-in Honda CR-V set";
    if (rc == ATD_OK && mat) {
        rc = save_simscape_mat(ctx, pts, n, out);
    } else if (rc == ATD_OK && out) {
        atd_outfile o;
        rc = atd_out_open(ctx, &o, out);
        if (rc == ATD_OK) {
            rc = atd_export_write_text(ctx, o.f, efmt, pts, n, source, rpm);
            if (rc == ATD_OK) {
                rc = atd_out_commit(ctx, &o);
            } else {
                atd_out_discard(&o);
            }
        }
    } else if (rc == ATD_OK) {
        rc = atd_export_write_text(ctx, stdout, efmt, pts, n, source, rpm);
        if (rc == ATD_OK && fflush(stdout) != 0) {
            rc = stdout_error(ctx);
        }
    }
    free(sr);
    free(pts);
    return rc;
}

static int map_command(int argc, char **argv, int parse_only)
{
    const char *params = NULL, *out = NULL;
    double rpm = 2000.0, sr_min = 0.0, sr_max = 2.0, sr_step = 0.01;
    int mat = 0, exporting = 0;
    atd_cli_sets sets = {.n = 0};
    atd_export_format efmt = ATD_EXPORT_CSV;
    /* Every option takes a value (--help ends the parsing). */
    for (int i = 1; i < argc; i += 2) {
        const char *a = argv[i];
        const char *val = i + 1 < argc ? argv[i + 1] : NULL;
        int bad = 0;
        if (strcmp(a, "--help") == 0) {
            map_usage(stdout);
            return ATD_EXIT_OK;
        } else if (strcmp(a, "--set") == 0) {
            int j = i;
            if (atd_cli_sets_take(&sets, "atdrive map", argc, argv, &j) < 0) {
                return ATD_EXIT_USAGE;
            }
        } else if (strcmp(a, "--params") == 0 && val) {
            params = val;
        } else if (strcmp(a, "--out") == 0 && val) {
            out = val;
        } else if (strcmp(a, "--format") == 0 && val) {
            if (strcmp(val, "csv") != 0 && strcmp(val, "mat") != 0) {
                atd_cli_line(stderr, "atdrive map: --format %s: allowed csv or mat", val);
                return ATD_EXIT_USAGE;
            }
            mat = strcmp(val, "mat") == 0;
        } else if (strcmp(a, "--export") == 0 && val) {
            if (atd_export_parse(val, &efmt) != 0) {
                atd_cli_line(stderr, "atdrive map: --export %s: allowed vecto, simscape, "
                             "modelica, csv or json", val);
                return ATD_EXIT_USAGE;
            }
            exporting = 1;
        } else if (strcmp(a, "--pump-speed-rpm") == 0) {
            bad = atd_cli_number(a, val, 1.0, 1.0e5, &rpm);
        } else if (strcmp(a, "--sr-min") == 0) {
            bad = atd_cli_number(a, val, -10.0, 100.0, &sr_min);
        } else if (strcmp(a, "--sr-max") == 0) {
            bad = atd_cli_number(a, val, -10.0, 100.0, &sr_max);
        } else if (strcmp(a, "--sr-step") == 0) {
            bad = atd_cli_number(a, val, 1.0e-6, 100.0, &sr_step);
        } else {
            atd_cli_line(stderr, "atdrive map: unknown or incomplete option '%s'", a);
            map_usage(stderr);
            return ATD_EXIT_USAGE;
        }
        if (bad) {
            return ATD_EXIT_USAGE;
        }
    }
    if (mat && out == NULL) {
        fprintf(stderr, "atdrive map: --format mat needs --out FILE (a MAT file does not go to "
                        "standard output)\n");
        return ATD_EXIT_USAGE;
    }
    if (exporting && mat && efmt != ATD_EXPORT_SIMSCAPE) {
        fprintf(stderr, "atdrive map: --format mat with --export: only the simscape export "
                        "has a MAT file\n");
        return ATD_EXIT_USAGE;
    }
    if (!(sr_max >= sr_min)) {
        fprintf(stderr, "atdrive map: --sr-max %g must not be below --sr-min %g\n", sr_max, sr_min);
        return ATD_EXIT_USAGE;
    }
    double npoints = floor((sr_max - sr_min) / sr_step + 1e-9) + 1.0;
    if (npoints > 1.0e7) {
        fprintf(stderr, "atdrive map: %.0f points requested; at most 1e7 allowed (raise --sr-step)\n",
                npoints);
        return ATD_EXIT_USAGE;
    }
    if (exporting && npoints > 1.0e5) {
        fprintf(stderr, "atdrive map: %.0f points requested; an export holds at most 1e5 "
                        "(raise --sr-step)\n", npoints);
        return ATD_EXIT_USAGE;
    }
    if (parse_only) {
        return ATD_CLI_ARGS_OK;
    }
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        return ATD_EXIT_FAIL;
    }
    atd_converter_params p;
    atd_converter tc;
    int rc = atd_cli_converter(ctx, "atdrive map", params, &sets, &p, &tc);
    if (rc != ATD_OK) {
        atd_ctx_destroy(ctx);
        return ATD_EXIT_FAIL;
    }
    if (exporting) {
        rc = export_map(ctx, &tc, params, rpm, sr_min, npoints, sr_step, efmt, mat, out);
        if (rc != ATD_OK) {
            atd_cli_report(ctx);
            if (out) {
                atd_cli_line(stderr, "atdrive: no output written (%s not created)", out);
            }
        }
        atd_ctx_destroy(ctx);
        return rc == ATD_OK ? ATD_EXIT_OK : ATD_EXIT_FAIL;
    }
    atd_csv *csv = NULL;
    atd_table table = {0};
    if (mat) {
        /* Checked before the points are computed: a path that cannot take the file. */
        rc = atd_out_check_target(ctx, out);
        if (rc == ATD_OK) {
            rc = atd_table_init(&table, ctx, atd_map_columns, ATD_MAP_NCOLS);
        }
    } else if (out) {
        csv = atd_csv_open(ctx, out, atd_map_columns, ATD_MAP_NCOLS);
        if (csv == NULL) {
            rc = atd_ctx_status(ctx);
        } else {
            atd_csv_set_nan_text(csv, "");
        }
    } else {
        for (size_t i = 0; i < ATD_MAP_NCOLS && rc == ATD_OK; i++) {
            if (printf(i ? ",%s" : "%s", atd_map_columns[i].name) < 0) {
                rc = stdout_error(ctx);
            }
        }
        if (rc == ATD_OK && putchar('\n') == EOF) {
            rc = stdout_error(ctx);
        }
    }
    /* Up to 1e7 points take seconds: an interrupt must still remove the temporary file. */
    atd_cli_install_signal_handlers();
    double wp = rpm * 3.14159265358979323846 / 30.0;
    for (long k = 0; k < (long)npoints && rc == ATD_OK; k++) {
        double sr = sr_min + (double)k * sr_step;
        if (atd_cli_interrupted) {
            rc = atd_ctx_error(ctx, ATD_ERR_INTERRUPTED, "map: interrupted at speed ratio %.6g",
                               sr);
            break;
        }
        double y[ATD_MAP_NCOLS];
        rc = atd_map_point(&tc, wp, sr, y);
        if (rc != ATD_OK) {
            atd_ctx_error(ctx, rc, "map: no steady state at speed ratio %.6g", sr);
            break;
        }
        if (mat) {
            rc = atd_table_append(&table, 0.0, y, ATD_MAP_NCOLS, ATD_ROW_SAMPLE);
        } else {
            rc = csv ? atd_csv_row(csv, y) : print_row(ctx, y);
        }
    }
    if (mat && rc == ATD_OK) {
        rc = save_mat(ctx, &table, out);
    }
    atd_table_free(&table);
    /* The last rows are still in the buffer: they have arrived only once it is flushed. */
    if (csv == NULL && !mat && rc == ATD_OK && fflush(stdout) != 0) {
        rc = stdout_error(ctx);
    }
    if (csv) {
        if (rc == ATD_OK) {
            rc = atd_csv_commit(csv);
        } else {
            atd_csv_abort(csv);
        }
    }
    if (rc != ATD_OK) {
        atd_cli_report(ctx);
        if (out) {
            atd_cli_line(stderr, "atdrive: no output written (%s not created)", out);
        }
    }
    atd_ctx_destroy(ctx);
    if (rc == ATD_ERR_INTERRUPTED) {
        return atd_cli_signal_status();
    }
    return rc == ATD_OK ? ATD_EXIT_OK : ATD_EXIT_FAIL;
}

int atd_cmd_map(int argc, char **argv)
{
    return map_command(argc, argv, 0);
}

int atd_cmd_map_parse_only(int argc, char **argv)
{
    return map_command(argc, argv, 1);
}
