/* The steady maps of a mean-value engine in the form of the engine from maps
 * (atd_engine_map_from_engine, what `atdrive engine-map` writes): its steady states
 * (engine.c) at the nodes of the tables (engine_map.c). docs/model-engine.md, "engine from
 * maps". */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "atdrive/engine.h"
#include "atdrive/status.h"
#include "core/params_internal.h"

/* ---- The steady maps of a mean-value engine ------------------------------------------- */

/* Throttle nodes [deg] of the exported throttle map: dense where the torque rises fast. */
static const double export_throttle_deg[] = {0.0,  1.0,  2.0,  3.0,  4.0,  5.0,  6.0,
                                             7.0,  8.0,  10.0, 12.0, 14.0, 16.0, 18.0,
                                             20.0, 23.0, 26.0, 30.0, 35.0, 40.0, 50.0,
                                             60.0, 75.0, 90.0};
#define N_EXPORT_THROTTLE (sizeof export_throttle_deg / sizeof export_throttle_deg[0])

int atd_engine_map_from_engine(atd_ctx *ctx, const atd_engine *eng, double speed_min_rpm,
                               double speed_max_rpm, size_t n_speeds, atd_engine_map *m)
{
    if (eng == NULL || m == NULL || eng->map != NULL) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "atd_engine_map_from_engine: needs a mean-value engine and a map");
    }
    if (n_speeds < 2 || n_speeds > ATD_EMAP_SPEEDS_MAX ||
        n_speeds * (N_EXPORT_THROTTLE + 1) > ATD_EMAP_POINTS_MAX || !isfinite(speed_max_rpm) ||
        !(speed_min_rpm * ATD_RPM >= eng->p.min_speed_rad_s) ||
        !(speed_max_rpm > speed_min_rpm)) {
        return atd_ctx_error(ctx, ATD_ERR_RANGE,
                             "atd_engine_map_from_engine: %zu speeds from %.6g to %.6g rpm; "
                             "allowed 2 to %d speeds, increasing, from "
                             "engine.min_speed_rad_s = %.6g rad/s",
                             n_speeds, speed_min_rpm, speed_max_rpm, ATD_EMAP_SPEEDS_MAX,
                             eng->p.min_speed_rad_s);
    }
    atd_engine_map_default(m);
    m->model = ATD_ENGINE_MAP;
    m->n_full_load = n_speeds;
    m->fuel.n_speeds = m->throttle.n_speeds = n_speeds;
    double x[ATD_ENG_NX];
    atd_engine_out o;
    size_t kf = 0;
    size_t kt = 0;
    for (size_t i = 0; i < n_speeds; i++) {
        /* Evenly in rpm, so that round speeds in rpm stay round in the files. */
        double n_rpm = speed_min_rpm + (speed_max_rpm - speed_min_rpm) * (double)i /
                                           (double)(n_speeds - 1);
        double w = n_rpm * ATD_RPM;
        m->fl_speed_rad_s[i] = m->fuel.speed_rad_s[i] = m->throttle.speed_rad_s[i] = w;
        /* Motoring: closed throttle in the fuel cut, the idle valve at the dash-pot (as the
         * ECU holds it there). */
        int rc = atd_engine_steady_at_speed(ctx, eng, 0.0, w, 1, eng->p.dashpot_valve, x, &o);
        if (rc != ATD_OK) {
            return rc;
        }
        double mot = o.torque_Nm;
        m->fl_motoring_Nm[i] = mot;
        m->throttle.row_start[i] = kt;
        m->fuel.row_start[i] = kf;
        double t_fired[N_EXPORT_THROTTLE] = {0.0};
        double f_fired[N_EXPORT_THROTTLE] = {0.0};
        for (size_t j = 0; j < N_EXPORT_THROTTLE; j++) {
            rc = atd_engine_steady_at_speed(ctx, eng, export_throttle_deg[j], w, 0, 0.0, x, &o);
            if (rc != ATD_OK) {
                return rc;
            }
            if (j > 0 && !(o.torque_Nm > t_fired[j - 1])) {
                return atd_ctx_error(ctx, ATD_ERR_NO_STEADY_STATE,
                                     "engine map: at %.6g rpm the steady torque %.9g N m at "
                                     "%.6g deg does not rise on %.9g N m at %.6g deg; the "
                                     "map engine needs the torque to rise with the throttle",
                                     w / ATD_RPM, o.torque_Nm, export_throttle_deg[j],
                                     t_fired[j - 1], export_throttle_deg[j - 1]);
            }
            t_fired[j] = o.torque_Nm;
            f_fired[j] = o.injected_fuel_kg_s;
            m->throttle.y[kt] = export_throttle_deg[j];
            m->throttle.z[kt++] = o.torque_Nm;
        }
        m->fl_torque_Nm[i] = t_fired[N_EXPORT_THROTTLE - 1];
        /* The fuel map's torques are the throttle map's, so that both agree exactly at the
         * throttle map's nodes; below the lowest fired torque (reached only on the way to
         * the motoring torque in a fuel cut, which burns nothing) the map holds the fuel of
         * the lowest fired point, down to the motoring torque. */
        if (mot < t_fired[0]) {
            m->fuel.y[kf] = mot;
            m->fuel.z[kf++] = f_fired[0];
        }
        for (size_t j = 0; j < N_EXPORT_THROTTLE; j++) {
            m->fuel.y[kf] = t_fired[j];
            m->fuel.z[kf++] = f_fired[j];
        }
    }
    m->throttle.row_start[n_speeds] = kt;
    m->fuel.row_start[n_speeds] = kf;
    /* The idle controller's authority: the torque the fully open valve adds at idle speed. */
    int rc = atd_engine_steady_at_speed(ctx, eng, 0.0, eng->p.idle_speed_rad_s, 0, 1.0, x, &o);
    if (rc != ATD_OK) {
        return rc;
    }
    double t_open = o.torque_Nm;
    rc = atd_engine_steady_at_speed(ctx, eng, 0.0, eng->p.idle_speed_rad_s, 0, 0.0, x, &o);
    if (rc != ATD_OK) {
        return rc;
    }
    m->idle_torque_range_Nm = t_open - o.torque_Nm;
    snprintf(m->full_load_file, sizeof m->full_load_file, "%s", "(mean-value engine)");
    snprintf(m->fuel_map_file, sizeof m->fuel_map_file, "%s", "(mean-value engine)");
    snprintf(m->throttle_map_file, sizeof m->throttle_map_file, "%s", "(mean-value engine)");
    return atd_engine_map_validate(ctx, m);
}
