/* atdrive paper: report.html, every figure beside what the paper reports and the numbers
 * measured from the runs, the runs' table and the parameter sets (tools/paper.h). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "atdrive/converter.h"
#include "atdrive/driveline_components.h"
#include "atdrive/engine.h"
#include "atdrive/status.h"
#include "atdrive/version.h"
#include "paper.h"

static const char report_css[] =
    "body{font-family:DejaVu Sans,Arial,sans-serif;margin:24px;color:#222;max-width:1400px}\n"
    "h1{font-size:24px}h2{font-size:19px;margin-top:28px;border-bottom:1px solid #ccc}\n"
    ".fig{display:flex;gap:20px;align-items:flex-start;margin:12px 0 20px 0}\n"
    ".fig img{border:1px solid #ddd;flex:none}\n"
    ".fig .txt{flex:1;min-width:300px;font-size:14px}\n"
    ".paper{background:#f4f4f8;padding:6px 10px;border-left:4px solid #557}\n"
    "table{border-collapse:collapse;font-size:13px;margin:8px 0}\n"
    "td,th{border:1px solid #ccc;padding:2px 8px;text-align:left}\n"
    "th{background:#eee}.num{text-align:right}\n"
    "footer{margin-top:30px;font-size:12px;color:#666}\n";

/* v with `decimals` digits after the point, or with 12 significant digits when decimals is
 * negative; "n/a" for a quantity that could not be measured (NaN). */
static const char *fmt_num(char *buf, size_t len, double v, int decimals)
{
    if (isnan(v)) {
        snprintf(buf, len, "n/a");
    } else if (decimals < 0) {
        snprintf(buf, len, "%.12g", v);
    } else {
        snprintf(buf, len, "%.*f", decimals, v);
    }
    return buf;
}

/* Figure block: the PNG on the left, the paper's statement and the measured numbers on the
 * right, and a link to the SVG below them; the caller writes the <li> items between
 * fig_begin and fig_end. */
static void fig_begin(atd_html *h, const char *anchor, const char *heading, const char *stem,
                      const char *paper_says)
{
    char png[96];
    snprintf(png, sizeof png, "%s.png", stem);
    atd_html_raw(h, "<section id=\"");
    atd_html_raw(h, anchor);
    atd_html_raw(h, "\">\n");
    atd_html_elem(h, "h2", "%s", heading);
    atd_html_raw(h, "<div class=\"fig\">");
    atd_html_image(h, png, heading, FIG_PAGE_W);
    atd_html_raw(h, "<div class=\"txt\"><p class=\"paper\"><b>Paper:</b> ");
    atd_html_text(h, "%s", paper_says);
    atd_html_raw(h, "</p>\n<p><b>Measured here:</b></p>\n<ul>\n");
}

static void fig_end(atd_html *h, const char *stem, const char *data_note)
{
    char svg[96];
    snprintf(svg, sizeof svg, "%s.svg", stem);
    atd_html_raw(h, "</ul>\n<p>Vector version: ");
    atd_html_link(h, svg, svg);
    atd_html_raw(h, ". ");
    atd_html_text(h, "%s", data_note);
    atd_html_raw(h, "</p></div></div>\n</section>\n");
}

static void li(atd_html *h, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

static void li(atd_html *h, const char *fmt, ...)
{
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    atd_html_elem(h, "li", "%s", buf);
}

static void report_runs(paper *P, atd_html *h)
{
    atd_html_elem(h, "h2", "Runs");
    atd_html_raw(h, "<table>\n");
    static const char *const head[] = {"scenario", "kind", "simulated [s]", "rows", "events",
                                       "solver steps", "solver wall [s]", "total wall [s]",
                                       "fuel [g]", "fuel [L]", "input work [kJ]",
                                       "energy residual [J]", "residual / input", "data"};
    atd_html_row(h, 1, sizeof head / sizeof *head, head);
    for (size_t k = 0; k < N_RUNS; k++) {
        const run *r = &P->runs[k];
        int dl = r->sc->kind == ATD_SCENARIO_DRIVELINE;
        char c[12][48];
        double fuel = dl ? paper_col(r, "fuel_used_kg")[r->tab.nrows - 1] : NAN;
        double in = r->res.audit.input_J, res = r->res.audit.residual_J;
        snprintf(c[0], 48, "%s", dl ? "driveline" : "rig");
        snprintf(c[1], 48, "%.3g", r->sc->duration_s);
        snprintf(c[2], 48, "%zu", r->tab.nrows);
        snprintf(c[3], 48, "%ld", r->res.stats.state_events + r->res.stats.time_events);
        snprintf(c[4], 48, "%ld", r->res.stats.steps);
        snprintf(c[5], 48, "%.3f", r->res.wall_s);
        snprintf(c[6], 48, "%.3f", r->wall_s);
        fmt_num(c[7], 48, fuel * 1e3, 2);
        fmt_num(c[8], 48, dl ? fuel / r->sc->engine.fuel_density_kg_L : NAN, 4);
        snprintf(c[9], 48, "%.4g", in * 1e-3);
        snprintf(c[10], 48, "%.3g", res);
        if (in != 0.0) {
            snprintf(c[11], 48, "%.2e", fabs(res / in));
        } else {
            snprintf(c[11], 48, "n/a");
        }
        const char *cells[13] = {r->sc->name, c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7],
                                 c[8], c[9], c[10], c[11]};
        atd_html_raw(h, "<tr>");
        for (size_t i = 0; i < 13; i++) {
            atd_html_raw(h, i == 0 || i == 1 ? "<td>" : "<td class=\"num\">");
            atd_html_text(h, "%s", cells[i]);
            atd_html_raw(h, "</td>");
        }
        atd_html_raw(h, "<td>");
        atd_html_link(h, r->file, r->file);
        atd_html_raw(h, "</td></tr>\n");
    }
    atd_html_raw(h, "</table>\n<p>");
    atd_html_text(h, "Energy audit (docs/model.md section 6): the input work (pump-side "
                     "dynamometer on the rig, engine brake work in the driveline) equals the "
                     "change of kinetic energy plus every loss; the residual is what is left. "
                     "Terms per run: ");
    atd_html_raw(h, "</p>\n<ul>\n");
    for (size_t k = 0; k < N_RUNS; k++) {
        const atd_energy_audit *a = &P->runs[k].res.audit;
        char buf[1024];
        int len = snprintf(buf, sizeof buf, "%s: input %.6g J", P->runs[k].sc->name, a->input_J);
        for (size_t i = 0; i < a->n_terms && len > 0 && (size_t)len < sizeof buf; i++) {
            len += snprintf(buf + len, sizeof buf - (size_t)len, ", %s %.6g", a->terms[i].name,
                            a->terms[i].value_J);
        }
        if (len > 0 && (size_t)len < sizeof buf) {
            snprintf(buf + len, sizeof buf - (size_t)len, ", residual %.3g J", a->residual_J);
        }
        atd_html_elem(h, "li", "%s", buf);
    }
    atd_html_raw(h, "</ul>\n");
}

static void report_rig(paper *P, atd_html *h)
{
    const rig_metrics *m = &P->rig;
    char a[32], b[32], c[32];
    fig_begin(h, "fig04", "Fig. 4 — speed ratio on the rig, with lock-up clutch",
              "fig04_speed_ratio",
              "the turbine/pump speed ratio from the MapleSim rig (pump torque ramp 50 → 100 N·m, "
              "turbine load −100 N·m) rises through the converter range and, once the lock-up "
              "clutch engages, the turbine and pump shafts are rigidly connected (SR = 1). The "
              "paper prints no numbers for this figure.");
    li(h, "turbine released by the dynamometer at t = %s s (converter torque reaches 100 N·m)",
       fmt_num(a, sizeof a, m->t_release_s, 3));
    li(h, "lock-up commanded at t = %s s at SR = %s (trigger SR 0.90, start of the coupling "
          "range)", fmt_num(a, sizeof a, m->t_cmd_s, 3),
       fmt_num(b, sizeof b, m->sr_cmd, 4));
    li(h, "clutch locked at t = %s s, %s s after the command (capacity ramp 0.5 s)",
       fmt_num(a, sizeof a, m->t_lock_s, 3),
       fmt_num(b, sizeof b, m->t_lock_s - m->t_cmd_s, 3));
    li(h, "speed ratio while locked: %s … %s (exactly 1)",
       fmt_num(a, sizeof a, m->sr_locked_min, -1),
       fmt_num(b, sizeof b, m->sr_locked_max, -1));
    li(h, "without lock-up the speed ratio is %s at the locking instant and %s at the end "
          "(t = %.1f s)", fmt_num(a, sizeof a, m->open_sr_at_lock, 4),
       fmt_num(b, sizeof b, m->open_sr_end, 4), paper_t_end(&P->runs[RUN_RIG_OPEN]));
    fig_end(h, "fig04_speed_ratio", "Data: fig04_rig_lockup and fig04_rig_open.");

    fig_begin(h, "fig05", "Fig. 5 — efficiency on the rig, with lock-up clutch",
              "fig05_efficiency",
              "efficiency (SR·TR) reaches 100 % with the lock-up clutch, at the expense of some "
              "torque pulsation when the clutch engages; without lock-up the coupling range "
              "gives SR ≈ 0.95 and TR ≈ 1, so at most about 95 %.");
    li(h, "efficiency just before the command %s, torque ratio %s",
       fmt_num(a, sizeof a, m->eff_cmd, 4), fmt_num(b, sizeof b, m->tr_cmd, 4));
    li(h, "engagement pulse: the torque ratio dips to %s at t = %s s, where the efficiency "
          "SR·TR is %s; it then recovers towards 1",
       fmt_num(a, sizeof a, m->tr_dip, 4), fmt_num(b, sizeof b, m->t_eff_dip, 3),
       fmt_num(c, sizeof c, m->eff_dip, 4));
    li(h, "shaft efficiency −T_t·ω_t/(T_p·ω_p) while locked: %s … %s; at the end %s",
       fmt_num(a, sizeof a, m->shaft_locked_min, -1),
       fmt_num(b, sizeof b, m->shaft_locked_max, -1),
       fmt_num(c, sizeof c, m->shaft_end, -1));
    li(h, "converter-internal efficiency SR·TR at the end %s (the torus flow still decays "
          "after locking, so the internal torque split differs slightly from the shafts')",
       fmt_num(a, sizeof a, m->eff_end, 4));
    li(h, "without lock-up: maximum efficiency %s, efficiency at the end %s",
       fmt_num(a, sizeof a, m->open_eff_max, 4),
       fmt_num(b, sizeof b, m->open_eff_end, 4));
    fig_end(h, "fig05_efficiency", "Data: fig04_rig_lockup and fig04_rig_open.");
}

static void report_accel(paper *P, atd_html *h)
{
    const accel_metrics *m = &P->acc;
    static const char *const who[2] = {"with lock-up", "without lock-up"};
    char a[32], b[32], c[32];
    fig_begin(h, "fig07", "Fig. 7 — engine speed and gear", "fig07_engine_speed_gear",
              "engine speed and gear while the throttle ramps from closed to half open: the "
              "gears change 1→2→3→4 by vehicle speed (15, 30, 50 km/h) above 1000 rpm, and the "
              "engine speed drops at every upshift. The paper prints no numbers for this "
              "figure.");
    for (int j = 0; j < 2; j++) {
        char buf[512];
        int len = snprintf(buf, sizeof buf, "%s: ", who[j]);
        for (size_t k = 0; k < m->n_shifts[j] && len > 0 && (size_t)len < sizeof buf; k++) {
            const shift *s = &m->shifts[j][k];
            len += snprintf(buf + len, sizeof buf - (size_t)len,
                            "%s%d→%d at t = %.3f s, %.2f km/h, %.0f rpm", k ? "; " : "",
                            s->from, s->to, s->t_s, s->v_kmh, s->rpm);
        }
        if (m->n_shifts[j] == 0) {
            snprintf(buf + len, sizeof buf - (size_t)len, "no shift");
        }
        atd_html_elem(h, "li", "%s", buf);
    }
    li(h, "highest engine speed %.0f rpm with lock-up, %.0f rpm without", m->rpm_max[0],
       m->rpm_max[1]);
    fig_end(h, "fig07_engine_speed_gear",
            "Data: fig07_accel_lockup and fig07_accel_no_lockup.");

    fig_begin(h, "fig08", "Fig. 8 — lock-up clutch effect on speed ratio",
              "fig08_speed_ratio_lockup",
              "with the lock-up clutch engaged in gears 3 and 4 the pump and turbine rotate as "
              "a rigid body (SR = 1); without it the speed ratio stays below 1.");
    for (size_t k = 0; k < m->n_eng; k++) {
        const engagement *e = &m->eng[k];
        li(h, "gear %d: lock-up commanded at t = %.3f s, locked at t = %s s", e->gear,
           e->t_cmd_s, fmt_num(a, sizeof a, e->t_lock_s, 3));
    }
    if (m->n_eng == 0) {
        li(h, "the lock-up clutch was never commanded");
    }
    li(h, "largest |SR − 1| while locked: %.3g", m->sr_locked_dev);
    li(h, "speed ratio at the end: %.4f with lock-up, %.4f without",
       paper_col(&P->runs[RUN_ACCEL_LOCKUP], "speed_ratio")[P->runs[RUN_ACCEL_LOCKUP].tab.nrows - 1],
       paper_col(&P->runs[RUN_ACCEL_OPEN], "speed_ratio")[P->runs[RUN_ACCEL_OPEN].tab.nrows - 1]);
    fig_end(h, "fig08_speed_ratio_lockup",
            "Data: fig07_accel_lockup and fig07_accel_no_lockup.");

    fig_begin(h, "fig09", "Fig. 9 — lock-up clutch effect on forward velocity",
              "fig09_velocity_lockup",
              "for the same throttle profile the lock-up clutch improves the forward velocity "
              "compared with the clutch-less converter.");
    li(h, "velocity at 10 / 20 / 30 s: %.2f / %.2f / %.2f km/h with lock-up, %.2f / %.2f / "
          "%.2f km/h without", m->v_at[0][0], m->v_at[0][1], m->v_at[0][2], m->v_at[1][0],
       m->v_at[1][1], m->v_at[1][2]);
    li(h, "difference at the end: %+.2f km/h; distance %.1f m against %.1f m (%+.1f m)",
       m->v_end[0] - m->v_end[1], m->dist_end[0], m->dist_end[1],
       m->dist_end[0] - m->dist_end[1]);
    li(h, "the lock-up car is faster from t = %s s to the end",
       fmt_num(a, sizeof a, m->ahead_from_s, 2));
    fig_end(h, "fig09_velocity_lockup", "Data: fig07_accel_lockup and fig07_accel_no_lockup.");

    fig_begin(h, "fig10", "Fig. 10 — lock-up clutch effect on forward acceleration",
              "fig10_acceleration_lockup",
              "there is a sharp acceleration peak when the lock-up clutch engages (it affects "
              "ride comfort).");
    for (size_t k = 0; k < m->n_eng; k++) {
        const engagement *e = &m->eng[k];
        li(h, "gear %d: acceleration %.3f m/s² just before the command, peak %s m/s² at "
              "t = %s s (%s m/s² without lock-up at that time)",
           e->gear, e->a_before, fmt_num(a, sizeof a, e->a_peak, 3),
           fmt_num(b, sizeof b, e->t_peak_s, 3), fmt_num(c, sizeof c, e->a_other, 3));
    }
    if (m->n_eng == 0) {
        li(h, "no engagement: the lock-up clutch was never commanded");
    }
    fig_end(h, "fig10_acceleration_lockup",
            "Data: fig07_accel_lockup and fig07_accel_no_lockup.");
}

static void report_braking(paper *P, atd_html *h)
{
    const braking_metrics *m = &P->brk;
    char a[32], b[32];
    fig_begin(h, "fig11", "Fig. 11 — flow rate and speed ratio, forward and reverse flow",
              "fig11_flow_speed_ratio",
              "after the driver releases the accelerator, the torus flow rate becomes negative "
              "and the speed ratio exceeds one: the converter passes from forward to reverse "
              "flow (the turbine drives the pump).");
    li(h, "throttle snapped shut at t = %s s", fmt_num(a, sizeof a, m->t_snap_s, 3));
    li(h, "flow mode reverse from t = %s s", fmt_num(a, sizeof a, m->t_reverse_s, 3));
    li(h, "minimum flow after the snap %s m³/s at t = %s s",
       fmt_num(a, sizeof a, m->q_min, 5), fmt_num(b, sizeof b, m->t_q_min_s, 3));
    li(h, "maximum speed ratio after the snap %s at t = %s s",
       fmt_num(a, sizeof a, m->sr_max, 4), fmt_num(b, sizeof b, m->t_sr_max_s, 3));
    for (size_t k = 0; k < m->n_downshifts; k++) {
        li(h, "downshift %d→%d at t = %.3f s, %.2f km/h", m->downshifts[k].from,
           m->downshifts[k].to, m->downshifts[k].t_s, m->downshifts[k].v_kmh);
    }
    fig_end(h, "fig11_flow_speed_ratio", "Data: fig11_engine_braking.");

    fig_begin(h, "fig12", "Fig. 12 — engine braking effect on engine speed",
              "fig12_engine_speed_braking",
              "with the engine disconnected (neutral) the engine speed drops sharply; during "
              "engine braking the transmission drives the engine and its speed does not fall "
              "as quickly.");
    li(h, "engine speed at the snap: %.0f rpm in gear, %.0f rpm in neutral", m->rpm_snap[0],
       m->rpm_snap[1]);
    if (isnan(m->t_idle_s[0])) {
        snprintf(b, sizeof b, "not within the run");
    } else {
        snprintf(b, sizeof b, "%.2f s", m->t_idle_s[0]);
    }
    li(h, "time after the snap until the engine is within %.0f %% of idle (%.0f rpm): %s s in "
          "neutral, %s in gear",
       (IDLE_BAND - 1.0) * 100.0, IDLE_BAND * m->idle_rpm,
       fmt_num(a, sizeof a, m->t_idle_s[1], 2), b);
    li(h, "engine speed at 30 / 40 / 50 s: %.0f / %.0f / %.0f rpm in gear, %.0f / %.0f / %.0f "
          "rpm in neutral", m->rpm_at[0][0], m->rpm_at[0][1], m->rpm_at[0][2], m->rpm_at[1][0],
       m->rpm_at[1][1], m->rpm_at[1][2]);
    fig_end(h, "fig12_engine_speed_braking",
            "Data: fig11_engine_braking and fig11_neutral_coast.");

    fig_begin(h, "fig13", "Fig. 13 — engine braking effect on forward velocity",
              "fig13_velocity_braking",
              "engine braking slows the vehicle during coasting compared with neutral, because "
              "part of the kinetic energy turns the powertrain inertias through the reverse "
              "flow; the caption's axis runs to 50 s and about 50 km/h.");
    li(h, "velocity at the snap: %.2f km/h in gear, %.2f km/h in neutral", m->v_snap[0],
       m->v_snap[1]);
    li(h, "velocity at %.0f s: %.2f km/h with engine braking, %.2f km/h in neutral; "
          "difference %.2f km/h",
       paper_t_end(&P->runs[RUN_BRAKING]), m->v_end[0], m->v_end[1], m->v_end[1] - m->v_end[0]);
    fig_end(h, "fig13_velocity_braking", "Data: fig11_engine_braking and fig11_neutral_coast.");
}

static void report_map(paper *P, atd_html *h)
{
    char a[32], b[32];
    const double *tr = atd_table_values(&P->map, "torque_ratio");
    const double *k = atd_table_values(&P->map, "capacity_factor_rpm_sqrtNm");
    fig_begin(h, "converter", "Converter characteristic (steady state)",
              "converter_characteristic",
              "the paper shows no characteristic plot; it states that in the coupling range SR "
              "stays around 0.95 and TR around 1, so the efficiency reaches about 95 %, and "
              "that the coupling point is at about 90 % speed ratio (after Hrovat and Tobler).");
    li(h, "stall (SR = 0): TR = %.4f, K = %.1f rpm/√(N·m) (closed form 1.8286 and 176.1)", tr[0],
       k[0]);
    li(h, "coupling point (stator released) at SR = %s",
       fmt_num(a, sizeof a, P->map_coupling_sr, 3));
    li(h, "no circulation (dead band) for SR %s … %s on this %.3f grid; reverse flow above, "
          "stator free, TR = 1", fmt_num(a, sizeof a, P->map_dead_lo, 3),
       fmt_num(b, sizeof b, P->map_dead_hi, 3), MAP_SR_MAX / (MAP_POINTS - 1));
    fig_end(h, "converter_characteristic",
            "Data: converter_characteristic.csv (atd_converter_steady, "
            "pump at 2000 rpm).");
}

typedef const void *(*group_of)(const atd_scenario *sc);
static const void *g_converter(const atd_scenario *sc) { return &sc->converter; }
static const void *g_lockup(const atd_scenario *sc) { return &sc->lockup; }
static const void *g_engine(const atd_scenario *sc) { return &sc->engine; }
static const void *g_gearbox(const atd_scenario *sc) { return &sc->gearbox; }
static const void *g_vehicle(const atd_scenario *sc) { return &sc->vehicle; }

/* Table of one parameter group; a value that differs between the runs using the group is
 * listed per run. */
static void report_group(paper *P, atd_html *h, const atd_param_table *t, group_of get,
                         int driveline_only, const char *source)
{
    atd_html_elem(h, "h3", "%s (%s)", t->group, source);
    atd_html_raw(h, "<table>\n");
    static const char *const head[] = {"key", "value", "unit", "description"};
    atd_html_row(h, 1, 4, head);
    for (size_t i = 0; i < t->count; i++) {
        const atd_param_desc *d = &t->entries[i];
        char first[256] = "", cur[256], value[1024] = "";
        int differs = 0;
        for (size_t k = 0; k < N_RUNS; k++) {
            const atd_scenario *sc = P->runs[k].sc;
            if (driveline_only && sc->kind != ATD_SCENARIO_DRIVELINE) {
                continue;
            }
            atd_param_value_text(d, get(sc), 6, cur, sizeof cur);
            if (first[0] == '\0') {
                memcpy(first, cur, sizeof first);
            } else if (strcmp(first, cur) != 0) {
                differs = 1;
            }
        }
        if (differs) {
            size_t used = 0;
            for (size_t k = 0; k < N_RUNS && used < sizeof value; k++) {
                const atd_scenario *sc = P->runs[k].sc;
                if (driveline_only && sc->kind != ATD_SCENARIO_DRIVELINE) {
                    continue;
                }
                atd_param_value_text(d, get(sc), 6, cur, sizeof cur);
                int w = snprintf(value + used, sizeof value - used, "%s%s: %s",
                                 used ? "; " : "", sc->name, cur);
                used += w > 0 ? (size_t)w : 0;
            }
        } else {
            snprintf(value, sizeof value, "%s", first);
        }
        const char *cells[4] = {d->key, value, d->unit, d->description};
        atd_html_row(h, 0, 4, cells);
    }
    atd_html_raw(h, "</table>\n");
}

static void report_params(paper *P, atd_html *h)
{
    atd_html_elem(h, "h2", "Parameter sets used");
    atd_html_elem(h, "p", "Values as the runs used them, in the units of the parameter files "
                          "(the program stores SI). Sources: converter, gearbox and vehicle "
                          "from the paper's Tables 1-3; engine, lock-up clutch and shift "
                          "hysteresis are this project's (docs/model.md sections 2-4).");
    report_group(P, h, atd_converter_param_table(), g_converter, 0, "paper Table 1, Honda CR-V");
    report_group(P, h, atd_lockup_param_table(), g_lockup, 0, "ours, docs/model.md section 2");
    report_group(P, h, atd_engine_param_table(), g_engine, 1, "ours, docs/model.md section 3");
    report_group(P, h, atd_gearbox_param_table(), g_gearbox, 1,
                 "paper Tables 2 and 3; downshift speeds ours");
    report_group(P, h, atd_vehicle_param_table(), g_vehicle, 1, "paper Table 3");
}

int paper_write_report(paper *P, char *path, size_t len)
{
    snprintf(path, len, "%s/report.html", P->outdir);
    atd_html *h = atd_html_open(P->ctx, path, "atdrive: reproduction of Adibi Asl et al. 2012",
                                report_css);
    if (h == NULL) {
        return atd_ctx_status(P->ctx);
    }
    atd_html_elem(h, "h1", "Reproduction of the experiments of Adibi Asl, Azad and McPhee, "
                           "SAE 2012, with atdrive %s", atd_version());
    atd_html_elem(h, "p",
                  "\"Modeling Torque Converter Characteristics in Automatic Drivelines: Lock-up "
                  "Clutch and Engine Braking Simulation\". Every figure below was drawn from the "
                  "runs of this command; beside it, what the paper reports and the numbers "
                  "measured from the output rows (interval samples plus one row before and one "
                  "after every event). The scenario definitions are those of docs/model.md "
                  "section 7; the paper gives shapes, not numbers, for most figures, and its "
                  "engine, clutch and shift data are not published, so those are our own "
                  "(docs/validation.md discusses every difference).");
    report_runs(P, h);
    report_rig(P, h);
    report_accel(P, h);
    report_braking(P, h);
    report_map(P, h);
    report_params(P, h);
    atd_html_raw(h, "<footer>");
    atd_html_text(h, "Generated by atdrive %s (atdrive paper%s).", atd_version(),
                  P->mat ? " --format mat" : "");
    atd_html_raw(h, "</footer>\n");
    return atd_html_commit(h);
}
