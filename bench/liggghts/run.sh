#!/usr/bin/env bash
# magsep against LIGGGHTS on the settled bed of `magsep bench dem-settle` (bench/README.md,
# "magsep against LIGGGHTS"), one thread each, run alternately R times (best of R reported, the
# machine may be shared):
#   bench/liggghts/run.sh [MAGSEP_BINARY] [LAYERS] [R]
# N = 400 LAYERS spheres (20 x 20 per layer); both settle until the bed is at rest (kinetic energy
# below 1e-4 m g d per sphere), at most SETTLE steps (env, default 60000), and time STEPS steps
# (default 1000). LIGGGHTS: Debian
# package liggghts (`tools/install-deps.sh --bench`), dem-settle.in, "Loop time" of the timed run.
# Prints both particle-steps per second and the ratio magsep / LIGGGHTS.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
bin=${1:-$here/../../build/magsep}
layers=${2:-20}
reps=${3:-3}
settle=${SETTLE:-60000}
steps=${STEPS:-1000}
n=$((400 * layers))
command -v liggghts >/dev/null || { echo "run.sh: liggghts not found (apt-get install liggghts, or tools/install-deps.sh --bench)" >&2; exit 1; }
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=passive
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
best_m=0; best_l=0
for r in $(seq "$reps"); do
  line=$("$bin" bench dem-settle --n "$n" --settle "$settle" --steps "$steps" --threads 1)
  m=$(sed -n 's/.*particle_steps_per_s=\([0-9.eE+-]*\).*/\1/p' <<<"$line")
  (cd "$tmp" && liggghts -in "$here/dem-settle.in" -var LAYERS "$layers" -var SETTLE "$settle" -var STEPS "$steps" \
     -log none > lig.out)
  t=$(awk '/^Loop time of/ {t = $4} END {print t}' "$tmp/lig.out") # the timed (last) run
  l=$(awk -v t="$t" -v n="$n" -v s="$steps" 'BEGIN {printf "%.4g", n * s / t}')
  echo "run $r: magsep $m particle-steps/s ($line) | LIGGGHTS $l particle-steps/s ($n spheres, $steps steps, loop $t s)"
  best_m=$(awk -v a="$m" -v b="$best_m" 'BEGIN {print (a > b) ? a : b}')
  best_l=$(awk -v a="$l" -v b="$best_l" 'BEGIN {print (a > b) ? a : b}')
done
awk -v m="$best_m" -v l="$best_l" 'BEGIN {printf "best of runs: magsep %.4g, LIGGGHTS %.4g particle-steps/s, ratio magsep/LIGGGHTS %.3f\n", m, l, m / l}'
