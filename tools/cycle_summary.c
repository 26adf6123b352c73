/* The summary files of `atdrive cycle` (cycle_summary.h). */
#include "cycle_summary.h"

#include <math.h>
#include <string.h>

#include "writers/fmtdouble.h"

/* The values of a span, in the order of its keys (docs/file-formats.md section 10). */
static const char *const span_keys[] = {
    "distance_m", "fuel_kg", "fuel_L", "l_per_100km", "mpg_us", "km_per_L", "co2_g_km",
    "time_outside_tolerance_s", "rmsse_kmh", "er_pct", "dr_pct", "eer_pct", "ascr_pct",
    "iwr_pct"};
#define N_SPAN_KEYS (sizeof span_keys / sizeof span_keys[0])

static void span_values(const atd_cycle_span *sp, double *v)
{
    const atd_trace_quality *q = &sp->quality;
    const double vals[N_SPAN_KEYS] = {sp->distance_m,  sp->fuel_kg,        sp->fuel_L,
                                      sp->l_per_100km, sp->mpg_us,         sp->km_per_L,
                                      sp->co2_g_km,    q->time_outside_s,  3.6 * q->rmsse_m_s,
                                      q->er_pct,       q->dr_pct,          q->eer_pct,
                                      q->ascr_pct,     q->iwr_pct};
    memcpy(v, vals, sizeof vals);
}

void summary_csv_number(FILE *f, double v)
{
    char buf[ATD_FMT_DOUBLE_MAX + 1];
    atd_fmt_double(v, buf);
    fputs(buf, f);
}

void summary_json_number(FILE *f, double v)
{
    if (isfinite(v)) {
        summary_csv_number(f, v);
    } else {
        fputs("null", f);
    }
}

static void json_key(FILE *f, const char *indent, const char *key, double v, const char *end)
{
    fprintf(f, "%s\"%s\": ", indent, key);
    summary_json_number(f, v);
    fputs(end, f);
}

void summary_json_open(FILE *f, const cycle_summary *s, const summary_value *head, size_t n_head,
                       const summary_value *extra, size_t n_extra)
{
    fprintf(f, "{\n  \"cycle\": \"%s\",\n", s->cycle);
    if (s->mode != NULL) {
        fprintf(f, "  \"mode\": \"%s\",\n", s->mode);
    }
    for (size_t i = 0; i < n_head; i++) {
        json_key(f, "  ", head[i].name, head[i].value, ",\n");
    }
    json_key(f, "  ", "fuel_density_kg_L", s->fuel_density_kg_L, ",\n");
    json_key(f, "  ", "fuel_carbon_fraction", ATD_CYCLE_CARBON_FRACTION, ",\n");
    fprintf(f, "  \"spans\": [\n");
    for (size_t k = 0; k < s->n_spans; k++) {
        const atd_cycle_span *sp = &s->span[k];
        double v[N_SPAN_KEYS];
        span_values(sp, v);
        fprintf(f, "    {\"name\": \"%s\"", sp->name);
        json_key(f, ", ", "start_s", sp->start_s, "");
        json_key(f, ", ", "end_s", sp->end_s, "");
        for (size_t i = 0; i < N_SPAN_KEYS; i++) {
            json_key(f, ", ", span_keys[i], v[i], "");
        }
        fprintf(f, "}%s\n", k + 1 < s->n_spans ? "," : "");
    }
    fprintf(f, "  ],\n  \"time_in_gear_s\": {");
    json_key(f, "", "N", s->time_in_gear_s[0], "");
    for (int g = 1; g <= s->n_gears; g++) {
        char key[16];
        snprintf(key, sizeof key, "%d", g);
        json_key(f, ", ", key, s->time_in_gear_s[g], "");
    }
    fprintf(f, "},\n");
    json_key(f, "  ", "time_locked_s", s->time_locked_s, ",\n");
    json_key(f, "  ", "time_slipping_s", s->time_slipping_s, ",\n");
    json_key(f, "  ", "time_fuel_cut_s", s->time_fuel_cut_s, ",\n");
    fprintf(f, "  \"shifts\": %ld,\n  \"lockups\": %ld,\n", s->shifts, s->lockups);
    for (size_t i = 0; i < n_extra; i++) {
        json_key(f, "  ", extra[i].name, extra[i].value, ",\n");
    }
}

void summary_json_group(FILE *f, const char *key, const summary_value *v, size_t n, int last)
{
    fprintf(f, "  \"%s\": {", key);
    for (size_t i = 0; i < n; i++) {
        json_key(f, i ? ", " : "", v[i].name, v[i].value, "");
    }
    fprintf(f, "}%s\n", last ? "" : ",");
}

void summary_csv(FILE *f, const cycle_summary *s, const summary_value *extra, size_t n_extra)
{
    fprintf(f, "cycle");
    for (size_t k = 0; k < s->n_spans; k++) {
        for (size_t i = 0; i < N_SPAN_KEYS; i++) {
            fprintf(f, ",%s%s%s", k ? s->span[k].name : "", k ? "_" : "", span_keys[i]);
        }
    }
    fprintf(f, ",time_neutral_s");
    for (int g = 1; g <= s->n_gears; g++) {
        fprintf(f, ",time_gear%d_s", g);
    }
    fprintf(f, ",time_locked_s,time_slipping_s,time_fuel_cut_s,shifts,lockups");
    for (size_t i = 0; i < n_extra; i++) {
        fprintf(f, ",%s", extra[i].name);
    }
    fprintf(f, "\n%s", s->cycle);
    for (size_t k = 0; k < s->n_spans; k++) {
        double v[N_SPAN_KEYS];
        span_values(&s->span[k], v);
        for (size_t i = 0; i < N_SPAN_KEYS; i++) {
            fputc(',', f);
            summary_csv_number(f, v[i]);
        }
    }
    for (int g = 0; g <= s->n_gears; g++) {
        fputc(',', f);
        summary_csv_number(f, s->time_in_gear_s[g]);
    }
    const double times[] = {s->time_locked_s, s->time_slipping_s, s->time_fuel_cut_s};
    for (size_t i = 0; i < sizeof times / sizeof times[0]; i++) {
        fputc(',', f);
        summary_csv_number(f, times[i]);
    }
    fprintf(f, ",%ld,%ld", s->shifts, s->lockups);
    for (size_t i = 0; i < n_extra; i++) {
        fputc(',', f);
        summary_csv_number(f, extra[i].value);
    }
    fputc('\n', f);
}
