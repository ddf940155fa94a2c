#!/bin/bash
# Restart with the semi-implicit drag and the adaptive fluid clock (docs/fluid.md, "Semi-implicit
# drag", "The fluid clock"): ckpt-small (a Navier-Stokes fluid, 2000 steps, a checkpoint every
# 500) with drag_scheme: semi-implicit, once with interval 10 and once with interval: auto
# (max_interval 37, so that the intervals do not divide the checkpoint step): the run to T equals
# the run to T/2 continued with --restart, byte for byte (the impulse the implicit drag already
# gave and the next coupling step are in the fluid state). A state saved with one scheme is refused
# by a case with the other, with a message naming the key. And the held coupling (docs/fluid.md
# "Held coupling": interval 14, sample_every 7, so that the restart at step 1000 continues with
# the held values of step 995, which only the checkpoint's particle column holds).
. "$(dirname "$0")/lib.sh"
cd "$WORK" || exit 1

for v in fixed auto held; do
    if [ $v = fixed ]; then C='  coupling: {interval: 10, drag_scheme: semi-implicit}'
    elif [ $v = held ]; then C='  coupling: {interval: 14, sample_every: 7}'
    else C='  coupling: {interval: auto, max_interval: 37, drag_scheme: semi-implicit}'; fi
    sed "s|^  coupling: {interval: 10}|$C|" "$CASES/ckpt-small.yaml" >full-$v.yaml
    check "$v: ckpt-small.yaml still has the coupling line and end_time 4.0e-4" \
        grep -q "drag_scheme: semi-implicit\|sample_every: 7" full-$v.yaml
    sed 's/^  end_time: 4.0e-4/  end_time: 2.0e-4/' full-$v.yaml >half-$v.yaml
    check "$v: the half case ends at 2e-4 s" grep -q '^  end_time: 2.0e-4' half-$v.yaml
    run_case full-$v.yaml full-$v --threads 1
    expect_rc 0 "$v: uninterrupted run"
    run_case half-$v.yaml split-$v --threads 1
    expect_rc 0 "$v: run to T/2"
    "$MAGSEP" run full-$v.yaml --restart split-$v --threads 1 --quiet >restart-$v.out 2>restart-$v.err
    RC=$?
    expect_rc 0 "$v: run --restart"
    for f in timeseries.csv checkpoint.bin fluid_state.bin; do
        check "$v: restart: $f identical" cmp "full-$v/$f" "split-$v/$f"
    done
    last=$(cd full-$v && ls particles/*.vtp | tail -n 1)
    check "$v: restart: final snapshot $last identical" cmp "full-$v/$last" "split-$v/$last"
done

# the other scheme from a semi-implicit state: refused
sed 's|drag_scheme: semi-implicit|drag_scheme: explicit|; s/^  end_time: 4.0e-4/  end_time: 6.0e-4/' full-fixed.yaml >explicit.yaml
"$MAGSEP" run explicit.yaml --restart split-fixed --threads 1 --quiet >other.out 2>other.err
RC=$?
expect_rc 2 "restart with the other drag scheme"
contains other.err "fluid.coupling.drag_scheme: semi-implicit" "restart with the other drag scheme"

finish
