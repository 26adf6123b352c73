#!/bin/sh
# The study of docs/studies/table-vs-dynamic.md: the paper's driveline and rig scenarios with the
# dynamic converter and with the table converter made from the dynamic converter's own
# steady characteristic (`atdrive map --export csv`, SR 0 to 2 in steps of 0.005), without a
# lag, with a lag of 0.02 s and with one of 0.1 s (the stand's turbine-torque time constant,
# docs/converter-workbench.md), compared on the 10 ms output grid (the rig's on 1 ms).
#
# usage: docs/studies/table_vs_dynamic.sh ATDRIVE OUTDIR
#   ATDRIVE  the built atdrive (build/atdrive)
#   OUTDIR   where the table, the scenarios, the runs and the results go (created)
#
# OUTDIR/table_vs_dynamic.csv: one row a value, columns scenario, variant (table_lag0,
# table_lag0.02, table_lag0.1, or dynamic for its own values), metric, value. Metrics:
#   QTY_max, QTY_rms over the whole run and QTY_max_W, QTY_rms_W over the scenario's
#   windows W = transient and settled (below), of the difference table - dynamic of QTY =
#   engine_speed_rpm, turbine_speed_rpm, engine_torque_Nm, turbine_torque_Nm (the converter
#   with the lock-up clutch), vehicle_speed_kmh;
#   final_QTY (the value at the end, the variant's own) for vehicle_speed_kmh, fuel_used_kg,
#   fluid_loss_J, slip_loss_J, engine_work_J, distance_m, energy_residual_J, and
#   fuel_diff_pct, fluid_loss_diff_pct (to the dynamic run);
#   lock1_s, lock2_s (the first two lock-ups), shift1_s .. shift3_s (gear changes),
#   coast_s (the first time after 24 s that the pump torque turns negative: engine braking
#   through the converter), min_pump_torque_Nm (after 24 s).
# For the rig scenarios fig04_rig_lockup and fig04_rig_open the metrics of compare_rig below.
# And for the drive cycles UDDS, HWFET, US06 and WLTC 3b (scenario cycle_NAME, the driver
# following the trace), final_QTY of fuel_used_kg, fluid_loss_J, slip_loss_J, engine_work_J,
# distance_m for dynamic and table_lag0, and fuel_diff_pct, fluid_loss_diff_pct.
set -eu

if [ $# -ne 2 ]; then
    echo "usage: $0 ATDRIVE OUTDIR" >&2
    exit 2
fi
bin=$1
out=$2
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
if [ ! -x "$bin" ]; then
    echo "$0: $bin: not an executable" >&2
    exit 2
fi
mkdir -p "$out/runs"
"$bin" map --export csv --sr-max 2 --sr-step 0.005 --out "$out/crv_table.csv"

# variant SCENARIO NAME [LAG]: the paper's scenario file with absolute parameter paths and,
# with LAG, the table converter.
variant() {
    f=$out/$2_$1.cfg
    sed -e "s|\"\.\./params/|\"$root/params/|" -e "s|^name = \"$1\"|name = \"$2_$1\"|" \
        "$root/scenarios/$1.cfg" > "$f"
    if [ $# -ge 3 ]; then
        printf 'converter = { model = "table"; table = "crv_table.csv"; lag_s = %s; };\n' "$3" >> "$f"
    fi
    "$bin" run "$f" --out "$out/runs" --quiet
}

# compare SCENARIO VARIANT T0 T1 S0 S1: the metrics of OUTDIR/runs/VARIANT_SCENARIO.csv
# against the dynamic run, with the transient window [T0, T1] and the settled one [S0, S1].
compare() {
    awk -F, -v sc="$1" -v va="$2" -v t0="$3" -v t1="$4" -v s0="$5" -v s1="$6" '
    function grid(t,  k) { k = t * 100; return (k - int(k + 0.5) < 1e-7 && int(k + 0.5) - k < 1e-7) ? int(k + 0.5) : -1 }
    function abs(x) { return x < 0 ? -x : x }
    FNR == 1 { file++; for (i = 1; i <= NF; i++) col[file, $i] = i; next }
    {
        t = $(col[file, "time_s"])
        k = grid(t)
        for (q = 1; q <= nq; q++) {
            x = $(col[file, qty[q]]) * scale[q]
            if (k >= 0) v[file, q, k] = x
        }
        if (k >= 0) { tk[k] = t; if (k > kmax) kmax = k }
        for (f = 1; f <= nf; f++) last[file, f] = $(col[file, fin[f]])
        ls = $(col[file, "lockup_state"]); g = $(col[file, "gear"]); tp = $(col[file, "pump_torque_Nm"])
        if (ls == 2 && prev_ls[file] != 2 && nlock[file] < 2) lock[file, ++nlock[file]] = t
        if (FNR > 2 && g != prev_g[file] && nshift[file] < 3) shift[file, ++nshift[file]] = t
        if (t > 24 && tp < 0 && !(file in coast)) coast[file] = t
        if (t > 24 && (!((file) in minp) || tp < minp[file])) minp[file] = tp
        prev_ls[file] = ls; prev_g[file] = g
    }
    BEGIN {
        nq = split("engine_speed_rpm turbine_speed_rad_s engine_torque_Nm turbine_torque_Nm vehicle_speed_kmh", qty, " ")
        split("engine_speed_rpm turbine_speed_rpm engine_torque_Nm turbine_torque_Nm vehicle_speed_kmh", qname, " ")
        for (q = 1; q <= nq; q++) scale[q] = 1
        scale[2] = 30 / 3.14159265358979323846
        nf = split("vehicle_speed_kmh fuel_used_kg fluid_loss_J slip_loss_J engine_work_J distance_m energy_residual_J", fin, " ")
        split("all transient settled", wname, " ")
        kmax = -1
    }
    END {
        for (q = 1; q <= nq; q++) {
            for (w = 1; w <= 3; w++) { mx[w] = 0; ss[w] = 0; n[w] = 0 }
            for (k = 0; k <= kmax; k++) {
                if (!((1, q, k) in v) || !((2, q, k) in v)) continue
                d = v[2, q, k] - v[1, q, k]
                for (w = 1; w <= 3; w++) {
                    if (w == 2 && (tk[k] < t0 - 1e-9 || tk[k] > t1 + 1e-9)) continue
                    if (w == 3 && (tk[k] < s0 - 1e-9 || tk[k] > s1 + 1e-9)) continue
                    if (abs(d) > mx[w]) mx[w] = abs(d)
                    ss[w] += d * d; n[w]++
                }
            }
            for (w = 1; w <= 3; w++) {
                sfx = w == 1 ? "" : "_" wname[w]
                printf "%s,%s,%s_max%s,%.6g\n", sc, va, qname[q], sfx, mx[w]
                printf "%s,%s,%s_rms%s,%.6g\n", sc, va, qname[q], sfx, n[w] ? sqrt(ss[w] / n[w]) : 0
            }
        }
        for (file = 1; file <= 2; file++) {
            name = file == 1 ? "dynamic" : va
            if (file == 1 && va != "table_lag0") continue
            for (f = 1; f <= nf; f++) printf "%s,%s,final_%s,%.9g\n", sc, name, fin[f], last[file, f]
            for (i = 1; i <= 2; i++) printf "%s,%s,lock%d_s,%s\n", sc, name, i, (file, i) in lock ? sprintf("%.4f", lock[file, i]) : ""
            for (i = 1; i <= 3; i++) printf "%s,%s,shift%d_s,%s\n", sc, name, i, (file, i) in shift ? sprintf("%.4f", shift[file, i]) : ""
            printf "%s,%s,coast_s,%s\n", sc, name, (file in coast) ? sprintf("%.4f", coast[file]) : ""
            printf "%s,%s,min_pump_torque_Nm,%s\n", sc, name, (file in minp) ? sprintf("%.4f", minp[file]) : ""
        }
        printf "%s,%s,fuel_diff_pct,%.4f\n", sc, va, 100 * (last[2, 2] - last[1, 2]) / last[1, 2]
        printf "%s,%s,fluid_loss_diff_pct,%.4f\n", sc, va, 100 * (last[2, 3] - last[1, 3]) / last[1, 3]
    }' "$out/runs/dynamic_$1.csv" "$out/runs/$2_$1.csv"
}

csv=$out/table_vs_dynamic.csv
echo "scenario,variant,metric,value" > "$csv.tmp"
# scenario, transient window, settled window [s]
while read -r sc t0 t1 s0 s1; do
    variant "$sc" dynamic
    variant "$sc" table_lag0 0
    variant "$sc" table_lag0.02 0.02
    variant "$sc" table_lag0.1 0.1
    for va in table_lag0 table_lag0.02 table_lag0.1; do
        compare "$sc" "$va" "$t0" "$t1" "$s0" "$s1" >> "$csv.tmp"
    done
done <<EOF
fig07_accel_lockup 0 5 27 30
fig07_accel_no_lockup 0 5 25 30
fig11_engine_braking 24 27 40 50
fig11_neutral_coast 24 27 40 50
EOF
# The rig (paper Figs. 3-5): the lock-up at SR 0.90 and the open converter, on the 1 ms grid.
# Metrics: pump_speed_rpm_max, _rms and turbine_torque_Nm_max, _rms of the difference; and each
# variant's trigger_s (the clutch commanded), lock_s (locked), pump_speed_at_lock_rpm,
# min_torque_ratio (the dip between the command and 0.3 s after locking), final_pump_speed_rpm,
# final_fluid_loss_J, final_energy_residual_J.
compare_rig() {
    awk -F, -v sc="$1" -v va="$2" '
    function abs(x) { return x < 0 ? -x : x }
    FNR == 1 { file++; for (i = 1; i <= NF; i++) col[file, $i] = i; next }
    {
        t = $(col[file, "time_s"]); k = t * 1000; ki = int(k + 0.5)
        wp = $(col[file, "pump_speed_rad_s"]) * 30 / 3.14159265358979323846
        tt = $(col[file, "turbine_torque_Nm"]); ls = $(col[file, "lockup_state"])
        if (abs(k - ki) < 1e-6) { w[file, ki] = wp; q[file, ki] = tt; if (ki > kmax) kmax = ki }
        if (ls >= 1 && !((file) in trig)) trig[file] = t
        if (ls == 2 && !((file) in lock)) { lock[file] = t; wlock[file] = wp }
        tr = $(col[file, "torque_ratio"])
        if ((file in trig) && (!(file in lock) || t <= lock[file] + 0.3) && tr != "" && tr != "nan" &&
            (!(file in mintr) || tr + 0 < mintr[file])) mintr[file] = tr + 0
        last_w[file] = wp; last_f[file] = $(col[file, "fluid_loss_J"]); last_r[file] = $(col[file, "energy_residual_J"])
    }
    END {
        mw = mq = sw = sq = n = 0
        for (k = 0; k <= kmax; k++) {
            if (!((1, k) in w) || !((2, k) in w)) continue
            d = w[2, k] - w[1, k]; e = q[2, k] - q[1, k]
            if (abs(d) > mw) mw = abs(d)
            if (abs(e) > mq) mq = abs(e)
            sw += d * d; sq += e * e; n++
        }
        printf "%s,%s,pump_speed_rpm_max,%.6g\n%s,%s,pump_speed_rpm_rms,%.6g\n", sc, va, mw, sc, va, sqrt(sw / n)
        printf "%s,%s,turbine_torque_Nm_max,%.6g\n%s,%s,turbine_torque_Nm_rms,%.6g\n", sc, va, mq, sc, va, sqrt(sq / n)
        for (file = 1; file <= 2; file++) {
            name = file == 1 ? "dynamic" : va
            if (file == 1 && va != "table_lag0") continue
            printf "%s,%s,trigger_s,%s\n", sc, name, (file in trig) ? sprintf("%.4f", trig[file]) : ""
            printf "%s,%s,lock_s,%s\n", sc, name, (file in lock) ? sprintf("%.4f", lock[file]) : ""
            printf "%s,%s,pump_speed_at_lock_rpm,%s\n", sc, name, (file in lock) ? sprintf("%.2f", wlock[file]) : ""
            printf "%s,%s,min_torque_ratio,%s\n", sc, name, (file in mintr) ? sprintf("%.4f", mintr[file]) : ""
            printf "%s,%s,final_pump_speed_rpm,%.2f\n", sc, name, last_w[file]
            printf "%s,%s,final_fluid_loss_J,%.6g\n", sc, name, last_f[file]
            printf "%s,%s,final_energy_residual_J,%.6g\n", sc, name, last_r[file]
        }
    }' "$out/runs/dynamic_$1.csv" "$out/runs/$2_$1.csv"
}
for sc in fig04_rig_lockup fig04_rig_open; do
    variant "$sc" dynamic
    variant "$sc" table_lag0 0
    variant "$sc" table_lag0.02 0.02
    variant "$sc" table_lag0.1 0.1
    for va in table_lag0 table_lag0.02 table_lag0.1; do
        compare_rig "$sc" "$va" >> "$csv.tmp"
    done
done

# The drive cycles (the driver follows the trace; the paper's car and schedule): fuel and
# losses over the whole cycle, dynamic against the table without a lag.
for cy in udds hwfet us06 wltc_3b; do
    for va in dynamic table_lag0; do
        f=$out/${va}_cycle_$cy.cfg
        printf 'name = "%s_cycle_%s";\nkind = "driveline";\noutput_interval_s = 0.1;\ndriveline = { cycle = "%s/cycles/%s.csv"; };\n' \
            "$va" "$cy" "$root" "$cy" > "$f"
        if [ "$va" = table_lag0 ]; then
            printf 'converter = { model = "table"; table = "crv_table.csv"; };\n' >> "$f"
        fi
        "$bin" run "$f" --out "$out/runs" --quiet
    done
    awk -F, -v sc="cycle_$cy" '
    FNR == 1 { file++; for (i = 1; i <= NF; i++) col[file, $i] = i; next }
    { for (k = 1; k <= nk; k++) last[file, k] = $(col[file, key[k]]) }
    BEGIN { nk = split("fuel_used_kg fluid_loss_J slip_loss_J engine_work_J distance_m", key, " ") }
    END {
        for (file = 1; file <= 2; file++)
            for (k = 1; k <= nk; k++)
                printf "%s,%s,final_%s,%.9g\n", sc, file == 1 ? "dynamic" : "table_lag0", key[k], last[file, k]
        printf "%s,table_lag0,fuel_diff_pct,%.4f\n", sc, 100 * (last[2, 1] - last[1, 1]) / last[1, 1]
        printf "%s,table_lag0,fluid_loss_diff_pct,%.4f\n", sc, 100 * (last[2, 2] - last[1, 2]) / last[1, 2]
    }' "$out/runs/dynamic_cycle_$cy.csv" "$out/runs/table_lag0_cycle_$cy.csv" >> "$csv.tmp"
done
mv "$csv.tmp" "$csv"
echo "$csv"
