#!/usr/bin/env bash
# magsep validate chain: the CSV format the docs promise, and the exact column checked against an
# independent code path: for N = 2 the chain solver (general coaxial multipole system) must give
# the pair force of `validate two-sphere` (its own symmetric two-sphere series), and the model
# column must equal validate two-sphere's cyclic column (the same DEM path). For longer chains
# the model's moment must approach the exact one as the spheres move apart.
. "$(dirname "$0")/lib.sh"
cd "$WORK"

run_cli chain3 validate chain --n 3 --chi 3 --csv
expect_rc 0 "validate chain --n 3 --chi 3 --csv"
check "validate chain: CSV header" test "$(head -1 chain3.out)" = "N,chi,L_over_d,field,F_end_exact,F_end_model,M_total_exact,M_total_model"
check "validate chain: 14 rows for one N and one chi" test "$(tail -n +2 chain3.out | wc -l)" -eq 14

run_cli chain2 validate chain --n 2 --chi 10 --csv
expect_rc 0 "validate chain --n 2"
run_cli pair validate two-sphere --chi 10 --csv
expect_rc 0 "validate two-sphere --chi 10"
"$PY" - chain2.out pair.out > cmp.txt 2>&1 <<'PY'
import csv, sys
chain = {(float(r["L_over_d"]), r["field"]): r for r in csv.DictReader(open(sys.argv[1]))}
pair = {(float(r["L_over_d"]), r["field"]): r for r in csv.DictReader(open(sys.argv[2]))}
worst_ex = worst_mod = 0.0
n = 0
for key, c in chain.items():
    p = pair[key]
    fe, pe = float(c["F_end_exact"]), float(p["F_exact"])
    fm, pm = float(c["F_end_model"]), float(p["F_cyclic"])
    worst_ex = max(worst_ex, abs(fe - pe) / abs(pe))
    worst_mod = max(worst_mod, abs(fm - pm) / abs(pm))
    n += 1
print(n, worst_ex, worst_mod)
sys.exit(0 if n == 14 and worst_ex < 1e-5 and worst_mod < 1e-12 else 1)
PY
rc=$?
check "N = 2 chain equals the two-sphere solution ($(cat cmp.txt))" test $rc -eq 0

"$PY" - chain3.out > far.txt 2>&1 <<'PY'
import csv, sys
rows = [r for r in csv.DictReader(open(sys.argv[1]))]
# far apart the point dipoles are right: errors shrink monotonically from contact to L/d = 3
for field in ("parallel", "perpendicular"):
    e = [abs(float(r["M_total_model"]) / float(r["M_total_exact"]) - 1) for r in rows if r["field"] == field]
    f = [abs(float(r["F_end_model"]) / float(r["F_end_exact"]) - 1) for r in rows if r["field"] == field]
    assert e[-1] < 1e-4 and f[-1] < 1e-2, (field, e[-1], f[-1])
    assert all(e[i] >= e[i + 1] for i in range(len(e) - 1)), (field, e)
print("ok")
PY
check "chain of 3: the model approaches the exact solution far apart ($(cat far.txt))" grep -q ok far.txt

# --near-field K --near-field-range R: the DEM path with the correction, against the exact column
# (the pair target of issue 13, 1%, at the short range 2.25 d; the point dipoles miss it near contact)
run_cli chnf validate chain --n 2 --chi 1 --near-field pair --near-field-range 2.25 --csv
expect_rc 0 "validate chain --near-field pair --near-field-range 2.25"
"$PY" - chnf.out chain2.out > chnf.txt 2>&1 <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
err = max(max(abs(float(r["F_end_model"]) / float(r["F_end_exact"]) - 1),
              abs(float(r["M_total_model"]) / float(r["M_total_exact"]) - 1)) for r in rows)
print(len(rows), err)
sys.exit(0 if len(rows) == 14 and err < 0.01 else 1)
PY
rc=$?
check "validate chain --near-field pair: the pair within 1% of exact ($(cat chnf.txt))" test $rc -eq 0
run_cli badnf validate chain --near-field pairs
expect_rc 2 "validate chain --near-field pairs"
contains badnf.err "option --near-field: bad value 'pairs' (allowed: none, pair, pair-hybrid)" "validate chain --near-field message"
run_cli badnr validate chain --near-field pair --near-field-range 0.5
expect_rc 2 "validate chain --near-field-range 0.5"
contains badnr.err "--near-field-range" "validate chain --near-field-range message"

run_cli badn validate chain --n 7
expect_rc 2 "validate chain --n 7"
contains badn.err "bad value '7' (allowed: a number in [2, 5])" "validate chain --n 7 message"
finish
