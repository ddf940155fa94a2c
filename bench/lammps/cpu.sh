#!/usr/bin/env bash
# The dipole comparison by processor time (bench/README-dipole.md, "Against LAMMPS"): on a shared
# machine the wall time of a run is mostly waiting for a core, so each code's cost per pair is
# taken from the user+system CPU time of two runs that differ only in the number of timed steps
# (the set-up cancels):
#   bench/lammps/cpu.sh [N] [R] MAGSEP_BINARY...
# prints, for R alternating repetitions, the CPU ns per pair per step of each magsep binary
# (`bench dipole --n N --threads 1 --repeats 1`, a converged step: geometry, cycles to tol 1e-6,
# forces, and the DEM step around it) and of LAMMPS (dipole-fixed.in, one evaluation of fixed
# dipoles per step), then the best of each and the ratios magsep / LAMMPS.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
n=${1:-100000}; reps=${2:-3}; shift 2
s0=${S0:-2}; s1=${S1:-42}
command -v lmp >/dev/null || { echo "cpu.sh: lmp not found (apt-get install lammps, or tools/install-deps.sh --bench)" >&2; exit 1; }
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=passive
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
cpu() { /usr/bin/time -f "%U %S" -o "$tmp/t" "$@" > "$tmp/o" 2>&1; awk '{print $1 + $2}' "$tmp/t"; }
declare -A best
for r in $(seq "$reps"); do
  k=0
  for bin in "$@"; do
    a=$(cpu "$bin" bench dipole --n "$n" --threads 1 --repeats 1 --steps "$s0")
    b=$(cpu "$bin" bench dipole --n "$n" --threads 1 --repeats 1 --steps "$s1")
    line=$(tail -1 "$tmp/o")
    ppp=$(sed -n 's/.*pairs_per_particle=\([0-9.eE+-]*\).*/\1/p' <<<"$line")
    cyc=$(sed -n 's/.*cycles_per_step=\([0-9.eE+-]*\).*/\1/p' <<<"$line")
    v=$(awk -v a="$a" -v b="$b" -v p="$ppp" -v n="$n" -v d=$((s1 - s0)) 'BEGIN {printf "%.4g", 1e9 * (b - a) / (d * p * n)}')
    echo "run $r: $bin: $v CPU ns/pair/step (cycles/step $cyc; ${line##*digest=})"
    o=${best[$k]:-}; best[$k]=$(awk -v a="$v" -v b="$o" 'BEGIN {print (b == "" || a < b) ? a : b}'); k=$((k + 1))
  done
  a=$(cd "$tmp" && cpu lmp -in "$here/dipole-fixed.in" -var N "$n" -var steps "$s0" -log none -screen lmp.out)
  b=$(cd "$tmp" && cpu lmp -in "$here/dipole-fixed.in" -var N "$n" -var steps "$s1" -log none -screen lmp.out)
  pairs=$(sed -n 's/^PAIRS \([0-9.eE+-]*\)/\1/p' "$tmp/lmp.out")
  v=$(awk -v a="$a" -v b="$b" -v p="$pairs" -v d=$((s1 - s0)) 'BEGIN {printf "%.4g", 1e9 * (b - a) / (d * p)}')
  echo "run $r: LAMMPS lj/cut/dipole/cut: $v CPU ns/pair/step (fixed dipoles, $pairs pairs)"
  o=${best[L]:-}; best[L]=$(awk -v a="$v" -v b="$o" 'BEGIN {print (b == "" || a < b) ? a : b}')
done
k=0
for bin in "$@"; do
  awk -v m="${best[$k]}" -v l="${best[L]}" -v b="$bin" 'BEGIN {printf "best: %s %.4g CPU ns/pair, LAMMPS %.4g, ratio %.3f\n", b, m, l, m / l}'
  k=$((k + 1))
done
