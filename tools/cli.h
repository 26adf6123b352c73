/* Shared pieces of the atdrive command-line tool. */
#ifndef ATD_CLI_H
#define ATD_CLI_H

#include <signal.h>
#include <stddef.h>

#include "atdrive/context.h"

/* Exit codes: 0 success, 1 run or input failure, 2 bad usage. */
enum { ATD_EXIT_OK = 0, ATD_EXIT_FAIL = 1, ATD_EXIT_USAGE = 2 };

/* Set by the SIGINT/SIGTERM handler; runs poll it and stop cleanly. */
extern volatile sig_atomic_t atd_cli_interrupted;
void atd_cli_install_signal_handlers(void);

/* Parses a finite number for option `opt` in [lo, hi]; prints the error and returns -1 on
 * failure. */
int atd_cli_number(const char *opt, const char *text, double lo, double hi, double *out);
/* Prints "atdrive: <message>" for the ctx's last error. */
void atd_cli_report(const atd_ctx *ctx);
/* Creates directory `dir` (and parents) if missing; prints and returns -1 on failure. */
int atd_cli_mkdirs(const char *dir);

int atd_cmd_run(int argc, char **argv);
int atd_cmd_map(int argc, char **argv);
int atd_cmd_check(int argc, char **argv);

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
