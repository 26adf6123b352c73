/* Lock-up clutch capacity (model.md section 2): mu*N*r_m*A*dp = 327.9 N m with the defaults,
 * a linear ramp over ramp_time_s after the command, nothing before it; gearbox defaults
 * (paper Table 2) and their validation. */
#include <math.h>

#include "atdrive/atdrive.h"
#include "test_util.h"

int main(void)
{
    atd_lockup_params lu;
    atd_lockup_params_default(&lu);
    double full = 0.12 * 2.0 * 0.110 * 0.0207 * 6.0e5;
    ATD_CHECK_CLOSE(atd_lockup_full_capacity(&lu), full, 1e-12, 0.0);
    ATD_CHECK_CLOSE(atd_lockup_full_capacity(&lu), 328.0, 5e-4, 0.0);
    ATD_CHECK(atd_lockup_capacity(&lu, -0.01) == 0.0);
    ATD_CHECK(atd_lockup_capacity(&lu, 0.0) == 0.0);
    ATD_CHECK_CLOSE(atd_lockup_capacity(&lu, 0.125), 0.25 * full, 1e-12, 0.0);
    ATD_CHECK_CLOSE(atd_lockup_capacity(&lu, 0.4), 0.8 * full, 1e-12, 0.0);
    ATD_CHECK(atd_lockup_capacity(&lu, 0.5) == atd_lockup_full_capacity(&lu));
    ATD_CHECK(atd_lockup_capacity(&lu, 7.3) == atd_lockup_full_capacity(&lu));
    lu.ramp_time_s = 0.0;
    ATD_CHECK(atd_lockup_capacity(&lu, 1e-9) == atd_lockup_full_capacity(&lu));

    atd_gearbox_params gb;
    atd_gearbox_params_default(&gb);
    atd_ctx *ctx = atd_ctx_create();
    ATD_CHECK_STATUS(atd_gearbox_params_validate(ctx, &gb), ATD_OK);
    ATD_CHECK(gb.n_gears == 4 && gb.ratio[0] == 2.8 && gb.ratio[3] == 0.8);
    ATD_CHECK(gb.efficiency[0] == 0.94 && gb.efficiency[2] == 1.0 && gb.efficiency[3] == 0.98);
    ATD_CHECK(gb.final_drive_ratio == 3.64);
    ATD_CHECK_CLOSE(gb.upshift_speed_m_s[2] * 3.6, 50.0, 1e-12, 0.0);
    ATD_CHECK_CLOSE(gb.upshift_min_engine_speed_rad_s * 30.0 / 3.14159265358979323846, 1000.0,
                    1e-12, 0.0);
    gb.downshift_speed_m_s[1] = gb.upshift_speed_m_s[1];
    ATD_CHECK_STATUS(atd_gearbox_params_validate(ctx, &gb), ATD_ERR_RANGE);

    atd_vehicle_params vp;
    atd_vehicle_params_default(&vp);
    ATD_CHECK_STATUS(atd_vehicle_params_validate(ctx, &vp), ATD_OK);
    vp.tyre_radius_m = 0.0;
    ATD_CHECK_STATUS(atd_vehicle_params_validate(ctx, &vp), ATD_ERR_RANGE);
    atd_ctx_destroy(ctx);
    ATD_TEST_END();
}
