#!/usr/bin/env bash
# magnetic.near_field through the CLI: the key's values run (chains-small, magnetite-like chi 1
# spheres in a uniform field), change the forces, restart bit for bit, and bad values are
# refused with the file, line, key and the allowed values.
. "$(dirname "$0")/lib.sh"
cd "$WORK"
base="$MS_SOURCE_DIR/tests/data/cases/chains-small.yaml"
sed 's/^  end_time: .*/  end_time: 4.0e-5/' "$base" > none.yaml
for k in pair pair-hybrid; do
    sed "s/^  cutoff: 4$/  cutoff: 4\n  near_field: $k/" none.yaml > $k.yaml
    "$MAGSEP" check $k.yaml >$k-check.out 2>$k-check.err
    RC=$?
    expect_rc 0 "check with near_field: $k"
    "$MAGSEP" run $k.yaml -o out-$k --quiet --threads 1 >$k.out 2>$k.err
    RC=$?
    expect_rc 0 "run with near_field: $k"
done
"$MAGSEP" run none.yaml -o out-none --quiet --threads 1 >none.out 2>none.err
RC=$?
expect_rc 0 "run with near_field: none"
check "near_field pair changes the run" bash -c '! cmp -s out-none/particles_final.csv out-pair/particles_final.csv'
check "pair-hybrid differs from pair" bash -c '! cmp -s out-pair/particles_final.csv out-pair-hybrid/particles_final.csv'
# restart: cut at half time (checkpoints every 200 steps in both), the continued run is identical
restart_check pair.yaml 200 2.0e-5 "near_field: pair"
# threads: 1 and 2 give the same particles
"$MAGSEP" run pair.yaml -o out-pair-t2 --quiet --threads 2 >/dev/null 2>&1
check "near_field pair: 1 and 2 threads identical" cmp -s out-pair/particles_final.csv out-pair-t2/particles_final.csv
# bad values
sed 's/^  cutoff: 4$/  cutoff: 4\n  near_field: pairs/' none.yaml > bad1.yaml
run_cli bad1 check bad1.yaml
expect_rc 2 "near_field: pairs is refused"
contains bad1.err "bad1.yaml:" "bad near_field: the file is named"
contains bad1.err "near_field" "bad near_field: the key is named"
contains bad1.err "pairs" "bad near_field: the value is named"
contains bad1.err "pair-hybrid" "bad near_field: the allowed values are listed"
sed 's/^  cutoff: 4$/  cutoff: 4\n  near_field: pair\n  near_field_range: 0.5/' none.yaml > bad2.yaml
run_cli bad2 check bad2.yaml
expect_rc 2 "near_field_range: 0.5 is refused"
contains bad2.err "near_field_range" "bad near_field_range: the key is named"
sed 's/^  model: cyclic$/  model: fixed/; s/^  cutoff: 4$/  cutoff: 4\n  near_field: pair/' none.yaml > bad3.yaml
run_cli bad3 check bad3.yaml
expect_rc 2 "near_field with model fixed is refused"
contains bad3.err "needs model: cyclic or selfconsistent" "near_field with model fixed: the reason"
# the unequal-pair keys: the values run, bad ones are refused with the key and the value named
sed 's/^  cutoff: 4$/  cutoff: 4\n  near_field: pair\n  near_field_unequal: mean_radius\n  near_field_ratio_max: 2.5/' none.yaml > uneq.yaml
run_cli uneq check uneq.yaml
expect_rc 0 "check with near_field_unequal: mean_radius, near_field_ratio_max: 2.5"
sed 's/^  cutoff: 4$/  cutoff: 4\n  near_field: pair\n  near_field_unequal: average/' none.yaml > bad4.yaml
run_cli bad4 check bad4.yaml
expect_rc 2 "near_field_unequal: average is refused"
contains bad4.err "bad4.yaml:" "bad near_field_unequal: the file is named"
contains bad4.err "average" "bad near_field_unequal: the value is named"
contains bad4.err "mean_radius" "bad near_field_unequal: the allowed values are listed"
sed 's/^  cutoff: 4$/  cutoff: 4\n  near_field: pair\n  near_field_ratio_max: 0.5/' none.yaml > bad5.yaml
run_cli bad5 check bad5.yaml
expect_rc 2 "near_field_ratio_max: 0.5 is refused"
contains bad5.err "near_field_ratio_max" "bad near_field_ratio_max: the key is named"
finish
