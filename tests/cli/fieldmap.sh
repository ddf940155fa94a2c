#!/usr/bin/env bash
# Field maps from COMSOL exports (docs/magnetics.md, "Field maps from COMSOL"):
#   - `magsep check` prints what each map holds (grid, extent, spacing, B/H and units, NaN and
#     filled points), for the example export (the wire's own field inside, filled through the
#     magnetic wall) and for a fluid-only export (NaN inside, filled as a found region);
#   - a map that does not cover the DEM domain: a warning in check (an error with outside:
#     flag), and in a run a warning with the count and the counts in summary.json;
#   - bad values of the new keys give FILE:LINE:COL messages.
. "$(dirname "$0")/lib.sh"
cd "$WORK"
EX="$MS_SOURCE_DIR/examples"

# 1. the example: 81 x 61 points every 50 um, B in T, 317 grid points inside the wire
run_cli ex check "$EX/single-wire-comsol.yaml"
expect_rc 0 "check the example"
contains ex.out "field map $EX/fieldmaps/wire-comsol.txt:" "the map's file"
contains ex.out "2-D grid 81 x 61 = 4941 points (extruded along z), spacing 5e-05 x 5e-05 m" "grid size and spacing"
contains ex.out "extent x [0, 0.004] m, y [0, 0.003] m" "extent"
contains ex.out "B in T (converted with H = B / mu_f); coordinates in mm" "quantity and units"
# the number of grid points inside the wire, counted here independently of magsep
n_in=$("$PY" -c '
import math
print(sum(1 for j in range(61) for i in range(81) if math.hypot(i * 5e-5 - 1.5e-3, j * 5e-5 - 1.5e-3) < 5e-4 * (1 + 1e-6)))')
contains ex.out "NaN points 0, filled $n_in (slurry field continued into 1 body)" "filled points ($n_in inside the wire)"

# 2. a fluid-only export: NaN inside the wire. With the magnetic wall its grid points are filled
#    (those on the surface, r = a, too); without walls the NaN region is found by itself.
mkdir -p fieldmaps
"$PY" "$MS_SOURCE_DIR/tools/make_wire_comsol.py" --nan > fieldmaps/wire-comsol.txt
n_nan=$(grep -c NaN fieldmaps/wire-comsol.txt)
cp "$EX/single-wire-comsol.yaml" nan.yaml
run_cli nan check nan.yaml
expect_rc 0 "check the NaN export"
contains nan.out "NaN points $n_nan, filled $n_in (slurry field continued into 1 body)" "NaN points counted, the wall's points filled"
sed -e '/solver: analytic/d' -e '/flow: {type: cylinder-potential/d' -e '/^walls:/d' -e '/name: wire, material: steel/d' \
    -e '/radius: 5.0e-4, magnetic: true}/d' nan.yaml > nan_nowall.yaml
run_cli nanw check nan_nowall.yaml
expect_rc 0 "check the NaN export without walls"
contains nanw.out "NaN points $n_nan, filled $n_nan (slurry field continued into 1 body)" "the NaN region found and filled"
sed -e 's/    inside: slurry .*/    inside: body/' nan.yaml > nan_body.yaml
run_cli nanb check nan_body.yaml
expect_rc 2 "NaN with inside: body"
contains nanb.err "grid points hold NaN" "NaN refused with inside: body"
contains nanb.err "nan_body.yaml:" "the message names the case file"

# 3. a domain twice the map's size: warned in check; an error with outside: flag
sed -e 's/  max: \[4.0e-3, 3.0e-3, 2.0e-4\]/  max: [8.0e-3, 6.0e-3, 2.0e-4]/' \
    -e 's/region: {type: box, min: \[5.0e-5, 5.0e-4, 0.0\], max: \[3.0e-4, 2.5e-3, 2.0e-4\]}/region: {type: box, min: [1.0e-4, 1.0e-4, 0.0], max: [7.9e-3, 5.9e-3, 2.0e-4]}/' \
    -e 's/    outside: clamp .*/    outside: zero/' "$EX/single-wire-comsol.yaml" > big.yaml
cp -r "$EX/fieldmaps" big_maps
sed -i 's#file: fieldmaps/wire-comsol.txt#file: big_maps/wire-comsol.txt#' big.yaml
run_cli big check big.yaml
expect_rc 0 "check: an uncovered domain is a warning"
contains big.err "does not cover the DEM domain" "check warns about the uncovered domain"
contains big.err "x: map [0, 0.004] m, domain [0, 0.008] m" "the warning gives both ranges"
sed -e 's/    outside: zero/    outside: flag/' big.yaml > big_flag.yaml
run_cli bigf check big_flag.yaml
expect_rc 2 "check: an uncovered domain with outside: flag"
contains bigf.err "big_flag.yaml:" "flag: FILE:LINE message"
contains bigf.err "key 'field[0].outside'" "flag: names the key"

# 4. the run counts the particles outside the map and warns once
sed -e 's/  end_time: .*/  end_time: 2.0e-5/' -e 's/  rate: 2.0e4 .*/  rate: 5.0e6/' \
    -e 's/  interval: 0.005 .*/  interval: 1.0e-5/' -e 's/  stats_interval: 0.001 .*/  stats_interval: 1.0e-5/' big.yaml > big_run.yaml
"$MAGSEP" run big_run.yaml -o out --threads 1 >run.out 2>run.err
RC=$?
expect_rc 0 "run with particles outside the map"
contains run.err "outside the field map's extent at step" "the run warns"
check "the run warns once" test "$(grep -c "outside the field map's extent at step" run.err)" -eq 1
mag=$(json_get out/summary.json magnetic)
echo "summary magnetic: $mag"
"$PY" - out/summary.json out/particles_final.csv <<'PY' > counts.txt
import csv, json, sys
m = json.load(open(sys.argv[1]))["magnetic"]
p = [r for r in csv.DictReader(open(sys.argv[2]))]
out = sum(1 for r in p if float(r["x"]) > 4.0e-3 or float(r["y"]) > 3.0e-3)
print(m["outside"], m["outside_total"], m["outside_max"], m["outside_steps"], m["steps"], out, len(p))
PY
read o ot om os steps o_final np < counts.txt
echo "outside at the end $o (final positions: $o_final of $np), total $ot, max $om, steps $os of $steps"
check "summary outside ($o) = particles outside the map at the end ($o_final)" test "$o" -eq "$o_final"
check "outside_total ($ot) > 0 and >= outside_max ($om) >= outside ($o)" test "$ot" -gt 0 -a "$ot" -ge "$om" -a "$om" -ge "$o"
check "outside_steps ($os) <= steps ($steps)" test "$os" -gt 0 -a "$os" -le "$steps"
check "warnings counted" test "$(json_get out/summary.json warnings)" -ge 1
# per step: the time series' magnetic_outside column, last row = summary's outside
col=$(head -1 out/timeseries.csv | tr ',' '\n' | grep -n '^magnetic_outside$' | cut -d: -f1)
check "timeseries.csv has magnetic_outside" test -n "$col"
last_ts=$(tail -1 out/timeseries.csv | cut -d, -f"${col:-1}")
check "last magnetic_outside ($last_ts) = summary outside ($o)" test "$last_ts" = "$o"

# 5. bad values of the new keys
printf '%s\n' '    bodies:' '      - {type: cylinder, center: [1.5e-3, 1.5e-3, 0], axis: [0, 0, 1], radius: -1}' > body.txt
sed -e '/    inside: slurry/r body.txt' "$EX/single-wire-comsol.yaml" | sed "s#fieldmaps/#$EX/fieldmaps/#" > bad_radius.yaml
run_cli badr check bad_radius.yaml
expect_rc 2 "negative body radius"
contains badr.err "bad_radius.yaml:" "radius: file name"
contains badr.err "radius" "radius: key named"
sed -e 's/    inside: slurry .*/    inside: wall/' "$EX/single-wire-comsol.yaml" | sed "s#fieldmaps/#$EX/fieldmaps/#" > bad_inside.yaml
run_cli badi check bad_inside.yaml
expect_rc 2 "bad inside value"
contains badi.err "bad_inside.yaml:" "inside: file name"
contains badi.err "slurry, body" "inside: allowed values listed"
sed -e 's/    inside: slurry .*/    inside: body\n    bodies: [{center: [0, 0, 0], axis: [0, 0, 1], radius: 1.0e-4}]/' "$EX/single-wire-comsol.yaml" |
    sed "s#fieldmaps/#$EX/fieldmaps/#" > bad_bodies.yaml
run_cli badb check bad_bodies.yaml
expect_rc 2 "bodies with inside: body"
contains badb.err "bad_bodies.yaml:42:13: key 'field[0].bodies': a body list needs inside: slurry" "bodies need inside: slurry"
sed -e 's/axis: \[0, 0, 1\],/axis: [1, 0, 0],/' "$EX/single-wire-comsol.yaml" | sed "s#fieldmaps/#$EX/fieldmaps/#" > bad_axis.yaml
run_cli bada check bad_axis.yaml
expect_rc 2 "a wall across a planar map"
contains bada.err "bad_axis.yaml:39:" "axis: FILE:LINE"
contains bada.err "a planar (2-D) map is extruded along z, so its bodies must be along z (axis (1, 0, 0))" "axis: message"
finish
