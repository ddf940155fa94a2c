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
#  - at a threshold of 256 (the default is 1024, bench/README.md "Small cases on both cores") the
#    300-particle settle-small case runs its contact, gather and list loops on 2 threads and its
#    streaming loops (integration, body forces: 16 x the threshold) on one, and gives the same bytes
#    as on 1 thread; another seed changes its result (the seed is used; guards against comparing
#    constant output); without the key the summary records the default 1024;
#  - a case with a `fem:` section (hgms-small, shortened, threshold 1) really runs on 2 threads
#    (Gmsh sets the OpenMP thread count to 1 when it meshes; src/field/fem_mesh.c restores it),
#    with the same bytes as on one thread (its two-way Navier-Stokes coupling on the team).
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

# At a threshold of 256 a 300-particle case goes parallel in its heavy loops, with the same
# bytes as on one thread; another seed changes the result.
sed 's/^  dt: 1.25e-6 .*/  dt: 1.25e-6\n  parallel_min_particles: 256/' "$SETTLE" >settle256.yaml
grep -q "parallel_min_particles: 256" settle256.yaml || fail "could not set the threshold in settle256.yaml"
SETTLE_DEFAULT=$SETTLE
SETTLE=settle256.yaml
run_case "$SETTLE" s7 --threads 2
expect_rc 0 "settle-small --threads 2"
run_case "$SETTLE" s7t1 --threads 1
expect_rc 0 "settle-small --threads 1"
used=$("$PY" -c 'import json,sys; p=json.load(open(sys.argv[1]))["parallel"]; print(p["min_particles"], " ".join("%s=%d" % kv for kv in sorted(p["region_threads_used"].items())))' s7/summary.json)
check "settle-small: threshold 256 in summary.json ($used)" [ "${used%% *}" = 256 ]
for r in dem_pair_forces=2 dem_gather=2 dem_list=2 dem_kick=1 dem_kick_drift=1 dem_gravity=1; do
    case " $used " in
        *" $r "*) ok ;;
        *) fail "settle-small --threads 2: expected $r: $used" ;;
    esac
done
for f in $(cd s7t1 && find . -type f ! -name summary.json | sort); do
    check "settle-small 1 vs 2 threads: $f byte-identical" cmp -s "s7t1/$f" "s7/$f"
done
check "settle-small 1 vs 2 threads: summary.json equal (timing and threads aside)" \
    cmp -s <(strip_summary s7t1/summary.json) <(strip_summary s7/summary.json)
# Without the key (the default, 1024) the same case stays on one thread.
run_case "$SETTLE_DEFAULT" sdef --threads 2
expect_rc 0 "settle-small at the default threshold --threads 2"
used=$("$PY" -c 'import json,sys; p=json.load(open(sys.argv[1]))["parallel"]; print(p["min_particles"], " ".join("%s=%d" % kv for kv in sorted(p["region_threads_used"].items())))' sdef/summary.json)
check "settle-small: default threshold 1024 in summary.json ($used)" [ "${used%% *}" = 1024 ]
case " $used " in *" dem_pair_forces=1 "*) ok ;; *) fail "settle-small at the default threshold went parallel: $used" ;; esac
sed 's/^seed: .*/seed: 8/' "$SETTLE" >seed8.yaml
run_case seed8.yaml s8 --threads 2
expect_rc 0 "settle-small with seed 8"
last=$(cd s7 && ls particles/*.vtp | tail -n 1)
if cmp -s "s7/$last" "s8/$last"; then fail "seed 7 and seed 8 gave identical $last"; else ok; fi

# A case with a fem: section uses its --threads (the FEM mesher must not leave one thread behind).
sed -e 's/end_time: 2.0e-3/end_time: 1.0e-4/' -e 's/interval: 5.0e-4/interval: 1.0e-4/' \
    -e 's/^  dt: 1.0e-7/  dt: 1.0e-7\n  parallel_min_particles: 1/' "$CASES/hgms-small.yaml" >hg.yaml
run_case hg.yaml hg --threads 2
expect_rc 0 "hgms-small (short, threshold 1) --threads 2"
used=$("$PY" -c 'import json,sys; p=json.load(open(sys.argv[1]))["parallel"]; print(p["min_particles"], " ".join("%s=%d" % kv for kv in sorted(p["region_threads_used"].items())))' hg/summary.json)
for r in dem_kick_drift=2 mag_rows=2 fluid_coupling=2; do
    case " $used " in
        *" $r "*) ok ;;
        *) fail "hgms-small (fem) --threads 2: expected $r: $used" ;;
    esac
done
# ... with the bytes of one thread: the two-way Navier-Stokes coupling (its drag and the
# reaction's stencils on the team, the cell sums in particle order) is independent of the team.
run_case hg.yaml hg1 --threads 1
expect_rc 0 "hgms-small (short, threshold 1) --threads 1"
for f in $(cd hg1 && find . -type f ! -name summary.json | sort); do
    check "hgms-small 1 vs 2 threads: $f byte-identical" cmp -s "hg1/$f" "hg/$f"
done

finish
