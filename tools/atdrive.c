/* atdrive: command-line front end of the library.
 *
 * Built twice (CMakeLists.txt, docs/architecture.md#executables). Compiled with
 * ATD_CLI_LIGHT it is `atdrive`: the program run by the user, which links neither PLplot nor
 * matio, so that run, map and check with CSV, --help and --version do not load the fifty
 * shared libraries those pull in (HDF5, curl, Kerberos, ...). It hands the commands that draw
 * or write MAT files (paper, plot, sweep, cycle with `--figures`, run and map with `--format mat`),
 * export FMUs (fmu) or fit a converter with GSL (fit) to `atdrive-full`, the
 * same program with every command, by execv(): the process keeps its pid, its arguments,
 * its standard streams and its environment, so that signals reach the command and its exit
 * status is the command's own. atdrive-full lies beside atdrive in the build tree and in
 * ATD_LIBEXEC_REL (../libexec/atdrive) relative to it once installed; both are found from
 * /proc/self/exe. */
#ifdef ATD_CLI_LIGHT
#define _POSIX_C_SOURCE 200809L
#endif
#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "atdrive/version.h"
#include "cli.h"
#include "writers/text.h"

#ifdef ATD_CLI_LIGHT
#include <stdlib.h>
#include <unistd.h>

#include "atdrive/status.h"
#include "cli_output.h"

/* 1 when the command needs PLplot, matio, libzip or GSL: paper, plot, sweep, fmu and fit
 * always, run and map when they are to write a MAT file, cycle when it is to draw its figures.
 * (GSL alone cost every command of atdrive 0.8 ms of processor time at its start, loading
 * libgsl and libgslcblas: docs/performance.md#start-up.) The test errs only towards the full
 * tool, which runs the same code (`run X --out --format mat` gets there the same usage
 * error). */
static int needs_full_tool(int argc, char **argv)
{
    const char *cmd = argv[1];
    if (strcmp(cmd, "paper") == 0 || strcmp(cmd, "plot") == 0 || strcmp(cmd, "sweep") == 0 ||
        strcmp(cmd, "fmu") == 0 || strcmp(cmd, "fit") == 0) {
        return 1;
    }
    if (strcmp(cmd, "cycle") == 0) {
        for (int i = 2; i < argc; i++) {
            if (strcmp(argv[i], "--figures") == 0) {
                return 1;
            }
        }
    }
    if (strcmp(cmd, "run") == 0 || strcmp(cmd, "map") == 0) {
        for (int i = 2; i + 1 < argc; i++) {
            if (strcmp(argv[i], "--format") == 0 && strcmp(argv[i + 1], "mat") == 0) {
                return 1;
            }
        }
    }
    return 0;
}

/* dir + "/" + rel (may be "") + "/" + ATD_FULL_TOOL_NAME into out[n]; 0, or -1 if too long. */
static int full_tool_at(char *out, size_t n, const char *dir, const char *rel)
{
    int w = snprintf(out, n, "%s/%s%s%s", dir, rel, rel[0] != '\0' ? "/" : "",
                     ATD_FULL_TOOL_NAME);
    return w > 0 && (size_t)w < n ? 0 : -1;
}

/* Replaces the process by atdrive-full with the same arguments. Returns only when that
 * failed, after saying why and where it looked: ATD_EXIT_FAIL. */
static int hand_over(char **argv)
{
    char self[4096];
    ssize_t len = readlink("/proc/self/exe", self, sizeof self - 1);
    if (len <= 0 || (size_t)len >= sizeof self - 1) {
        fprintf(stderr,
                "atdrive: 'atdrive %s' needs %s, which is found beside this program, but "
                "/proc/self/exe does not say where this program is: %s\n",
                argv[1], ATD_FULL_TOOL_NAME, len < 0 ? strerror(errno) : "path too long");
        return ATD_EXIT_FAIL;
    }
    self[len] = '\0';
    char *slash = strrchr(self, '/');
    if (slash != NULL) {
        *slash = '\0';
    }
    const char *dir = slash == self ? "/" : self;
    /* The build tree first (atdrive-full beside atdrive), then the installed layout. */
    static const char *const rels[] = {"", ATD_LIBEXEC_REL};
    char tried[2][4200];
    int err = ENOENT;
    for (size_t i = 0; i < 2; i++) {
        if (full_tool_at(tried[i], sizeof tried[i], dir, rels[i]) != 0) {
            err = ENAMETOOLONG;
            continue;
        }
        execv(tried[i], argv);
        err = errno;
        if (err != ENOENT && err != ENOTDIR) {
            /* There but not startable (permissions, a broken file): that is the reason. */
            atd_cli_line(stderr, "atdrive: 'atdrive %s' is run by %s, which cannot be "
                         "started: '%s': %s", argv[1], ATD_FULL_TOOL_NAME, tried[i],
                         strerror(err));
            return ATD_EXIT_FAIL;
        }
    }
    atd_cli_line(stderr, "atdrive: 'atdrive %s' is run by %s (atdrive with PLplot and matio), "
                 "which is missing: not at '%s' (installed) nor at '%s' (build tree): %s",
                 argv[1], ATD_FULL_TOOL_NAME, tried[1], tried[0], strerror(err));
    return ATD_EXIT_FAIL;
}

#endif

static void usage(FILE *f)
{
    fprintf(f,
            "atdrive %s: physical automatic-transmission driveline simulation\n"
            "\n"
            "usage: atdrive COMMAND [OPTIONS]\n"
            "\n"
            "commands:\n"
            "  run FILE [--out DIR]      run a scenario, write DIR/<scenario>.csv, print a summary\n"
            "  map [OPTIONS]             steady-state converter characteristic table\n"
            "  check FILE                validate a scenario or parameter file without running it\n"
            "  stand [OPTIONS]           virtual converter test stand: steady figures, transients\n"
            "  fit MEASURED.csv          fit the converter's parameters to a measured characteristic\n"
            "  cycle NAME|FILE [--out D] drive a cycle (udds, hwfet, us06, wltc, nedc): fuel, trace\n"
            "  engine-map [FILE] --out D the mean-value engine's steady maps as .vfld/.vmap files\n"
            "  paper [--out DIR]         run every experiment of the paper: data, figures, report\n"
            "  plot CSV --x COL --y COLS draw columns of a run's CSV as PNG or SVG\n"
            "  sweep SPEC [--out DIR]    run a sweep file: factors, designs, metrics, one table\n"
            "  fmu FILE --fmi 2|3 --out NAME.fmu  export the scenario as an FMU (FMI 2.0/3.0)\n"
            "\n"
            "  atdrive COMMAND --help    options of one command\n"
            "  atdrive --version         version\n",
            atd_version());
}

/* Flushes and closes standard output. What a command printed is part of its result (the map
 * table, a run's summary), so a write that failed there, or the flush at exit (a full disk),
 * turns success into failure. A standard output that was closed to begin with and received
 * nothing is not an error, and a command that failed has said why already (`map` names a
 * failed write to standard output itself). */
static int finish_stdout(int status)
{
    int failed = ferror(stdout) != 0;
    errno = 0;
    if (fflush(stdout) != 0) {
        failed = 1;
    }
    int err = errno;
    errno = 0;
    if (fclose(stdout) != 0 && (failed || errno != EBADF)) {
        err = failed ? err : errno;
        failed = 1;
    }
    if (!failed || status != ATD_EXIT_OK) {
        return status;
    }
    fprintf(stderr, "atdrive: cannot write standard output: %s\n",
            err != 0 ? strerror(err) : "a write failed");
    return ATD_EXIT_FAIL;
}

static int dispatch(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return ATD_EXIT_USAGE;
    }
    const char *cmd = argv[1];
    if (strcmp(cmd, "--help") == 0 || strcmp(cmd, "-h") == 0 || strcmp(cmd, "help") == 0) {
        usage(stdout);
        return ATD_EXIT_OK;
    }
    if (strcmp(cmd, "--version") == 0) {
        printf("atdrive %s\n", atd_version());
        return ATD_EXIT_OK;
    }
#ifdef ATD_CLI_LIGHT
    if (needs_full_tool(argc, argv)) {
        return hand_over(argv);
    }
#endif
    if (strcmp(cmd, "run") == 0) {
        return atd_cmd_run(argc - 1, argv + 1);
    }
    if (strcmp(cmd, "map") == 0) {
        return atd_cmd_map(argc - 1, argv + 1);
    }
    if (strcmp(cmd, "check") == 0) {
        return atd_cmd_check(argc - 1, argv + 1);
    }
    if (strcmp(cmd, "stand") == 0) {
        return atd_cmd_stand(argc - 1, argv + 1);
    }
    if (strcmp(cmd, "cycle") == 0) {
        return atd_cmd_cycle(argc - 1, argv + 1);
    }
    if (strcmp(cmd, "engine-map") == 0) {
        return atd_cmd_engine_map(argc - 1, argv + 1);
    }
#ifndef ATD_CLI_LIGHT
    if (strcmp(cmd, "paper") == 0) {
        return atd_cmd_paper(argc - 1, argv + 1);
    }
    if (strcmp(cmd, "plot") == 0) {
        return atd_cmd_plot(argc - 1, argv + 1);
    }
    if (strcmp(cmd, "sweep") == 0) {
        return atd_cmd_sweep(argc - 1, argv + 1);
    }
    if (strcmp(cmd, "fmu") == 0) {
        return atd_cmd_fmu(argc - 1, argv + 1);
    }
    if (strcmp(cmd, "fit") == 0) {
        return atd_cmd_fit(argc - 1, argv + 1);
    }
#endif
    char shown[256];
    fprintf(stderr,
            "atdrive: unknown command '%s' (commands: run, map, check, stand, fit, cycle, engine-map, paper, plot, sweep, fmu; see atdrive "
            "--help)\n",
            atd_text_escape(cmd, shown, sizeof shown));
    return ATD_EXIT_USAGE;
}

int main(int argc, char **argv)
{
    return finish_stdout(dispatch(argc, argv));
}
