#!/usr/bin/env bash
# validate cluster --near-field and validate unequal-pair: the DEM code path with
# magnetic.near_field against the exact multipole solution of src/magnetic/cluster.c (an
# independent code path). An isolated equal pair is exact with pair and pair-hybrid (the
# correction is built from the exact two-sphere series) and not with none, so the option reaches
# the DEM path; unequal-pair at radius ratio 1 is the equal pair again (exact with pair, not with
# none), at ratio 2 exact with the unequal tables and not with the mean radius, attracting along the field and repelling across it; bad options are refused. Seconds.
. "$(dirname "$0")/lib.sh"
cd "$WORK"

run_cli nf validate cluster --n 2 --chi 10 --samples 2 --near-field none,pair,pair-hybrid --csv
expect_rc 0 "validate cluster --near-field none,pair,pair-hybrid"
check "validate cluster --near-field: CSV header" test "$(head -1 nf.out)" = "sample,N,chi,sphere,Fx_exact,Fy_exact,Fz_exact,Fx_model,Fy_model,Fz_model,rel_err,near_field"
"$PY" - nf.out > nf.txt 2>&1 <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
e = {m: max(float(r["rel_err"]) for r in rows if r["near_field"] == m) for m in ("none", "pair", "pair-hybrid")}
assert len(rows) == 12, len(rows)
# the exact side is converged to 1e-4; the point dipoles are far off for a close chi = 10 pair
assert e["pair"] < 1e-3 and e["pair-hybrid"] < 1e-3 and e["none"] > 0.05, e
print("ok", e)
PY
check "validate cluster --near-field: an isolated pair is exact in the DEM path ($(cat nf.txt))" grep -q ok nf.txt

# --gap 0: a touching pair against the reference to contact (docs/magnetics.md 6d; for an isolated
# pair it is the exact two-sphere solution to rounding, which the cluster solver of 6c at 1e-3 is
# not: 1e-5 off), study models in a list after the DEM rows: multi-4-mom2
# (built on the exact pair) exact, the point dipoles (none, and the study model dipole: the same
# physics) far off at contact
run_cli tp validate cluster --n 2 --chi 10 --samples 1 --gap 0 --near-field none --model multi-4-mom2,dipole --csv
expect_rc 0 "validate cluster --gap 0 --model multi-4-mom2,dipole"
"$PY" - tp.out > tp.txt 2>&1 <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
e = {m: max(float(r["rel_err"]) for r in rows if r["near_field"] == m) for m in ("none", "multi-4-mom2", "dipole")}
assert len(rows) == 6, len(rows)
assert e["multi-4-mom2"] < 1e-8 and e["none"] > 0.3 and abs(e["dipole"] - e["none"]) < 1e-6, e
print("ok", e)
PY
check "validate cluster --gap 0: a touching pair, exact with multi-4-mom2 ($(cat tp.txt))" grep -q ok tp.txt
run_cli bad5 validate cluster --gap 0.005
expect_rc 2 "validate cluster --gap 0.005"
contains bad5.err "or 0 for touching clusters" "validate cluster --gap 0.005 message"

run_cli up validate unequal-pair --ratio 1 --chi 3 --ld 1.1 --csv
expect_rc 0 "validate unequal-pair --ratio 1"
check "validate unequal-pair: CSV header" test "$(head -1 up.out)" = "ratio,chi,L_over_d,field,Fr_exact,Ft_exact,Fr_none,Ft_none,Fr_pair,Ft_pair,err_none,err_pair,merr_none,merr_pair,order,change,chi2,Fr_mean,Ft_mean,err_mean,merr_mean"
"$PY" - up.out > up.txt 2>&1 <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert [r["field"] for r in rows] == ["parallel", "perpendicular", "45deg"], rows
for r in rows:
    assert float(r["err_pair"]) < 1e-4 and float(r["merr_pair"]) < 1e-4, r
    assert float(r["err_none"]) > 0.02, r
# attraction along the field, repulsion across it (two-sphere physics)
assert float(rows[0]["Fr_exact"]) > 0 > float(rows[1]["Fr_exact"]), rows
print("ok")
PY
check "validate unequal-pair: ratio 1 is the exact equal pair with pair ($(cat up.txt))" grep -q ok up.txt

# an unequal pair near contact: the exact unequal tables (pair) against the mean-radius model
run_cli up2 validate unequal-pair --ratio 2 --chi 1 --ld 1.02 --csv
expect_rc 0 "validate unequal-pair --ratio 2"
"$PY" - up2.out > up2.txt 2>&1 <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert len(rows) == 3, rows
for r in rows:
    assert float(r["err_pair"]) < 1e-3 and float(r["merr_pair"]) < 1e-3, r
    assert float(r["err_mean"]) > 0.05 and float(r["err_none"]) > 0.1, r
print("ok")
PY
check "validate unequal-pair: ratio 2 exact with the unequal tables, not with the mean radius ($(cat up2.txt))" grep -q ok up2.txt

run_cli bad1 validate cluster --near-field pair,nope
expect_rc 2 "validate cluster --near-field pair,nope"
contains bad1.err "option --near-field: bad value 'nope'" "validate cluster --near-field nope message"
run_cli bad2 validate cluster --near-field pair --model multi-2-mom2,nope
expect_rc 2 "validate cluster --model multi-2-mom2,nope"
contains bad2.err "option --model: bad value 'nope'" "validate cluster --model list message"
run_cli bad3 validate unequal-pair --ratio 0.5
expect_rc 2 "validate unequal-pair --ratio 0.5"
run_cli bad4 validate unequal-pair --ld 0.99
expect_rc 2 "validate unequal-pair --ld 0.99"
finish
