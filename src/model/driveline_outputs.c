/* The automatic driveline's energy audit and output columns (DL_OUTPUTS of
 * driveline_internal.h), from the evaluation of driveline.c. */
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/status.h"
#include "model/driveline_internal.h"
#include "model/rules.h"

int dl_audit(void *self, double t, const double *x, atd_energy_audit *a)
{
    driveline *d = self;
    (void)t;
    double v[ATD_V_MAX];
    atd_mech_physical(&d->mech, x, v);
    a->input_J = x[DX_E_ENGINE];
    a->n_terms = 8;
    a->terms[0] = (atd_audit_term){"kinetic_energy_change_J",
                                   atd_mech_kinetic_energy(&d->mech, v) - d->kinetic0_J};
    a->terms[1] = (atd_audit_term){"fluid_loss_J", x[DX_E_FLUID]};
    a->terms[2] = (atd_audit_term){"slip_loss_J", x[DX_E_SLIP]};
    a->terms[3] = (atd_audit_term){"gearbox_loss_J", x[DX_E_GEAR]};
    a->terms[4] = (atd_audit_term){"shift_loss_J", d->shift_loss_J};
    a->terms[5] = (atd_audit_term){"road_loss_J", x[DX_E_ROAD]};
    a->terms[6] = (atd_audit_term){"brake_work_J", x[DX_E_BRAKE]};
    a->terms[7] = (atd_audit_term){"event_loss_J", d->event_loss_J};
    if (d->has_grade) {
        a->terms[a->n_terms++] = (atd_audit_term){"potential_energy_J", x[d->ix_grade]};
    }
    if (d->has_losses) {
        a->terms[a->n_terms++] = (atd_audit_term){"accessory_work_J", x[d->ix_accessory]};
        a->terms[a->n_terms++] = (atd_audit_term){"oil_pump_loss_J", x[d->ix_oil_pump]};
    }
    atd_cpl_audit_finish(a);
    return 0;
}

int dl_outputs_fn(void *self, double t, const double *x, double *y)
{
    driveline *d = self;
    const dl_eval *e = dl_evaluation_at(d, t, x);
    const double *v = e->v;
    atd_cpl_out co;
    atd_cpl_outputs(&d->tc, &d->mech, v, e->dv, e->lambda, &e->fl, e->capacity_Nm, &co);
    double r = d->s.vehicle.tyre_radius_m;
    atd_energy_audit a;
    dl_audit(d, t, x, &a);
    y[DY_TIME] = t;
    y[DY_THROTTLE] = e->throttle_deg;
    y[DY_WE] = v[ATD_V_P];
    y[DY_NE] = v[ATD_V_P] * 30.0 / 3.14159265358979323846;
    y[DY_TE] = e->eo.torque_Nm;
    y[DY_PM] = x[DX_ENG + ATD_ENG_X_MANIFOLD_PRESSURE];
    y[DY_FUEL_RATE] = e->eo.injected_fuel_kg_s;
    y[DY_FUEL_USED] = x[DX_ENG + ATD_ENG_X_FUEL_USED];
    y[DY_LAMBDA] = e->eo.lambda;
    y[DY_FUEL_CUT] = d->em.fuel_cut ? 1.0 : d->em.rev_cut ? 2.0 : 0.0;
    y[DY_ISC] = e->eo.isc_valve;
    y[DY_AIR] = e->eo.port_flow_kg_s;
    y[DY_POWER] = e->eo.torque_Nm * v[ATD_V_P];
    y[DY_WT] = v[ATD_V_T];
    y[DY_WS] = v[ATD_V_S];
    y[DY_Q] = v[ATD_V_Q];
    y[DY_TP] = co.pump_Nm;
    y[DY_TT] = co.turbine_Nm;
    y[DY_SR] = co.speed_ratio;
    y[DY_TR] = co.torque_ratio;
    y[DY_EFF] = co.speed_ratio * co.torque_ratio;
    y[DY_STATOR_HELD] = d->mech.active[ATD_CON_STATOR];
    /* The table converter has no flow: its flow mode is the direction of its pump torque. */
    y[DY_FLOW_MODE] = d->table ? (co.pump_Nm - co.clutch_Nm > 0.0   ? 1.0
                                  : co.pump_Nm - co.clutch_Nm < 0.0 ? -1.0
                                                                    : 0.0)
                      : d->mech.active[ATD_CON_FLOW] ? 0.0
                                                     : (double)d->mech.flow;
    y[DY_LOCKUP] = (double)d->mech.lock;
    y[DY_TC] = co.clutch_Nm;
    y[DY_GEAR] = !d->drive ? 0 : d->reverse ? -1 : d->gear;
    y[DY_SELECTOR] = d->drive ? d->selector_pos : 0.0;
    y[DY_TGB] = d->mech.active[ATD_CON_GEAR] ? e->lambda[ATD_CON_GEAR] : 0.0;
    y[DY_V] = r * v[ATD_V_W];
    y[DY_VKMH] = 3.6 * r * v[ATD_V_W];
    y[DY_ACC] = r * e->dv[ATD_V_W];
    y[DY_DIST] = x[DX_DIST];
    y[DY_E_ENG] = a.input_J;
    for (size_t i = 0; i < 7; i++) {
        y[DY_E_KIN + i] = a.terms[i].value_J;
    }
    y[DY_E_SLIP] += a.terms[7].value_J;
    y[DY_RESIDUAL] = a.residual_J;
    if (d->has_driver) {
        y[DY_VREF] = 3.6 * e->v_ref_m_s;
        y[DY_BRAKE] = e->brake_cmd_Nm;
        y[DY_DEMAND] = e->demand_N;
        y[DY_INTEGRAL] = x[d->ix_driver];
        y[DY_GRADE] = e->grade;
        y[DY_E_POT] = d->has_grade ? x[d->ix_grade] : 0.0;
    }
    return 0;
}
