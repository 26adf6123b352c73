/* atdrive check FILE [--max-output-size SIZE] [--columns LIST] [--every N] [--interval S]:
 * validate without running; for a scenario, a warning when the output of `atdrive run` with
 * the same output options would be larger than SIZE. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/assembly.h"
#include "atdrive/io.h"
#include "atdrive/scenario.h"
#include "atdrive/status.h"
#include "cli.h"
#include "cli_set.h"
#include "cli_output.h"
#include "io/output.h"
#include "writers/matfile.h"
#include "writers/text.h"

/* The size above which check warns, unless --max-output-size says otherwise: 1 GiB. */
#define DEFAULT_MAX_OUTPUT_BYTES (1024.0 * 1024.0 * 1024.0)
/* Bytes a CSV value takes at most: the longest shortest-round-trip text of a double
 * ("-2.2250738585072014e-308", 24 characters) and its separator. */
#define CSV_BYTES_PER_VALUE 25.0

static void check_usage(FILE *f)
{
    fprintf(f, "usage: atdrive check FILE [--max-output-size SIZE] [--set KEY=VALUE]...\n"
               "                     [--columns LIST] [--every N] [--interval S]\n\n"
               "Validates a scenario file (and the parameter files it references), a\n"
               "parameter file (every key, type, range and profile) or a cycle file (.csv,\n"
               ".txt: docs/file-formats.md section 9). Exit status 0 when valid.\n"
               "For a scenario it also estimates the output of `atdrive run` (sample rows\n"
               "duration_s / output_interval_s + 1, plus two rows per event, which only the\n"
               "run knows; times the columns written, at most %.0f bytes a value in CSV, 8 in\n"
               "a .mat file before compression) and warns, on stderr and without changing the\n"
               "exit status, when the CSV could exceed SIZE bytes (default 1G; suffixes k, M,\n"
               "G, T are powers of 1024) or a .mat file would outgrow its format (4 GiB).\n"
               "--columns, --every and --interval are those of `atdrive run`: the estimate is\n"
               "then that of the run with the same options.\n"
               "With --set (a scenario file) the values are set over the file's and the\n"
               "scenario is checked (and its output estimated) as atdrive run --set would run\n"
               "it.\n" ATD_CLI_SET_HELP,
               CSV_BYTES_PER_VALUE);
}

/* "1G", "512M", "1e9": bytes, > 0. -1 when not a size. */
static double parse_size(const char *text)
{
    char *end = NULL;
    errno = 0;
    double v = strtod(text, &end);
    if (end == text || errno == ERANGE || !isfinite(v) || !(v > 0.0)) {
        return -1.0;
    }
    static const char units[] = "kMGT";
    if (*end != '\0') {
        const char *u = strchr(units, *end);
        if (u == NULL || end[1] != '\0') {
            return -1.0;
        }
        v *= pow(1024.0, (double)(u - units + 1));
    }
    return v;
}

/* "1.5 GiB", "12.3 MiB", "900 bytes". */
static void size_text(double bytes, char *buf, size_t len)
{
    static const char *const units[] = {"bytes", "KiB", "MiB", "GiB", "TiB", "PiB"};
    size_t u = 0;
    while (bytes >= 1024.0 && u + 1 < sizeof units / sizeof units[0]) {
        bytes /= 1024.0;
        u++;
    }
    snprintf(buf, len, u == 0 ? "%.0f %s" : "%.3g %s", bytes, units[u]);
}

/* The output estimate of a valid scenario file, and the warnings it calls for. */
/* The output options of the run to estimate: --columns (NULL: the scenario's `columns` key or
 * every output), --every (1) and --interval (0: the scenario's output_interval_s). */
typedef struct {
    const char *columns;
    long every;
    double interval_s;
} run_options;

/* Rows of sample kind that `atdrive run --every N` writes of `samples`: the first, every N-th
 * after it, and the last when --every skipped it. */
static double written_samples(double samples, long every)
{
    double n = (double)every;
    double kept = ceil(samples / n);
    return fmod(samples - 1.0, n) != 0.0 ? kept + 1.0 : kept;
}

/* Warns when the run of sc (the scenario file, with any --set values applied) would write
 * more than limit bytes, or more rows than a MAT variable holds. */
static int warn_output_size(const char *file, const atd_scenario *sc, double limit,
                            const run_options *opt)
{
    size_t ny = 0;
    const atd_var *vars = atd_scenario_outputs_of(sc, &ny);
    atd_columns sel;
    const char *columns = opt->columns != NULL ? opt->columns : sc->columns;
    char why[700];
    int rc = ATD_OK;
    if (columns[0] != '\0' || opt->columns != NULL) {
        rc = atd_columns_parse(vars, ny, columns, &sel, why, sizeof why);
        if (rc != ATD_OK) {
            atd_cli_line(stderr, "atdrive check: --columns %.300s: %s", columns, why);
        }
    } else {
        rc = atd_columns_all(ny, &sel);
    }
    double interval_s = sc->output_interval_s;
    if (rc == ATD_OK && opt->interval_s > 0.0) {
        rc = atd_output_interval_check(opt->interval_s, sc->t_start_s, sc->duration_s, why,
                                       sizeof why);
        if (rc != ATD_OK) {
            atd_cli_line(stderr, "atdrive check: --interval: %s (%s)", why, file);
        }
        interval_s = opt->interval_s;
    }
    if (rc == ATD_OK) {
        /* Samples at t0 and every interval up to t_end, which is one whether it falls on the
         * grid or not; --every keeps some of them. */
        double samples = ceil(sc->duration_s / interval_s * (1.0 - 1e-12)) + 1.0;
        double rows = written_samples(samples, opt->every);
        size_t mat_cols = sel.n + !atd_columns_has_event_kind(&sel);
        double csv = rows * (double)sel.n * CSV_BYTES_PER_VALUE;
        double mat = rows * (double)mat_cols * 8.0;
        char csv_s[32], mat_s[32], lim_s[32];
        size_text(csv, csv_s, sizeof csv_s);
        size_text(mat, mat_s, sizeof mat_s);
        size_text(limit, lim_s, sizeof lim_s);
        char shown[1024];
        atd_text_escape(file, shown, sizeof shown);
        char thinned[48] = "";
        if (opt->every > 1) {
            snprintf(thinned, sizeof thinned, ", one sample row in %ld", opt->every);
        }
        if (csv > limit) {
            atd_cli_line(stderr, "atdrive check: warning: %s: the run writes at least %.0f "
                         "rows (duration_s = %g s / output_interval_s = %g s%s, "
                         "plus two rows per event) of %zu columns: up to %s as CSV, %s "
                         "of values in a .mat file; above the stated size %s "
                         "(--max-output-size); fewer columns (columns, --columns), atdrive run "
                         "--every N or a larger output_interval_s make it smaller", shown, rows,
                         sc->duration_s, interval_s, thinned, sel.n, csv_s, mat_s, lim_s);
        }
        size_t max_rows = atd_mat_max_rows(mat_cols);
        if (rows > (double)max_rows) {
            atd_cli_line(stderr, "atdrive check: warning: %s: %.0f rows of %zu columns (%s) "
                         "do not fit a MATLAB v5 variable (at most %zu rows of these columns, "
                         "4 GiB): atdrive run --format mat would stop there", shown, rows,
                         mat_cols, mat_s, max_rows);
        }
    }
    return rc;
}

/* check FILE --set ...: the scenario file, the values set over it, then the start tried as
 * a run tries it; then the output's size. */
static int check_with_sets(atd_ctx *ctx, const char *file, const atd_cli_sets *sets,
                           double limit, const run_options *opt)
{
    atd_scenario *sc = atd_scenario_load(ctx, file);
    if (sc == NULL) {
        atd_cli_report(ctx);
        return ATD_EXIT_FAIL;
    }
    int rc = atd_cli_sets_apply(ctx, "atdrive check", sets, NULL, sc);
    if (rc == ATD_OK) {
        rc = atd_scenario_try_start(ctx, sc);
        if (rc != ATD_OK) {
            atd_cli_line(stderr, "atdrive check: with --set %s%s: %s", sets->arg[0],
                         sets->n > 1 ? " (and the other --set values)" : "",
                         atd_ctx_message(ctx));
        }
    }
    if (rc == ATD_OK) {
        char shown[4096];
        atd_cli_line(stdout, "%s: ok with %zu --set value%s: scenario %s (%s), %g s",
                     atd_text_escape(file, shown, sizeof shown), sets->n,
                     sets->n == 1 ? "" : "s", sc->name,
                     sc->kind == ATD_SCENARIO_RIG ? "rig" : "driveline", sc->duration_s);
        rc = warn_output_size(file, sc, limit, opt);
    }
    atd_scenario_destroy(sc);
    return rc == ATD_OK ? ATD_EXIT_OK : ATD_EXIT_FAIL;
}

static int check_command(int argc, char **argv, int parse_only)
{
    const char *file = NULL;
    double limit = DEFAULT_MAX_OUTPUT_BYTES;
    run_options opt = {NULL, 1, 0.0};
    atd_cli_sets sets = {.n = 0};
    for (int i = 1; i < argc; i++) {
        int took = atd_cli_sets_take(&sets, "atdrive check", argc, argv, &i);
        if (took != 0) {
            if (took < 0) {
                return ATD_EXIT_USAGE;
            }
            continue;
        }
        if (strcmp(argv[i], "--help") == 0) {
            check_usage(stdout);
            return ATD_EXIT_OK;
        }
        if (strcmp(argv[i], "--max-output-size") == 0) {
            const char *v = i + 1 < argc ? argv[++i] : "";
            limit = parse_size(v);
            if (limit < 0.0) {
                char shown[256];
                fprintf(stderr, "atdrive check: --max-output-size '%s': expected a size in "
                        "bytes > 0, with an optional suffix k, M, G or T (powers of 1024)\n",
                        atd_text_escape(v, shown, sizeof shown));
                return ATD_EXIT_USAGE;
            }
            continue;
        }
        if (strcmp(argv[i], "--columns") == 0 && i + 1 < argc) {
            opt.columns = argv[++i];
            continue;
        }
        if (strcmp(argv[i], "--every") == 0) {
            if (atd_cli_every("check", i + 1 < argc ? argv[++i] : NULL, &opt.every) != 0) {
                return ATD_EXIT_USAGE;
            }
            continue;
        }
        if (strcmp(argv[i], "--interval") == 0) {
            if (atd_cli_interval("check", i + 1 < argc ? argv[++i] : NULL, &opt.interval_s) !=
                0) {
                return ATD_EXIT_USAGE;
            }
            continue;
        }
        if (argv[i][0] == '-' || file != NULL) {
            char shown[256];
            fprintf(stderr, "atdrive check: unexpected argument '%s' (usage: atdrive check FILE "
                    "[--max-output-size SIZE] [--set KEY=VALUE]... [--columns LIST] [--every N] "
                    "[--interval S])\n",
                    atd_text_escape(argv[i], shown, sizeof shown));
            return ATD_EXIT_USAGE;
        }
        file = argv[i];
    }
    if (file == NULL) {
        fprintf(stderr, "atdrive check: missing FILE (usage: atdrive check FILE "
                "[--max-output-size SIZE] [--set KEY=VALUE]... [--columns LIST] [--every N] "
                "[--interval S])\n");
        return ATD_EXIT_USAGE;
    }
    if (parse_only) {
        return ATD_CLI_ARGS_OK;
    }
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        fprintf(stderr, "atdrive: out of memory\n");
        return ATD_EXIT_FAIL;
    }
    if (sets.n > 0) {
        int st = check_with_sets(ctx, file, &sets, limit, &opt);
        atd_ctx_destroy(ctx);
        return st;
    }
    char summary[512];
    atd_scenario *sc = NULL;
    int rc = atd_check_file_keep(ctx, file, summary, sizeof summary, &sc);
    if (rc != ATD_OK) {
        atd_cli_report(ctx);
    } else {
        /* A file name (from a directory listing, say) may hold control characters. */
        char shown[4096];
        printf("%s: ok: %s\n", atd_text_escape(file, shown, sizeof shown), summary);
        if (sc != NULL) {
            rc = warn_output_size(file, sc, limit, &opt);
        } else if (opt.columns != NULL || opt.every != 1 || opt.interval_s > 0.0) {
            atd_cli_line(stderr, "atdrive check: --columns, --every and --interval apply to a "
                         "scenario file only; %s is not one", shown);
            rc = ATD_ERR_INVALID;
        }
    }
    atd_scenario_destroy(sc);
    atd_ctx_destroy(ctx);
    return rc == ATD_OK ? ATD_EXIT_OK : ATD_EXIT_FAIL;
}

int atd_cmd_check(int argc, char **argv)
{
    return check_command(argc, argv, 0);
}

int atd_cmd_check_parse_only(int argc, char **argv)
{
    return check_command(argc, argv, 1);
}
