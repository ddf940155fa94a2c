#!/bin/bash
# Determinism of `magsep run`: results do not depend on the thread count, bit for bit.
#  - tests/data/cases/threads.yaml (1500 magnetic particles, wire, periodic ghosts, analytic flow,
#    cyclic dipoles, numerics.parallel_min_particles: 1) with --threads 1, 2 and 3: every output
#    file (snapshots, series, CSVs, checkpoints, analysis state) byte-identical, and summary.json
#    identical apart from the timing, memory and thread fields;
#  - summary.json "parallel" proves that every particle loop of that run (DEM contacts, walls,
#    ghosts, list build, history, integration, fluid coupling, dipole field rows, cycles and force
#    pass) ran on the whole team (docs/parallel.md "Thread use record");
#  - a second run with 2 threads repeats the first byte for byte;
#  - the default threshold (4096) keeps the 300-particle settle-small case serial, and another
#    seed changes its result (the seed is used; guards against comparing constant output).
. "$(dirname "$0")/lib.sh"
cd "$WORK" || exit 1
THREADS_CASE="$CASES/threads.yaml"

for t in 1 2 3; do
    run_case "$THREADS_CASE" t$t --threads $t
    expect_rc 0 "threads.yaml --threads $t"
done
run_case "$THREADS_CASE" t2b --threads 2
expect_rc 0 "threads.yaml --threads 2 (second run)"

nsnap=$(ls t1/particles/*.vtp 2>/dev/null | wc -l)
if [ "$nsnap" -ge 3 ]; then ok; else fail "only $nsnap snapshots written"; fi
nfiles=$(cd t1 && find . -type f ! -name summary.json | wc -l)
if [ "$nfiles" -ge 12 ]; then ok; else fail "only $nfiles output files written"; fi

# summary.json without the fields that depend on the machine or on the thread count
strip_summary() {
    "$PY" - "$1" <<'PYEOF'
import json, re, sys
def clean(o):
    if isinstance(o, dict):
        return {k: clean(v) for k, v in o.items()
                if not re.search(r'(wall|seconds|_s$|per_s|memory|threads)', k)}
    return o
print(json.dumps(clean(json.load(open(sys.argv[1]))), indent=1, sort_keys=True))
PYEOF
}

for other in t2 t3 t2b; do
    check "$other: the same files as t1" diff -q <(cd t1 && find . -type f | sort) <(cd $other && find . -type f | sort)
    for f in $(cd t1 && find . -type f ! -name summary.json | sort); do
        check "t1 vs $other: $f byte-identical" cmp -s "t1/$f" "$other/$f"
    done
    check "t1 vs $other: summary.json equal (timing and threads aside)" \
        cmp -s <(strip_summary t1/summary.json) <(strip_summary $other/summary.json)
done

# Every particle loop ran on the whole team.
regions="dem_pair_forces dem_gather dem_gravity dem_ghosts dem_list dem_history dem_kick dem_kick_drift
         fluid_coupling mag_clear mag_rows mag_reduce mag_guess mag_field mag_force_rows mag_force_sum"
for t in 1 2 3; do
    check "summary.json of --threads $t says threads $t" [ "$(json_get t$t/summary.json threads)" = $t ]
    used=$("$PY" -c 'import json,sys; p=json.load(open(sys.argv[1]))["parallel"]; print(p["min_particles"], " ".join("%s=%d" % kv for kv in sorted(p["region_threads_used"].items())))' t$t/summary.json)
    check "--threads $t: min_particles 1 in summary.json ($used)" [ "${used%% *}" = 1 ]
    for r in $regions; do
        case " $used " in
            *" $r=$t "*) ok ;;
            *) fail "--threads $t: region $r did not run on $t threads: $used" ;;
        esac
    done
done

# The default threshold keeps a small case serial; another seed changes the result.
run_case "$SETTLE" s7 --threads 2
expect_rc 0 "settle-small --threads 2"
used=$("$PY" -c 'import json,sys; p=json.load(open(sys.argv[1]))["parallel"]; print(p["min_particles"], sorted(set(p["region_threads_used"].values())))' s7/summary.json)
check "settle-small (300 particles, default threshold) ran serially: $used" [ "$used" = "4096 [1]" ]
sed 's/^seed: .*/seed: 8/' "$SETTLE" >seed8.yaml
run_case seed8.yaml s8 --threads 2
expect_rc 0 "settle-small with seed 8"
last=$(cd s7 && ls particles/*.vtp | tail -n 1)
if cmp -s "s7/$last" "s8/$last"; then fail "seed 7 and seed 8 gave identical $last"; else ok; fi

finish
