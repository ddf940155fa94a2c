#!/usr/bin/env bash
# magsep validate cylinder --ibm ghost_cell: the Schaefer & Turek 2D-1 case on the coarsest grid
# (10 cells per diameter, seconds) with the ghost-cell immersed boundary and surface-stress forces.
# Tolerances from the convergence study of docs/fluid.md section 9 (at 10 cells per D cd is 7 %
# and la 8 % below the published ranges, the two force evaluations 4.7 % apart); a bad --ibm value
# is refused, and so are --quadratic-links and --merge-cells without --ibm cut_cell.
source "$(dirname "$0")/lib.sh"

if ! "$MAGSEP" validate couette --n 8 --csv >"$WORK/probe.out" 2>"$WORK/probe.err"; then
    if grep -q "no Navier-Stokes solver" "$WORK/probe.err"; then echo "no Navier-Stokes solver in this build: skipped"; exit 77; fi
fi
run_cli "$WORK/g10" validate cylinder --case 2D-1 --cells-per-diameter 10 --ibm ghost_cell --csv
expect_rc 0 "validate cylinder --ibm ghost_cell"
cat "$WORK/g10.out"
# case,ibm,cells_per_diameter,quantity,computed,reference_low,reference_high,other_force_evaluation
row() { grep "^2D-1,ghost_cell,10,$1," "$WORK/g10.out"; }
check "cd within 10 % of the range" awk -v r="$(row cd)" 'BEGIN { split(r, a, ","); m = 0.5 * (a[6] + a[7]); exit !(a[5] > 0.9 * m && a[5] < 1.1 * m) }'
check "la within 12 % of the range" awk -v r="$(row la)" 'BEGIN { split(r, a, ","); m = 0.5 * (a[6] + a[7]); exit !(a[5] > 0.88 * m && a[5] < 1.12 * m) }'
check "surface stress and control volume agree within 6 %" awk -v r="$(row cd)" 'BEGIN { split(r, a, ","); d = a[5] - a[8]; if (d < 0) d = -d; exit !(d < 0.06 * a[5]) }'
run_cli "$WORK/bad" validate cylinder --case 2D-1 --ibm body_fitted
expect_rc 2 "bad --ibm"
contains "$WORK/bad.err" "allowed: direct_forcing, ghost_cell, cut_cell" "bad --ibm message"
run_cli "$WORK/ql" validate cylinder --case 2D-1 --ibm ghost_cell --quadratic-links
expect_rc 2 "--quadratic-links without cut_cell"
contains "$WORK/ql.err" "needs --ibm cut_cell" "--quadratic-links message"
run_cli "$WORK/mc" validate cylinder --case 2D-1 --ibm direct_forcing --merge-cells
expect_rc 2 "--merge-cells without cut_cell"
contains "$WORK/mc.err" "--merge-cells needs --ibm cut_cell" "--merge-cells message"
finish
