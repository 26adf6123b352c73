#!/bin/sh
# The engine from maps (docs/model-engine.md, engine from maps): `atdrive engine-map` writes
# the mean-value engine's steady maps; the map engine built from them drives UDDS with a fuel
# within 1 % of the mean-value engine's (measured -0.48 %) and closes its energy audit; bad
# usage and a map scenario given to engine-map are refused.
# usage: sh engine_map.sh ATDRIVE SOURCE_DIR WORK_DIR
set -u
# shellcheck source=../testlib.sh
. "$(dirname "$0")/../testlib.sh"

expect 0 'wrote .*/engine\.vfld' "$cli" engine-map --out "$work/maps"
for f in engine.vfld engine.vmap engine_throttle.csv engine_engine.cfg; do
    check "test -s '$work/maps/$f'" "engine-map did not write $f"
done
check "head -2 '$work/maps/engine.vfld' | grep -q '^engine speed \[rpm\],full load torque \[Nm\],motoring torque \[Nm\]$'" \
    "the .vfld header is not VECTO's"
check "grep -q '^engine speed \[rpm\],torque \[Nm\],fuel consumption \[g/h\]$' '$work/maps/engine.vmap'" \
    "the .vmap header is not VECTO's"
expect 0 'parameter file: engine' "$cli" check "$work/maps/engine_engine.cfg"
expect 0 'wrote .*fig11_neutral_coast\.vmap' "$cli" engine-map \
    "$src/scenarios/fig11_neutral_coast.cfg" --out "$work/maps11" --speeds-rpm 600,6000,10

expect 0 'udds' "$cli" cycle udds --cycles "$src/cycles" --quiet --out "$work/mv"
expect 0 'udds' "$cli" cycle udds --cycles "$src/cycles" --quiet \
    --params "$work/maps/engine_engine.cfg" --out "$work/map"
col() { awk -F, -v name="$2" 'NR == 1 {for (i = 1; i <= NF; i++) if ($i == name) c = i}
                             NR == 2 {print $c}' "$1"; }
mv_kg=$(col "$work/mv/udds_summary.csv" fuel_kg)
map_kg=$(col "$work/map/udds_summary.csv" fuel_kg)
work_J=$(col "$work/map/udds_summary.csv" engine_work_J)
res_J=$(col "$work/map/udds_summary.csv" energy_residual_J)
echo "UDDS fuel: mean-value $mv_kg kg, map engine $map_kg kg; map audit residual $res_J J of $work_J J"
check "awk 'BEGIN {d = $map_kg / $mv_kg - 1; exit !(d < 0.01 && d > -0.01)}'" \
    "UDDS fuel of the map engine $map_kg kg is not within 1 % of the mean-value $mv_kg kg"
check "awk 'BEGIN {r = $res_J; if (r < 0) r = -r; exit !(r < 1e-5 * $work_J)}'" \
    "the map engine's energy audit leaves $res_J J of $work_J J"
check "! cmp -s '$work/mv/udds.csv' '$work/map/udds.csv'" "the map engine run is the mean-value run"

expect 0 'wrote .*/engine\.vmap' "$cli" engine-map --params "$src/params/engine_2l.cfg" \
    --out "$work/maps2l"
check "cmp -s '$work/maps/engine.vfld' '$work/maps2l/engine.vfld' || [ \"\$(tail -n +2 '$work/maps/engine.vfld')\" = \"\$(tail -n +2 '$work/maps2l/engine.vfld')\" ]" \
    "the maps of params/engine_2l.cfg are not the default engine's"
expect 2 'not both' "$cli" engine-map "$src/scenarios/fig11_neutral_coast.cfg" \
    --params "$src/params/engine_2l.cfg" --out "$work/z"
expect 2 'out DIR is required' "$cli" engine-map
expect 2 'speeds-rpm' "$cli" engine-map --out "$work/x" --speeds-rpm 500,400,3
cat > "$work/map_scenario.cfg" <<CFG
name = "m";
kind = "driveline";
duration_s = 1.0;
engine = {
  model = "map";
  full_load = "$work/maps/engine.vfld";
  fuel_map = "$work/maps/engine.vmap";
  throttle_map = "$work/maps/engine_throttle.csv";
};
driveline = { start = "idle_drive"; throttle_deg = 0.0; };
CFG
expect 1 'writes the maps of the mean-value engine' "$cli" engine-map "$work/map_scenario.cfg" \
    --out "$work/y"
expect 0 'ok|valid|driveline' "$cli" check "$work/map_scenario.cfg"
# The same engine through the scenario's parameters reference: the same run, byte for byte.
cat > "$work/tipin_own.cfg" <<CFG
name = "tipin";
kind = "driveline";
duration_s = 8.0;
output_interval_s = 0.05;
engine = {
  model = "map";
  full_load = "$work/maps/engine.vfld";
  fuel_map = "$work/maps/engine.vmap";
  throttle_map = "$work/maps/engine_throttle.csv";
  idle_torque_range_Nm = $(awk -F'= ' '/idle_torque_range_Nm/ {sub(";", "", $2); print $2}' "$work/maps/engine_engine.cfg");
};
driveline = {
  start = "idle_drive";
  throttle = { time_s = [0.0, 1.0, 1.5, 5.0, 5.2]; angle_deg = [0.0, 0.0, 30.0, 30.0, 0.0]; };
};
CFG
cat > "$work/tipin_ref.cfg" <<CFG
name = "tipin";
kind = "driveline";
duration_s = 8.0;
output_interval_s = 0.05;
parameters = { engine = "$work/maps/engine_engine.cfg"; };
driveline = {
  start = "idle_drive";
  throttle = { time_s = [0.0, 1.0, 1.5, 5.0, 5.2]; angle_deg = [0.0, 0.0, 30.0, 30.0, 0.0]; };
};
CFG
expect 0 'tipin' "$cli" run "$work/tipin_own.cfg" --out "$work/own"
expect 0 'tipin' "$cli" run "$work/tipin_ref.cfg" --out "$work/ref"
check "cmp -s '$work/own/tipin.csv' '$work/ref/tipin.csv'" \
    "the map engine through parameters.engine runs differently from the scenario's own group"
cat > "$work/missing.cfg" <<CFG
engine = { model = "map"; full_load = "$work/maps/engine.vfld"; };
CFG
expect 1 'missing.cfg:1: .*fuel_map' "$cli" check "$work/missing.cfg"
cat > "$work/nomodel.cfg" <<CFG
engine = { full_load = "$work/maps/engine.vfld"; };
CFG
expect 1 'need model = "map"' "$cli" check "$work/nomodel.cfg"
finish
