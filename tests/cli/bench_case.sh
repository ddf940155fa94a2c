#!/usr/bin/env bash
# `magsep bench case`: the one stdout line has the documented format, and its numbers agree with
# a normal `magsep run` of the same steps (computed independently from that run's per-step
# timeseries.csv and summary.json): the particles after the last step, the interacting magnetic
# pairs per particle summed over the timed steps, and the dipole cycles per step.
. "$(dirname "$0")/lib.sh"
cd "$WORK"
START=3.0e-4   # s: untimed steps (3000 at dt = 1e-7) so that the feed has put particles in
STEPS=20
run_cli bench bench case "$CASES/hgms-small.yaml" --steps $STEPS --start $START --threads 1
expect_rc 0 "bench case hgms-small"
cat bench.out
check "exactly one line on stdout" test "$(wc -l < bench.out)" -eq 1
check "line format" grep -Eq '^case name=hgms-small particles=[0-9]+ steps=20 pairs_per_particle=[0-9.]+ cycles_per_step=[0-9.]+ ns_per_pair_step=[0-9.e+-]+ particle_steps_per_s=[0-9.e+-]+$' bench.out

# The same steps as a normal run: end at START + STEPS dt with a time-series row every step.
END=$("$PY" -c "print(repr($START + $STEPS * 1.0e-7))")
sed -e "s/^  end_time: .*/  end_time: $END/" -e "s/^  stats_interval: .*/  stats_interval: 1.0e-7/" \
    -e "s/^  interval: .*/  interval: $END/" "$CASES/hgms-small.yaml" > ref.yaml
run_cli run run ref.yaml -o ref --quiet --threads 1
expect_rc 0 "normal run of the same steps"
"$PY" - ref bench.out $STEPS > cmp.txt <<'PY'
import csv, json, sys
d, line, steps = sys.argv[1], open(sys.argv[2]).read().split(), int(sys.argv[3])
b = dict(kv.split("=", 1) for kv in line[1:])
rows = list(csv.DictReader(open(f"{d}/timeseries.csv")))
last = int(rows[-1]["step"])
timed = [r for r in rows if int(r["step"]) > last - steps]
assert len(timed) == steps, (len(timed), steps)
part = sum(int(r["particles"]) for r in timed)
pairs = sum(int(r["magnetic_pairs"]) for r in timed)
cyc = sum(int(r["magnetic_cycles"]) for r in timed)
s = json.load(open(f"{d}/summary.json"))
print(b["particles"], rows[-1]["particles"], s["magnetic"]["pairs"], pairs,
      "%.4f" % (pairs / part), b["pairs_per_particle"], "%.3f" % (cyc / steps), b["cycles_per_step"])
PY
read bp rp spairs pairs rppp bppp rcyc bcyc < cmp.txt
echo "particles bench $bp run $rp; pairs summed $pairs; pairs/particle run $rppp bench $bppp; cycles/step run $rcyc bench $bcyc"
check "particles equal the normal run's ($bp, $rp)" test "$bp" = "$rp"
check "interacting pairs present ($pairs)" test "$pairs" -gt 0
check "pairs per particle equal the normal run's ($bppp, $rppp)" test "$bppp" = "$rppp"
check "cycles per step equal the normal run's ($bcyc, $rcyc)" test "$bcyc" = "$rcyc"

# The state digest (stderr): the same on 2 threads (results do not depend on the thread count),
# and another one after one step fewer (it is the state after the timed steps, not a constant).
run_cli bench2 bench case "$CASES/hgms-small.yaml" --steps $STEPS --start $START --threads 2
expect_rc 0 "bench case hgms-small, 2 threads"
run_cli bench19 bench case "$CASES/hgms-small.yaml" --steps $((STEPS - 1)) --start $START --threads 1
expect_rc 0 "bench case hgms-small, one step fewer"
d1=$(grep -o 'state digest [0-9a-f]*' bench.err | awk '{print $3}')
d2=$(grep -o 'state digest [0-9a-f]*' bench2.err | awk '{print $3}')
d19=$(grep -o 'state digest [0-9a-f]*' bench19.err | awk '{print $3}')
echo "digests: 1 thread $d1, 2 threads $d2, one step fewer $d19"
check "a 16-digit digest ($d1)" test "${#d1}" -eq 16
check "the same digest on 2 threads ($d1, $d2)" test "$d1" = "$d2"
check "another digest one step earlier ($d19)" test -n "$d19" -a "$d1" != "$d19"

run_cli bad bench case "$CASES/hgms-small.yaml" --steps 0
expect_rc 2 "--steps 0"
contains bad.err "--steps" "the message names the option"
finish
