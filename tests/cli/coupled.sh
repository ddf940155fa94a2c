#!/usr/bin/env bash
# A coupled run (tests/data/cases/hgms-small.yaml): FEM field (2-D cross-section, saturating
# wire), Navier-Stokes water (two-way drag), cyclic dipoles, particles fed at the inlet.
# Checks: the run completes; the folder has the field (fem.vtu, map), the fluid series (.vti,
# readable, velocity array) and the summary's fluid and fem sections; the time series carries the
# fluid columns; the FEM field at the wire's poles exceeds the applied field; and a run to T/2
# restarted to T gives the same particles and fluid as an uninterrupted run to T (byte for byte).
. "$(dirname "$0")/lib.sh"
cd "$WORK"
CASE="$MS_SOURCE_DIR/tests/data/cases/hgms-small.yaml"
# Both runs write a checkpoint every 2000 steps (T/2 = step 2000): a restart repeats the
# uninterrupted run bit for bit only where that run wrote a checkpoint too (docs/case-format.md,
# "--restart"); the magnetic warm start's history restarts at a checkpoint and is kept through
# insertions, so without one at T/2 the two runs' starts differ at O(magnetic.tol)
CK='s/^  interval: .*/  interval: 2.0e-4\n  checkpoint_every: 2000/'
sed -e 's/^  end_time: .*/  end_time: 4.0e-4/' -e "$CK" "$CASE" > full.yaml
sed -e 's/^  end_time: .*/  end_time: 2.0e-4/' -e "$CK" "$CASE" > half.yaml
"$MAGSEP" run full.yaml -o full --quiet --threads 1 >full.out 2>full.err
RC=$?
expect_rc 0 "run full.yaml"
for f in field/fem.vtu field/field_map.csv fluid.pvd fluid_state.bin particles.pvd summary.json; do
    check "output file $f" test -s "full/$f"
done
contains full/summary.json '"fluid": {"cells": 800' "summary has the fluid section"
contains full/summary.json '"fem": {"dofs":' "summary has the fem section"
contains full/summary.json '"model": "cyclic"' "summary has the magnetic section"
head -1 full/timeseries.csv > header.txt
contains header.txt "fluid_steps,fluid_dt" "time-series fluid columns"
nvti=$(ls full/fluid/*.vti 2>/dev/null | wc -l)
check "fluid snapshots written ($nvti)" test "$nvti" -ge 2
last=$(ls full/fluid/*.vti | tail -1)
"$PY" "$VTK_READ" --flat "$last" > vti.txt 2>vti.err
RC=$?
expect_rc 0 "read $last"
contains vti.txt "velocity" "fluid snapshot has the velocity"
"$PY" "$VTK_READ" --flat full/field/fem.vtu > vtu.txt 2>vtu.err
RC=$?
expect_rc 0 "read fem.vtu"
# the map: |H| at the wire's poles (along the field, x) exceeds H0 = 0.3 T / mu0
"$PY" - full/field/field_map.csv > poles.txt <<'PY'
import csv, math, sys
H0 = 0.3 / (4e-7 * math.pi)
rows = [r for r in csv.reader(l for l in open(sys.argv[1]) if not l.startswith("#"))]
head = rows[0]
ix, iy = head.index("x"), head.index("y")
hx = head.index("Hx")
best = None
for r in rows[1:]:
    x, y = float(r[ix]), float(r[iy])
    d = math.hypot(x - 8.0e-4 - 1.7e-4, y - 5.0e-4)  # just outside the upstream... downstream pole
    if best is None or d < best[0]:
        best = (d, float(r[hx]))
print("%.4f" % (best[1] / H0))
PY
read ratio < poles.txt
echo "Hx/H0 next to the wire's pole: $ratio"
check "field enhanced at the pole (Hx/H0 = $ratio > 1.2)" "$PY" -c "import sys; sys.exit(not ($ratio > 1.2))"
# restart: T/2 then --restart to T, compared with the uninterrupted run
"$MAGSEP" run half.yaml -o half --quiet --threads 1 >half.out 2>half.err
RC=$?
expect_rc 0 "run half.yaml"
"$MAGSEP" run full.yaml --restart half --quiet --threads 1 >re.out 2>re.err
RC=$?
expect_rc 0 "restart to T"
check "particles after restart identical" cmp -s full/particles_final.csv half/particles_final.csv
check "fluid state after restart identical" cmp -s full/fluid_state.bin half/fluid_state.bin
check "last fluid snapshot after restart identical" cmp -s "$last" "half/fluid/$(basename "$last")"
check "fluid.pvd after restart lists the same snapshots" cmp -s full/fluid.pvd half/fluid.pvd
finish
