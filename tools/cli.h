/* Shared pieces of the atdrive command-line tool. */
#ifndef ATD_CLI_H
#define ATD_CLI_H

#include <signal.h>
#include <stddef.h>

#include "atdrive/context.h"

/* Exit codes: 0 success; 1 bad input or a failure before any result (nothing written);
 * 2 bad usage; 3 a run that stopped part-way (a solver or model failure) and kept the rows
 * it computed, marked incomplete; 128 + the signal number for a run stopped by a signal
 * (130 for SIGINT, 143 for SIGTERM), which keeps its rows the same way. */
enum { ATD_EXIT_OK = 0, ATD_EXIT_FAIL = 1, ATD_EXIT_USAGE = 2, ATD_EXIT_INCOMPLETE = 3 };

/* Set by the signal handler (SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGUSR1, SIGUSR2); runs poll
 * it and stop cleanly. atd_cli_signal holds the signal that set it. SIGPIPE and SIGXFSZ are
 * ignored, so that a write to a closed pipe or past a file size limit fails as a write (and is
 * reported and cleaned up) instead of killing the process. */
extern volatile sig_atomic_t atd_cli_interrupted;
extern volatile sig_atomic_t atd_cli_signal;
void atd_cli_install_signal_handlers(void);
/* The exit status of a run stopped by a signal: 128 + atd_cli_signal. */
int atd_cli_signal_status(void);
/* The name of the signal that stopped the run ("SIGINT"), or "a signal". */
const char *atd_cli_signal_name(void);

/* Parses a finite number for option `opt` in [lo, hi]; prints the error and returns -1 on
 * failure. */
int atd_cli_number(const char *opt, const char *text, double lo, double hi, double *out);
/* The output options of `atdrive run` that `atdrive check` also takes, to estimate that run's
 * output: --every N (a whole number of sample rows in [1, 1e9]) and --interval S (> 0 s; the
 * range that depends on the scenario is checked once it is loaded). `cmd` names the command
 * in the message ("run"). Print the error and return -1 on bad input. */
int atd_cli_every(const char *cmd, const char *text, long *every);
int atd_cli_interval(const char *cmd, const char *text, double *interval_s);
/* Prints "atdrive: <message>" for the ctx's last error. */
void atd_cli_report(const atd_ctx *ctx);
/* Creates directory `dir` (and parents) if missing; prints and returns -1 on failure. */
int atd_cli_mkdirs(const char *dir);

int atd_cmd_run(int argc, char **argv);
int atd_cmd_map(int argc, char **argv);
int atd_cmd_check(int argc, char **argv);
int atd_cmd_cycle(int argc, char **argv);
int atd_cmd_stand(int argc, char **argv);
int atd_cmd_fit(int argc, char **argv);
int atd_cmd_engine_map(int argc, char **argv);
int atd_cmd_sweep(int argc, char **argv);
/* atdrive fmu (atdrive-full only: it links libzip). */
int atd_cmd_fmu(int argc, char **argv);

/* The same commands stopped once their arguments are parsed and checked: they print what a
 * bad usage or --help prints and return its exit status, or ATD_CLI_ARGS_OK when the command
 * would go on; they read, write and run nothing (the argument fuzzer, fuzz/fuzz_cli.c). */
enum { ATD_CLI_ARGS_OK = -1 };
int atd_cmd_run_parse_only(int argc, char **argv);
int atd_cmd_map_parse_only(int argc, char **argv);
int atd_cmd_check_parse_only(int argc, char **argv);
int atd_cmd_paper(int argc, char **argv);
int atd_cmd_plot(int argc, char **argv);

#endif
