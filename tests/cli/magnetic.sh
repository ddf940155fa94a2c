#!/usr/bin/env bash
# A magnetic run from a case file: magnetite-like particles in a uniform field (cyclic dipoles).
# The snapshots carry the magnetic arrays, the time series and the summary the solver statistics,
# and chains form: touching pairs line up with the field (mean |cos| of the bond angle > 0.5).
. "$(dirname "$0")/lib.sh"
cd "$WORK"
sed 's/^  end_time: .*/  end_time: 1.0e-4/' "$MS_SOURCE_DIR/tests/data/cases/chains-small.yaml" > chains.yaml
"$MAGSEP" check chains.yaml >check.out 2>check.err
RC=$?
expect_rc 0 "check chains.yaml"
"$MAGSEP" run chains.yaml -o out --quiet --threads 1 >run.out 2>run.err
RC=$?
expect_rc 0 "run chains.yaml"
contains out/summary.json '"model": "cyclic"' "summary has the magnetic section"
contains out/summary.json '"nonconverged_steps": 0' "every step converged"
head -1 out/timeseries.csv > header.txt
contains header.txt "magnetic_pairs,magnetic_cycles,magnetic_residual" "time-series magnetic columns"
last=$(ls out/particles/*.vtp | tail -1)
/usr/bin/python3 "$MS_SOURCE_DIR/tests/tools/vtk_read.py" --flat "$last" > last.txt
for a in moment field magnetic_force; do contains last.txt "$a" "snapshot array $a"; done
# bond angles of touching pairs from the final CSV (periodic box 4e-4 m)
/usr/bin/python3 - out/particles_final.csv > bonds.txt <<'PY'
import csv, math, sys
L = 4e-4
p = [(float(r["x"]), float(r["y"]), float(r["z"]), float(r["radius"])) for r in csv.DictReader(open(sys.argv[1]))]
c, n = 0.0, 0
for i in range(len(p)):
    for j in range(i + 1, len(p)):
        d = [p[j][k] - p[i][k] for k in range(3)]
        d = [x - L * round(x / L) for x in d]
        r = math.sqrt(sum(x * x for x in d))
        if r < (p[i][3] + p[j][3]) * 1.02:
            c += abs(d[2]) / r; n += 1
print(f"{n} {c / max(n, 1):.4f}")
PY
read nb cosm < bonds.txt
echo "touching pairs: $nb, mean |cos(bond, field)|: $cosm"
check "chains form along the field (mean |cos| $cosm > 0.6, $nb bonds)" /usr/bin/python3 -c "import sys; sys.exit(not ($cosm > 0.6 and $nb > 20))"
# restart: a magnetic run cut at T/2 and restarted equals the uninterrupted run bit for bit when
# both write the same checkpoints (each checkpoint rebuilds the neighbour lists)
restart_check chains.yaml 1000 5.0e-5 "magnetic"
check "magnetic restart: time series identical" cmp -s ckfull/timeseries.csv cksplit/timeseries.csv
check "magnetic restart: checkpoint identical" cmp -s ckfull/checkpoint.bin cksplit/checkpoint.bin
finish
