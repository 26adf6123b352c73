/* The summary files of `atdrive cycle`, forward and backward (docs/file-formats.md section
 * 10): what both modes have (the spans, times in gear, lock-up and fuel cut, shifts) written by
 * one set of functions, each mode adding its own keys. Numbers are the shortest text that
 * reads back to the same double. */
#ifndef ATD_TOOLS_CYCLE_SUMMARY_H
#define ATD_TOOLS_CYCLE_SUMMARY_H

#include <stddef.h>
#include <stdio.h>

#include "atdrive/cycle.h"

/* The part of a cycle summary that the forward and backward modes share. */
typedef struct cycle_summary {
    const char *cycle;
    const char *mode; /* "backward", or NULL for the forward run */
    size_t n_spans;
    const atd_cycle_span *span;
    int n_gears;
    const double *time_in_gear_s; /* [0]: neutral, [g]: gear g */
    double time_locked_s, time_slipping_s, time_fuel_cut_s;
    long shifts, lockups;
    double fuel_density_kg_L;
} cycle_summary;

/* One named number: a mode's own keys. */
typedef struct summary_value {
    const char *name;
    double value;
} summary_value;

/* v as a JSON number (null when not finite) or as a CSV field (nan, inf). */
void summary_json_number(FILE *f, double v);
void summary_csv_number(FILE *f, double v);

/* JSON: `"cycle": ...,` and the head keys, then the shared keys from the fuel's density to
 * "lockups", then the extra keys, each line ending with a comma (the caller closes the
 * object). */
void summary_json_open(FILE *f, const cycle_summary *s, const summary_value *head, size_t n_head,
                       const summary_value *extra, size_t n_extra);
/* `  "key": {"a": 1, "b": 2}` and a comma unless last. */
void summary_json_group(FILE *f, const char *key, const summary_value *v, size_t n, int last);

/* CSV: the header and the one row; the shared columns, then `extra`. */
void summary_csv(FILE *f, const cycle_summary *s, const summary_value *extra, size_t n_extra);

#endif
