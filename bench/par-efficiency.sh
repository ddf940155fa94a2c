#!/bin/bash
# Parallel efficiency of the coupled step, 1 against 2 threads (bench/README.md "Small cases on
# both cores"): bench/cases/parallel-100k.yaml with 1e3, 1e4 and 1e5 particles at the same volume
# fraction (the insertion box scaled with the count), and the built-in default case from t = 8 ms.
# usage: bench/par-efficiency.sh MAGSEP [REPEATS] [LABEL] [PARALLEL_MIN]   (prints one line per run)
# PARALLEL_MIN: passed as --parallel-min to every run (numerics.parallel_min_particles; default:
# the case's), to measure whether a lower threshold pays at 322 and 1000 particles
# Lines: LABEL case threads wall_s cpu_s mean_particles parallel_loops_per_step loops_of_team_regions
# (the last: runs per step of the regions that ran on a team at least once in the timed steps;
# a region that also ran serially, below the threshold, counts those runs too)
set -u
bin=$1; reps=${2:-2}; label=${3:-run}; pmin=()
[ -n "${4:-}" ] && pmin=(--parallel-min "$4")
src=$(cd "$(dirname "$0")" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
base="$src/cases/parallel-100k.yaml"
# count, x max of the insertion box, y range: 1e3: 1/10 in x and y; 1e4: 1/10 in x; 1e5: as is
sed -e 's/count: 100000/count: 1000/' -e 's/min: \[5.0e-5, 5.0e-4, 0.0\], max: \[2.5e-3, 4.5e-3, 4.0e-4\]/min: [5.0e-5, 2.3e-3, 0.0], max: [2.95e-4, 2.7e-3, 4.0e-4]/' "$base" >"$tmp/p1k.yaml"
sed -e 's/count: 100000/count: 10000/' -e 's/min: \[5.0e-5, 5.0e-4, 0.0\], max: \[2.5e-3, 4.5e-3, 4.0e-4\]/min: [5.0e-5, 5.0e-4, 0.0], max: [2.95e-4, 4.5e-3, 4.0e-4]/' "$base" >"$tmp/p10k.yaml"
grep -q "count: 1000$" "$tmp/p1k.yaml" && grep -q "2.95e-4, 2.7e-3" "$tmp/p1k.yaml" || { echo "par-efficiency: could not derive the 1e3 case" >&2; exit 1; }
grep -q "2.95e-4, 4.5e-3" "$tmp/p10k.yaml" || { echo "par-efficiency: could not derive the 1e4 case" >&2; exit 1; }
one() { # name file start steps threads
    local out
    out=$("$bin" bench case "$2" --start "$3" --steps "$4" --threads "$5" "${pmin[@]}" 2>&1)
    local wall cpu np loops
    wall=$(echo "$out" | grep -o "timed steps [0-9.]* s" | head -1 | grep -o "[0-9.]*")
    cpu=$(echo "$out" | grep -o "processor time of the timed steps [0-9.]* s" | grep -o "[0-9.]*")
    np=$(echo "$out" | grep -o "[0-9.]* particles on average" | grep -o "^[0-9.]*")
    loops=$(echo "$out" | grep -o "[0-9.]* parallel loops per step, [0-9.]* of them" | grep -o "[0-9.]*" | tr '\n' ' ')
    echo "$label $1 $5 ${wall:-?} ${cpu:-?} ${np:-?} ${loops:-- -} load=$(cut -d' ' -f1 /proc/loadavg)"
}
for r in $(seq "$reps"); do
    for t in 1 2; do
        one default default 0.008 400 $t
        one 1e3 "$tmp/p1k.yaml" 0 200 $t
        one 1e4 "$tmp/p10k.yaml" 0 40 $t
        one 1e5 "$base" 0 4 $t
    done
done
